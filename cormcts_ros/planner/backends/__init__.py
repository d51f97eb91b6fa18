"""Backends of the planner core: who runs the shared math (``search.backend``).

- ``python``: the shared functions (:mod:`.shared`) run as plain Python; the tree search
  is the Python loop. No numba needed; slow, but the reference.
- ``numba``: the same functions compiled by numba (:mod:`.numba_backend`), and the tree
  search of fresh plans as one compiled loop (:mod:`.compiled_tree`) where it implements
  the configuration.
- ``auto`` (default): ``numba`` when it is installed and not disabled by numba's own
  ``NUMBA_DISABLE_JIT``, else ``python``.

Nothing compiles at import: :func:`kernels_for` loads a backend on first use, and
:func:`warm_up` compiles it (or loads numba's on-disk cache) so that no planning cycle
pays for it. Nodes and tools call :func:`warm_up` at startup.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import Callable

from cormcts_ros.planner.config import BACKENDS as BACKEND_NAMES

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class Kernels:
    """The shared math as one backend runs it (plain functions or compiled dispatchers)."""

    name: str  # "python" or "numba"
    simulate_step: Callable
    feasible_mask: Callable
    merge_speed_mps: Callable
    preferred_lane: Callable
    idm_extend: Callable
    search_loop: Callable | None  # the compiled tree search; None: the Python loop runs


def numba_unavailable_reason() -> str:
    """Why the numba backend cannot run here ('' when it can)."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0"):
        return "NUMBA_DISABLE_JIT is set"
    try:
        import numba  # noqa: F401
    except ImportError as exc:
        return f"numba is not installed ({exc}); pip install 'cormcts_ros[fast]'"
    return ""


def resolve_backend(name: str) -> str:
    """The backend ``name`` runs on: ``numba`` or ``python`` (``auto`` picks, see the module)."""
    if name not in BACKEND_NAMES:
        from cormcts_ros.planner.config import ConfigError

        raise ConfigError(f"search.backend: must be one of {BACKEND_NAMES}, got {name!r}")
    if name == "python":
        return "python"
    reason = numba_unavailable_reason()
    if reason:
        if name == "numba":
            _LOG.warning("search.backend numba: %s; running the Python backend", reason)
        return "python"
    return "numba"


_LOADED: dict[str, Kernels] = {}


def kernels_for(name: str = "auto") -> Kernels:
    """The kernels of backend ``name`` (loaded once per process, compiled on first call)."""
    resolved = resolve_backend(name)
    kernels = _LOADED.get(resolved)
    if kernels is None:
        if resolved == "numba":
            from cormcts_ros.planner.backends.numba_backend import numba_kernels

            kernels = numba_kernels()
        else:
            kernels = python_kernels()
        _LOADED[resolved] = kernels
    return kernels


def python_kernels() -> Kernels:
    """The shared functions themselves."""
    from cormcts_ros.planner import prediction, step_kernel

    return Kernels(
        "python",
        step_kernel.simulate_step,
        step_kernel.feasible_mask,
        step_kernel.merge_speed_mps,
        step_kernel.preferred_lane,
        prediction.idm_extend,
        None,
    )


def warm_up(name: str = "auto") -> Kernels:
    """Load backend ``name`` and compile it now (numba: or load its cache); returns its kernels."""
    kernels = kernels_for(name)
    if kernels.name == "numba":
        from cormcts_ros.planner.backends.numba_backend import compile_all

        compile_all()
    return kernels
