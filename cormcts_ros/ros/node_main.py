"""The shared ``main()`` of the node executables: init, spin, clean shutdown, startup errors.

Jazzy idiom: spin until SIGINT/SIGTERM (``KeyboardInterrupt`` /
``ExternalShutdownException``), then ``destroy_node()`` and ``rclpy.try_shutdown()``.
One race is handled on top: when the signal handler shuts the context down while the
executor is between two waits, rclpy raises ``RCLError`` ("the given context is not
valid") instead of ExternalShutdownException; that is a shutdown too, not a crash. Any
other exception escaping a callback while running is logged and the node goes on
(:func:`spin_resiliently`).
A :class:`ParamsError` while building the node is reported by name and exits with 2;
``startup_errors`` maps further exception types raised while building or spinning to a
message and an exit code (the SUMO bridge: a missing extra; ``SystemExit`` from a node
that ends itself keeps its code).
"""

from __future__ import annotations

import gc
from typing import Callable, Mapping

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from cormcts_ros.ros.gc_policy import adopt_cycle_gc_policy
from cormcts_ros.ros.params import ParamsError

STARTUP_ERROR_EXIT_CODE = 2


ErrorReport = Callable[[BaseException], str]  # the fatal log message for an exception
CALLBACK_ERROR_THROTTLE_S = 2.0  # [s] a failing callback is logged at most this often


def spin_resiliently(node: Node, fatal: tuple[type[BaseException], ...] = ()) -> None:
    """Spin ``node`` until shutdown; an exception escaping one callback is logged and counted,
    and the node goes on (a malformed message taken from DDS must not end it). Exceptions of
    the ``fatal`` types, and shutdown, end the spin."""
    context = node.context
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    failures = 0
    try:
        while context.ok():
            try:
                executor.spin_once()
            except ExternalShutdownException:
                break  # SIGINT / SIGTERM shut the context down
            except fatal:
                raise
            except Exception as exc:  # noqa: BLE001 - keep the node alive, say what failed
                if not context.ok():
                    break  # the shutdown race: not a failure
                failures += 1
                node.get_logger().error(
                    f"a callback failed ({failures} so far), the node goes on: "
                    f"{type(exc).__name__}: {exc}",
                    throttle_duration_sec=CALLBACK_ERROR_THROTTLE_S,
                )
    finally:
        executor.shutdown()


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
        adopt_cycle_gc_policy()
        spin_resiliently(node, tuple(reports))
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
        gc.enable()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
