"""The shared ``main()`` of the node executables: init, spin, clean shutdown, startup errors.

Jazzy idiom: spin until SIGINT/SIGTERM (``KeyboardInterrupt`` /
``ExternalShutdownException``), then ``destroy_node()`` and ``rclpy.try_shutdown()``.
One race is handled on top: when the signal handler shuts the context down while the
executor is between two waits, rclpy raises ``RCLError`` ("the given context is not
valid") instead of ExternalShutdownException; that is a shutdown too, not a crash.
A :class:`ParamsError` while building the node is reported by name and exits with 2;
``startup_errors`` maps further exception types raised while building or spinning to a
message and an exit code (the SUMO bridge: a missing extra; ``SystemExit`` from a node
that ends itself keeps its code).
"""

from __future__ import annotations

import gc
from typing import Callable, Mapping

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from cormcts_ros.ros.params import ParamsError

STARTUP_ERROR_EXIT_CODE = 2


def freeze_startup_objects() -> None:
    """Move everything allocated so far (imports, the node) out of the garbage collector's reach.

    The ~1e5 objects of numpy, numba and rclpy are long-lived; left in the collector's
    oldest generation, each full collection walks them all (~40 ms measured), which lands
    inside a planning cycle now and then. Frozen, they are never scanned (gc.freeze).
    """
    gc.collect()
    gc.freeze()


ErrorReport = Callable[[BaseException], str]  # the fatal log message for an exception


def run_node(
    factory: Callable[[], Node],
    name: str,
    args: list[str] | None = None,
    startup_errors: Mapping[type[BaseException], ErrorReport] | None = None,
) -> int:
    """Create the node with ``factory`` and spin it until shutdown; returns the exit code."""
    rclpy.init(args=args)
    node: Node | None = None
    code = 0
    reports: dict[type[BaseException], ErrorReport] = {
        ParamsError: lambda exc: f"invalid parameters: {exc}"
    }
    reports.update(startup_errors or {})
    try:
        node = factory()
        freeze_startup_objects()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:  # a node that ends itself (e.g. the SUMO bridge's on_finish: exit)
        code = int(exc.code or 0)
    except tuple(reports) as exc:
        report = next(r for kind, r in reports.items() if isinstance(exc, kind))
        rclpy.logging.get_logger(name).fatal(report(exc))
        code = STARTUP_ERROR_EXIT_CODE
    except _rclpy.RCLError:
        if rclpy.ok():
            raise  # a real error, not the shutdown race
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
