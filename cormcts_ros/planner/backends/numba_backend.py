"""The numba backend: the shared math compiled (loaded by :func:`..kernels_for` on demand).

Importing this module registers every shared function (:mod:`.shared`) with numba and
creates the compiled entry points; nothing compiles until they are first called or
:func:`compile_all` runs (the planner's ``warm_up``). Compiled code is cached on disk
(numba's ``cache=True``), so later processes load it instead of compiling.

numba re-validates a cached function against its own source file only, but the entry
points inline shared functions from several modules. A digest of all those modules is
kept next to the cache; when it changes, every cache entry of ours is dropped
(``Dispatcher._cache.flush``) before anything compiles.
"""

from __future__ import annotations

import hashlib
import logging
import sys
import time
from pathlib import Path

import numba
from numba.extending import register_jitable

from cormcts_ros.planner.backends import Kernels, shared

_LOG = logging.getLogger(__name__)

shared.on_mark(
    register_jitable
)  # every shared function, now and later, is callable from compiled code

from cormcts_ros.planner import prediction, step_kernel  # noqa: E402 - after the registration hook
from cormcts_ros.planner.backends import compiled_tree  # noqa: E402
from cormcts_ros.planner.search import tree  # noqa: E402,F401 - its shared rules are registered on import

_jit = numba.njit(cache=True, nogil=True)
simulate_step = _jit(step_kernel.simulate_step)
feasible_mask = _jit(step_kernel.feasible_mask)
merge_speed_mps = _jit(step_kernel.merge_speed_mps)
preferred_lane = _jit(step_kernel.preferred_lane)
idm_extend = _jit(prediction.idm_extend)
search_loop = compiled_tree.search_loop if compiled_tree.clock_available() else None

DEPENDENCY_STAMP_NAME = "cormcts_ros_kernels.deps"


def _dispatchers() -> list:
    entry = [simulate_step, feasible_mask, merge_speed_mps, preferred_lane, idm_extend]
    loop = [
        f for f in vars(compiled_tree).values() if isinstance(f, numba.core.registry.CPUDispatcher)
    ]
    return entry + loop


def _dependency_digest() -> str:
    modules = {func.__module__ for func in shared.SHARED_FUNCTIONS} | {
        __name__,
        compiled_tree.__name__,
    }
    digest = hashlib.sha256(numba.__version__.encode())
    for name in sorted(modules):
        digest.update(Path(sys.modules[name].__file__).read_bytes())
    return digest.hexdigest()


def _flush_if_stale() -> None:
    dispatchers = _dispatchers()
    stamp = Path(compiled_tree.search_loop._cache.cache_path) / DEPENDENCY_STAMP_NAME
    digest = _dependency_digest()
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    for dispatcher in dispatchers:
        dispatcher._cache.flush()
    try:
        stamp.write_text(digest)
    except OSError:
        pass  # an unwritable cache: numba then compiles every time anyway


_flush_if_stale()


def numba_kernels() -> Kernels:
    """The compiled kernels (compiled on first call)."""
    return Kernels(
        "numba",
        simulate_step,
        feasible_mask,
        merge_speed_mps,
        preferred_lane,
        idm_extend,
        search_loop,
    )


def compile_all() -> float:
    """Compile (or load from the cache) every entry point for the types the planner passes;
    returns the seconds it took."""
    from cormcts_ros.planner.config import PlannerConfig
    from cormcts_ros.planner.maneuvers import Maneuver
    from cormcts_ros.planner.road import Lane, Road
    from cormcts_ros.planner.scene import Agent, EgoState, Mission, Scene
    from cormcts_ros.planner.search.mcts import CorMctsPlanner
    from cormcts_ros.planner.step_model import StepModel

    start = time.perf_counter()
    scene = Scene.build(
        EgoState(0.0, 0.0, 10.0),
        [Agent(1, 30.0, 0.0, 8.0), Agent(2, -20.0, 3.5, 12.0)],
        Road((Lane(), Lane())),
        Mission.drive_on(),
    )
    config = PlannerConfig()
    CorMctsPlanner(config).plan(scene)  # the compiled loop, where this machine has it
    model = StepModel(scene, config, numba_kernels())
    root = model.root_state()
    model.feasible_maneuvers(root, config.maneuver.samples_per_step)
    model.merge_speed_mps(root, 1)
    model.preferred_lane(0.0)
    model.step(root, Maneuver.CHANGE_LANE_LEFT, config.maneuver.samples_per_step)
    elapsed = time.perf_counter() - start
    _LOG.debug("numba backend ready in %.2f s", elapsed)
    return elapsed
