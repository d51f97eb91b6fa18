"""The COR-MCTS search loop compiled with numba over an array-based tree.

:meth:`CorMctsPlanner._search` spends most of a plan in Python: the UCB descent, node
objects, the backup, the expansion draw and the feasibility rule cost more per node than
the fused step kernel (:func:`kernels._step_loops`) itself. This module runs the same loop,
with the same arithmetic in the same order, as one compiled call over a struct-of-arrays
tree, the step kernel and the COR-MP scoring (:mod:`profit`, ``StepEvaluator._scored``)
included; afterwards it gives the root the :class:`TreeNode` children the Python loop
would have built, each building its own children from the arrays when first read (a
100 ms tree holds some 40,000 nodes, more than Python can turn into objects in time), so
the decision, its explanation, tree reuse and the debug dump are unchanged.

It is a pure speed-up with exact parity (``test/planner/backends/test_compiled_search.py``): the
Python loop remains the reference and runs whenever numba is missing or disabled
(``CORMCTS_NO_NUMBA``), the clock is injected (tests count clock reads), or the
configuration is one this loop does not implement (see :func:`supports`). Points of care:

- the expansion draws come from the planner's own ``numpy.random.Generator``: numba
  draws from the same bit generator, so the sequence (and the state left behind) is the
  Python loop's;
- the deadline is read from ``CLOCK_MONOTONIC``, the clock behind ``time.perf_counter``
  on Linux, before every expansion, as in the Python loop (at most one expansion late);
- values a compiled libm call could round differently are tabulated in Python once per
  plan: the comfort level (``math.hypot``), the discounted weights (``**``) and the sum of
  the expansion weights (``sum``).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Callable

import numpy as np

from cormcts_ros.planner.backends import kernels
from cormcts_ros.planner.config import PlannerConfig
from cormcts_ros.planner.maneuvers import (
    ALL_MANEUVERS,
    KEEP_LANE_MANEUVERS,
    Maneuver,
    lateral_peak_mps2,
)
from cormcts_ros.planner.profit import GRAVITY_MPS2, ResourceLevels, comfort_level
from cormcts_ros.planner.scene import MissionKind
from cormcts_ros.planner.step_model import EgoNodeState, Outcome, StepEvaluator

MANEUVER_COUNT = len(ALL_MANEUVERS)
INITIAL_CAPACITY_NODES = 4096  # [-] node slots allocated first (288 bytes each); grown x GROWTH_FACTOR when full
GROWTH_FACTOR = 4  # [-] so a tree never holds more than 4x the slots it uses
UNTRIED_NOT_COMPUTED = -1  # untried mask of a node never selected (TreeNode.untried is None)
LONG_NONE, LONG_COMMAND, LONG_MERGE_BRAKE = range(3)  # longitudinal peak of a step (see _comfort_table)
LONG_KINDS = 3

# Outcome codes: the step kernel's, plus a collision.
CODE_RUNNING, CODE_MISSION_DONE, CODE_OFF_ROAD, CODE_MISSION_FAILED = (
    kernels.STEP_RUNNING, kernels.STEP_MISSION_DONE, kernels.STEP_OFF_ROAD, kernels.STEP_MISSION_FAILED)
CODE_COLLISION = 4
OUTCOMES = {CODE_RUNNING: Outcome.RUNNING, CODE_MISSION_DONE: Outcome.MISSION_DONE, CODE_OFF_ROAD: Outcome.OFF_ROAD,
            CODE_MISSION_FAILED: Outcome.MISSION_FAILED, CODE_COLLISION: Outcome.COLLISION}

# Why the loop returned.
STOP_NODE_BUDGET, STOP_DEADLINE, STOP_ITERATION_CAP, STOP_EXHAUSTED, STOP_CAPACITY = range(5)
STOP_REASONS = {STOP_NODE_BUDGET: "node_budget", STOP_DEADLINE: "deadline", STOP_ITERATION_CAP: "iteration_cap",
                STOP_EXHAUSTED: "exhausted"}

# Columns of the node arrays: floats ...
(F_S, F_D, F_SPEED, F_ACCEL, F_VALUE, F_ACCUMULATED, F_SAFETY, F_SPEED_LEVEL, F_OBJECTIVE, F_COMFORT, F_APRIORI,
 F_ENERGY, F_BEST_RETURN, F_RETURN_SUM) = range(14)
NODE_FLOATS = 14
LEVEL_COLUMNS = slice(F_SAFETY, F_ENERGY + 1)  # in ResourceLevels field order
# ... and integers.
(I_PARENT, I_MANEUVER, I_DEPTH, I_LANE, I_SAMPLE, I_VISITS, I_OUTCOME, I_CLOSED, I_UNTRIED, I_CHILDREN, I_FAILED,
 I_HAS_LEVELS) = range(12)
NODE_INTS = 12

# Per (lane, maneuver) step commands (see evaluation.StepCommand): floats ...
(C_ACCEL, C_BOUND, C_TARGET_D, C_ORIGIN_START, C_ORIGIN_END, C_TARGET_START, C_TARGET_END, C_LIMIT) = range(8)
COMMAND_FLOATS = 8
# ... and integers.
C_TARGET, C_LANE_CHANGE, C_ORIGIN_IS_MISSION, C_TARGET_IS_MISSION = range(4)
COMMAND_INTS = 4

# Per-lane road data.
L_START, L_END, L_LIMIT = range(3)

# The float parameters of the search (``sp``).
(S_DT, S_EGO_HALF_LENGTH, S_EXPLORATION_C, S_DISCOUNT, S_UNSAFE_SAFETY, S_KEEP_LANE_BIAS, S_MISSION_CLOSE,
 S_APRIORI_LOOKAHEAD, S_LANE_END_BUFFER, S_NO_CHANGE_BEFORE_STOP, S_MIN_CHANGE_SPEED,
 S_STOP_LINE, S_LANE_CHANGE_S, S_OBJ_MIN_SPEED, S_OBJ_BUFFER, S_OBJ_MARGIN, S_MIN_GAP, S_TIME_HEADWAY,
 S_REAR_HEADWAY, S_DECEL, S_OVERSPEED_TOL, S_ROLL_G, S_AERO, S_ENERGY_REF, S_LOSS_AVERSION,
 S_W_SAFETY, S_W_SPEED, S_W_OBJECTIVE, S_W_COMFORT, S_W_APRIORI, S_W_ENERGY,
 S_R_SAFETY, S_R_SPEED, S_R_OBJECTIVE, S_R_COMFORT, S_R_APRIORI, S_R_ENERGY, S_DEADLINE, S_LANE_CHANGE_ACCEL,
 S_SPEED_LOOKAHEAD, S_MIXED_WEIGHT) = range(41)
SEARCH_FLOATS = 41
# The integer parameters (``ip``).
(P_LANES, P_SAMPLES, P_MAX_DEPTH, P_ENTER, P_LEAVE, P_MISSION_ACTIVE, P_MISSION_LANE, P_TURN_LEFT,
 P_INTERSECTION, P_AGENTS, P_COUNTS_BLOCKERS, P_NODE_LIMIT, P_ITERATION_CAP, P_BACKUP) = range(14)
SEARCH_INTS = 14
# Values of ``ip[P_BACKUP]``: the backups the compiled loop implements (SearchConfig.backup).
BACKUP_CODES = {"horizon_return": 0, "max_return": 1, "mixed_return": 2}

# The loop's running counters (``counters``), kept across calls when the arrays grow.
K_NODES, K_ITERATIONS, K_MAX_DEPTH = range(3)


def _clock_available() -> bool:
    """Whether the compiled loop can read ``time.perf_counter``'s clock itself (64-bit Linux)."""
    info = time.get_clock_info("perf_counter")
    return (sys.platform.startswith("linux") and sys.maxsize > 2**32 and hasattr(time, "CLOCK_MONOTONIC")
            and "CLOCK_MONOTONIC" in info.implementation)


def _kernel() -> Callable[..., int] | None:
    """The compiled search loop; None without numba (or ``CORMCTS_NO_NUMBA``) or where the
    compiled code cannot read ``time.perf_counter``'s clock."""
    if kernels.STEP_KERNEL is None or not _clock_available():
        return None
    from cormcts_ros.planner.backends import (
        compiled_search_loops as loops,  # numba-only code: imported only with numba
    )
    return loops.search_loops


def _warm_up(kernel: Callable[..., int]) -> None:
    """Compile (or load from numba's cache) now, so that no planning cycle pays for it.

    A one-node limit returns at once, but the whole loop is compiled for these types.
    """
    floats1, ints1 = np.zeros(1), np.zeros(1, dtype=np.int64)
    floats2, ints2 = np.zeros((1, 1)), np.zeros((1, 1), dtype=np.int64)
    node_f, node_i, children, failed = _root_arrays(EgoNodeState(0.0, 0.0, 0, 0.0, 0.0, 0), [], 1)
    ip = np.zeros(SEARCH_INTS, dtype=np.int64)
    ip[P_NODE_LIMIT] = 1
    kernel(node_f, node_i, children, failed, np.array([1, 0, 0], dtype=np.int64), np.zeros(2), floats2, floats2,
           np.zeros((4, 1)), np.zeros(kernels.PARAM_COUNT), np.zeros((1, MANEUVER_COUNT, COMMAND_FLOATS)),
           np.zeros((1, MANEUVER_COUNT, COMMAND_INTS), dtype=np.int64), np.zeros((2, MANEUVER_COUNT, LONG_KINDS, 2)),
           np.zeros((1, 3)), ints2, ints2, floats2, ints1, np.zeros(1 << MANEUVER_COUNT), floats1,
           np.zeros(SEARCH_FLOATS), ip, np.random.default_rng(0))


def supports(config: PlannerConfig, clock: Callable[[], float]) -> bool:
    """Whether a fresh plan may run the compiled loop (else the Python loop runs).

    Implemented: pruning on, the "horizon_return", "max_return" and "mixed_return" backups, the
    normalised UCB, on the real ``time.perf_counter`` (an injected clock is read from
    Python). The decision rule is applied afterwards in Python, so either rule works.
    """
    sc = config.search
    return (SEARCH_KERNEL is not None and clock is time.perf_counter and sc.pruning
            and sc.backup in BACKUP_CODES and sc.normalize_ucb)


# --- per-plan tables ------------------------------------------------------------------------

def _command_tables(evaluator: StepEvaluator) -> tuple[np.ndarray, np.ndarray]:
    """(floats, ints) of every (lane, maneuver) step command, shaped (lanes, 6, columns)."""
    lanes = evaluator.road.lane_count
    floats = np.zeros((lanes, MANEUVER_COUNT, COMMAND_FLOATS))
    ints = np.zeros((lanes, MANEUVER_COUNT, COMMAND_INTS), dtype=np.int64)
    for lane in range(lanes):
        for maneuver, c in evaluator._lane_commands(lane):
            floats[lane, maneuver] = (c.accel_mps2, c.bound_mps, c.target_d_m, c.origin_start_s_m, c.origin_end_s_m,
                                      c.target_start_s_m, c.target_end_s_m, c.limit_mps)
            ints[lane, maneuver] = (c.target, c.lane_change, c.origin_is_mission, c.target_is_mission)
    return floats, ints


def _comfort_table(evaluator: StepEvaluator, root_state: EgoNodeState, commands: np.ndarray) -> np.ndarray:
    """q_comfort by (origin, maneuver, longitudinal peak, lateral peak used).

    Origin ``lane`` for a node in that lane (its d is the lane centre) and ``lanes`` for
    the root (its d and lane are the ego's). The longitudinal peak is 0 (``LONG_NONE``),
    the command's |acceleration| (``LONG_COMMAND``) or, for a lane change braking to its
    merge speed, ``decel_mps2`` (``LONG_MERGE_BRAKE``); the lateral one the cosine
    profile's peak or 0 (``StepEvaluator._scored``): these values cover every step.
    """
    lanes = evaluator.road.lane_count
    profit_cfg = evaluator.config.profit
    maneuver_cfg = evaluator.config.maneuver
    table = np.zeros((lanes + 1, MANEUVER_COUNT, LONG_KINDS, 2))
    for origin in range(lanes + 1):
        lane, d0_m = ((origin, float(evaluator._centers[origin])) if origin < lanes
                      else (root_state.lane, root_state.d_m))
        for m in range(MANEUVER_COUNT):
            peak_lat = lateral_peak_mps2(d0_m, commands[lane, m, C_TARGET_D], maneuver_cfg.lane_change_duration_s)
            peaks_long = (0.0, abs(commands[lane, m, C_ACCEL]), abs(-maneuver_cfg.decel_mps2))
            for kind, peak_long in enumerate(peaks_long):
                for lat_used in (0, 1):
                    table[origin, m, kind, lat_used] = comfort_level(peak_long, peak_lat if lat_used else 0.0,
                                                                     profit_cfg)
    return table


def _road_tables(evaluator: StepEvaluator) -> tuple[np.ndarray, np.ndarray]:
    """(start, end, limit) per lane and, per lane, the lanes that continue beyond its end,
    nearest first (``StepEvaluator._continuing_lane_toward``; padded with -1)."""
    road = evaluator.road
    lanes = road.lane_count
    lane_data = np.array([(lane.start_s_m, lane.end_s_m, lane.speed_limit_mps) for lane in road.lanes], dtype=float)
    continuing = np.full((lanes, max(lanes - 1, 1)), -1, dtype=np.int64)
    for lane in range(lanes):
        end = lane_data[lane, L_END]
        ordered = sorted((i for i in range(lanes) if i != lane and lane_data[i, L_END] > end),
                         key=lambda i: (abs(i - lane), i))
        continuing[lane, : len(ordered)] = ordered
    return lane_data, continuing


def _member_tables(evaluator: StepEvaluator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(columns, half length sums, counts) of the agents in each lane (``_lane_members``)."""
    lanes = evaluator.road.lane_count
    members = [evaluator._lane_members(lane) for lane in range(lanes)]
    width = max([len(m) for m in members] + [1])
    columns = np.zeros((lanes, width), dtype=np.int64)
    half_lengths = np.zeros((lanes, width))
    counts = np.zeros(lanes, dtype=np.int64)
    for lane, lane_members in enumerate(members):
        counts[lane] = len(lane_members)
        for k, (column, half_length_m) in enumerate(lane_members):
            columns[lane, k], half_lengths[lane, k] = column, half_length_m
    return columns, half_lengths, counts


def _draw_weight_sums(keep_lane_bias: float) -> np.ndarray:
    """sum(weights) of ``draw_maneuver`` after a lane change, for every untried mask."""
    sums = np.zeros(1 << MANEUVER_COUNT)
    for mask in range(1 << MANEUVER_COUNT):
        untried = [m for m in ALL_MANEUVERS if mask >> m & 1]
        sums[mask] = sum([keep_lane_bias if m in KEEP_LANE_MANEUVERS else 1.0 for m in untried])
    return sums


def _discount_weights(discount: float, max_depth: int) -> np.ndarray:
    """``mcts.discounted_weight(k)`` for k = 0 .. max_depth + 1 (Python's ``**``, tabulated)."""
    from cormcts_ros.planner.search.mcts import discounted_weight  # here: mcts imports this module
    return np.array([discounted_weight(k, discount) for k in range(max_depth + 2)])


def _float_params(evaluator: StepEvaluator, deadline: float, unsafe_safety_level: float) -> np.ndarray:
    """The float parameters ``sp`` of the loop (layout ``S_*``)."""
    cfg = evaluator.config
    pc, sc, rules, mission = cfg.profit, cfg.search, cfg.rules, evaluator.scene.mission
    intersection = evaluator.road.intersection
    w, ref = pc.weights, pc.references
    sp = np.zeros(SEARCH_FLOATS)
    sp[S_DT] = evaluator.dt_s
    sp[S_EGO_HALF_LENGTH] = evaluator.ego_half_length_m
    sp[S_EXPLORATION_C] = sc.exploration_c
    sp[S_DISCOUNT] = sc.discount
    sp[S_UNSAFE_SAFETY] = unsafe_safety_level
    sp[S_KEEP_LANE_BIAS] = sc.keep_lane_bias
    sp[S_MISSION_CLOSE] = mission.close_s_m  # (the window's opening is in the step kernel's params)
    sp[S_APRIORI_LOOKAHEAD] = pc.apriori_lookahead_m
    sp[S_LANE_END_BUFFER] = rules.lane_end_buffer_m
    sp[S_NO_CHANGE_BEFORE_STOP] = rules.no_lane_change_before_intersection_m
    sp[S_MIN_CHANGE_SPEED] = rules.min_lane_change_speed_mps
    sp[S_STOP_LINE] = intersection.stop_line_s_m if intersection is not None else math.inf
    sp[S_LANE_CHANGE_S] = cfg.maneuver.lane_change_duration_s
    sp[S_OBJ_MIN_SPEED], sp[S_OBJ_BUFFER], sp[S_OBJ_MARGIN] = (pc.objective_min_speed_mps, pc.objective_buffer_m,
                                                                pc.objective_margin_m)
    sp[S_MIN_GAP], sp[S_TIME_HEADWAY], sp[S_REAR_HEADWAY] = (pc.safety_min_gap_m, pc.safety_time_headway_s,
                                                              pc.rear_time_headway_s)
    sp[S_DECEL] = cfg.maneuver.decel_mps2
    sp[S_LANE_CHANGE_ACCEL] = cfg.maneuver.lane_change_accel_mps2
    sp[S_SPEED_LOOKAHEAD] = pc.speed_lookahead_m
    sp[S_OVERSPEED_TOL] = pc.overspeed_tolerance
    sp[S_ROLL_G] = pc.energy_roll_coeff * GRAVITY_MPS2  # the same product as specific_traction_power_w_per_kg
    sp[S_AERO], sp[S_ENERGY_REF] = pc.energy_aero_per_mass, pc.energy_ref_power_w_per_kg
    sp[S_LOSS_AVERSION] = pc.loss_aversion
    sp[S_W_SAFETY: S_W_ENERGY + 1] = (w.safety, w.speed, w.objective, w.comfort, w.apriori_lane, w.energy)
    sp[S_R_SAFETY: S_R_ENERGY + 1] = (ref.safety, ref.speed, ref.objective, ref.comfort, ref.apriori_lane,
                                      ref.energy)
    sp[S_DEADLINE] = deadline
    sp[S_MIXED_WEIGHT] = cfg.search.mixed_max_weight
    return sp


def _int_params(evaluator: StepEvaluator, node_limit: int, iteration_cap: int) -> np.ndarray:
    """The integer parameters ``ip`` of the loop (layout ``P_*``)."""
    cfg, mission = evaluator.config, evaluator.scene.mission
    ip = np.zeros(SEARCH_INTS, dtype=np.int64)
    ip[P_LANES] = evaluator.road.lane_count
    ip[P_SAMPLES] = cfg.maneuver.samples_per_step
    ip[P_MAX_DEPTH] = cfg.search.max_depth
    ip[P_ENTER], ip[P_LEAVE] = evaluator._enter_index, evaluator._leave_index
    ip[P_MISSION_ACTIVE] = evaluator._mission_active
    ip[P_MISSION_LANE] = mission.target_lane if mission.target_lane is not None else -1
    ip[P_TURN_LEFT] = mission.kind is MissionKind.TURN_LEFT
    ip[P_INTERSECTION] = evaluator.road.intersection is not None
    ip[P_AGENTS] = len(evaluator.agents)
    ip[P_COUNTS_BLOCKERS] = cfg.profit.objective_counts_blockers
    ip[P_NODE_LIMIT] = node_limit
    ip[P_ITERATION_CAP] = iteration_cap
    ip[P_BACKUP] = BACKUP_CODES.get(cfg.search.backup, BACKUP_CODES["horizon_return"])
    return ip


# --- the tree arrays --------------------------------------------------------------------------

def _root_arrays(root_state: EgoNodeState, root_untried: list[Maneuver], capacity: int) -> tuple[np.ndarray, ...]:
    """Node arrays with the root (slot 0) filled in, as ``CorMctsPlanner._fresh_plan`` builds it."""
    node_f = np.zeros((capacity, NODE_FLOATS))
    node_i = np.zeros((capacity, NODE_INTS), dtype=np.int64)
    children = np.zeros((capacity, MANEUVER_COUNT), dtype=np.int64)
    failed = np.zeros((capacity, MANEUVER_COUNT), dtype=np.int64)
    node_f[0, F_S], node_f[0, F_D] = root_state.s_m, root_state.d_m
    node_f[0, F_SPEED], node_f[0, F_ACCEL] = root_state.speed_mps, root_state.accel_mps2
    node_i[0, I_PARENT] = -1
    node_i[0, I_MANEUVER] = -1
    node_i[0, I_LANE], node_i[0, I_SAMPLE] = root_state.lane, root_state.sample
    node_i[0, I_UNTRIED] = sum(1 << int(m) for m in root_untried)
    return node_f, node_i, children, failed


def _grown(arrays: tuple[np.ndarray, ...], capacity: int) -> tuple[np.ndarray, ...]:
    """The node arrays with room for ``capacity`` nodes (contents kept)."""
    out = []
    for array in arrays:
        bigger = np.zeros((capacity,) + array.shape[1:], dtype=array.dtype)
        bigger[: array.shape[0]] = array
        out.append(bigger)
    return tuple(out)


def run_search(root, evaluator: StepEvaluator, deadline: float, node_limit: int, rng: np.random.Generator,
               unsafe_safety_level: float, iteration_cap: int) -> tuple[int, int, int, str, float, float]:
    """Run the compiled loop from the fresh ``root`` (a ``TreeNode`` with only ``untried`` set)
    and attach the tree it grew below ``root``.

    Returns (nodes, iterations, max depth, stop reason, lowest U/m, highest U/m) like
    ``CorMctsPlanner._search`` plus the value bounds it leaves behind.
    """
    assert SEARCH_KERNEL is not None and root.untried is not None
    cfg = evaluator.config
    samples = cfg.maneuver.samples_per_step
    evaluator.forecast.ensure(cfg.search.max_depth * samples)  # every row the tree can read, once
    command_f, command_i = _command_tables(evaluator)
    comfort = _comfort_table(evaluator, root.state, command_f)
    lane_data, continuing = _road_tables(evaluator)
    member_columns, member_half_lengths, member_counts = _member_tables(evaluator)
    draw_sums = _draw_weight_sums(cfg.search.keep_lane_bias)
    weights = _discount_weights(cfg.search.discount, cfg.search.max_depth)
    sp = _float_params(evaluator, deadline, unsafe_safety_level)
    ip = _int_params(evaluator, node_limit, iteration_cap)
    counters = np.array([1, 0, 0], dtype=np.int64)
    bounds = np.array([math.inf, -math.inf])
    arrays = _root_arrays(root.state, root.untried, min(node_limit, INITIAL_CAPACITY_NODES))
    forecast = evaluator.forecast
    while True:
        stop = SEARCH_KERNEL(*arrays, counters, bounds, forecast.s_rows, forecast.v_rows, evaluator._agent_rows,
                             evaluator._params, command_f, command_i, comfort, lane_data, continuing, member_columns,
                             member_half_lengths, member_counts, draw_sums, weights, sp, ip, rng)
        if stop != STOP_CAPACITY:
            break
        arrays = _grown(arrays, min(node_limit, GROWTH_FACTOR * arrays[0].shape[0]))
    attach_tree(root, arrays)
    return (int(counters[K_NODES]), int(counters[K_ITERATIONS]), int(counters[K_MAX_DEPTH]), STOP_REASONS[stop],
            float(bounds[0]), float(bounds[1]))


class _PendingChildren:
    """The children of a node not built yet: the tree arrays and the node's slot in them."""

    __slots__ = ("arrays", "slot")

    def __init__(self, arrays: tuple[np.ndarray, ...], slot: int) -> None:
        self.arrays = arrays
        self.slot = slot


_LAZY_CLASSES: dict[type, type] = {}


def _lazy_class(base: type) -> type:
    """A subclass of the node class ``base`` whose ``children`` are built on first access.

    A large tree (tens of thousands of nodes at a 100 ms deadline) would take longer to
    build as objects than to search; the decision reads only the root's children and a
    few best paths. On first access a node builds its children (as lazy nodes again) and
    turns into a plain ``base`` node, so later code pays nothing.
    """
    cls = _LAZY_CLASSES.get(base)
    if cls is not None:
        return cls
    slot = base.__dict__["children"]

    def get_children(node):
        children = slot.__get__(node, base)
        if type(children) is _PendingChildren:
            children = _build_children(node, children.arrays, children.slot, base)
            slot.__set__(node, children)
            node.__class__ = base
        return children

    def set_children(node, children) -> None:
        slot.__set__(node, children)

    cls = type(f"Lazy{base.__name__}", (base,), {"__slots__": (), "children": property(get_children, set_children),
                                                  "__doc__": _lazy_class.__doc__})
    _LAZY_CLASSES[base] = cls
    return cls


def attach_tree(root, arrays: tuple[np.ndarray, ...]) -> None:
    """Give ``root`` its statistics and children from the tree arrays (slot 0)."""
    node_f, node_i, _, failed = arrays
    _fill(root, node_f[0].tolist(), node_i[0].tolist(), failed[0].tolist())
    root.children = _build_children(root, arrays, 0, type(root))


def _build_children(parent, arrays: tuple[np.ndarray, ...], slot: int, base: type) -> list:
    """The ``base`` nodes (lazy until their children are read) below array node ``slot``;
    pruned nodes are not among them."""
    node_f, node_i, children, failed = arrays
    cls = _lazy_class(base)
    pending_slot = base.__dict__["children"]
    out = []
    for child_slot in children[slot, : node_i[slot, I_CHILDREN]].tolist():
        f, i = node_f[child_slot].tolist(), node_i[child_slot].tolist()
        node = cls.__new__(cls)
        node.maneuver = ALL_MANEUVERS[i[I_MANEUVER]]
        node.parent = parent
        node.depth = i[I_DEPTH]
        node.state = EgoNodeState(f[F_S], f[F_D], i[I_LANE], f[F_SPEED], f[F_ACCEL], i[I_SAMPLE])
        node.value = f[F_VALUE]
        node.outcome = OUTCOMES[i[I_OUTCOME]]
        node.levels = ResourceLevels(*f[LEVEL_COLUMNS]) if i[I_HAS_LEVELS] else None
        node.best_return = f[F_BEST_RETURN]
        _fill(node, f, i, failed[child_slot].tolist())
        pending_slot.__set__(node, _PendingChildren(arrays, child_slot))
        out.append(node)
    return out


def _fill(node, f: list, i: list, failed_row: list) -> None:
    """The search statistics of one node from its array rows."""
    node.visits = i[I_VISITS]
    node.accumulated = f[F_ACCUMULATED]
    node.return_sum = f[F_RETURN_SUM]
    node.closed = bool(i[I_CLOSED])
    mask = i[I_UNTRIED]
    node.untried = None if mask == UNTRIED_NOT_COMPUTED else [m for m in ALL_MANEUVERS if mask >> m & 1]
    node.failed = [ALL_MANEUVERS[m] for m in failed_row[: i[I_FAILED]]]


SEARCH_KERNEL = _kernel()
if SEARCH_KERNEL is not None:
    _warm_up(SEARCH_KERNEL)
BACKEND = "numba" if SEARCH_KERNEL is not None else "python"
