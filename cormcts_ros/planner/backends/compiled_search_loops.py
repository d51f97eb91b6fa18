"""The numba code of :mod:`compiled_search` (imported only when numba is available).

Each function mirrors one piece of the Python search, with the same arithmetic in the same
order (the function it mirrors is named in its docstring). ``min``/``max`` of Python are
written out as comparisons so that ties and NaN resolve the way Python resolves them: the
first argument is kept unless a later one is strictly smaller (larger).

Tree layout (struct of arrays, slot 0 = the root): ``node_f``/``node_i`` rows hold a
node's floats/integers (columns ``F_*``/``I_*`` of :mod:`compiled_search`), ``children``
its child slots in insertion order, ``failed`` the maneuvers whose step failed from it
(pruned), in order. ``I_UNTRIED`` is a bit mask over the maneuvers, -1 before the node
was first selected (``TreeNode.untried is None``); bit order = Maneuver order = the order
of the Python list.
"""

from __future__ import annotations

import hashlib
import math
import sys
import time
from pathlib import Path

import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from cormcts_ros.planner import maneuvers
from cormcts_ros.planner import step_model as evaluation
from cormcts_ros.planner.backends import compiled_search, kernels
from cormcts_ros.planner.backends.compiled_search import (
    BACKUP_CODES,
    C_ACCEL,
    C_BOUND,
    C_LANE_CHANGE,
    C_LIMIT,
    C_ORIGIN_END,
    C_ORIGIN_IS_MISSION,
    C_ORIGIN_START,
    C_TARGET,
    C_TARGET_D,
    C_TARGET_END,
    C_TARGET_IS_MISSION,
    C_TARGET_START,
    CODE_COLLISION,
    CODE_MISSION_DONE,
    CODE_RUNNING,
    F_ACCEL,
    F_ACCUMULATED,
    F_BEST_RETURN,
    F_D,
    F_ENERGY,
    F_RETURN_SUM,
    F_S,
    F_SAFETY,
    F_SPEED,
    F_VALUE,
    I_CHILDREN,
    I_CLOSED,
    I_DEPTH,
    I_FAILED,
    I_HAS_LEVELS,
    I_LANE,
    I_MANEUVER,
    I_OUTCOME,
    I_PARENT,
    I_SAMPLE,
    I_UNTRIED,
    I_VISITS,
    K_ITERATIONS,
    K_MAX_DEPTH,
    K_NODES,
    L_END,
    L_LIMIT,
    L_START,
    LONG_COMMAND,
    LONG_MERGE_BRAKE,
    LONG_NONE,
    MANEUVER_COUNT,
    P_AGENTS,
    P_BACKUP,
    P_COUNTS_BLOCKERS,
    P_ENTER,
    P_INTERSECTION,
    P_ITERATION_CAP,
    P_LANES,
    P_LEAVE,
    P_MAX_DEPTH,
    P_MISSION_ACTIVE,
    P_MISSION_LANE,
    P_NODE_LIMIT,
    P_SAMPLES,
    P_TURN_LEFT,
    S_AERO,
    S_APRIORI_LOOKAHEAD,
    S_DEADLINE,
    S_DECEL,
    S_DISCOUNT,
    S_DT,
    S_EGO_HALF_LENGTH,
    S_ENERGY_REF,
    S_EXPLORATION_C,
    S_KEEP_LANE_BIAS,
    S_LANE_CHANGE_ACCEL,
    S_LANE_CHANGE_S,
    S_LANE_END_BUFFER,
    S_LOSS_AVERSION,
    S_MIN_CHANGE_SPEED,
    S_MIN_GAP,
    S_MISSION_CLOSE,
    S_MIXED_WEIGHT,
    S_NO_CHANGE_BEFORE_STOP,
    S_OBJ_BUFFER,
    S_OBJ_MARGIN,
    S_OBJ_MIN_SPEED,
    S_OVERSPEED_TOL,
    S_R_SAFETY,
    S_REAR_HEADWAY,
    S_ROLL_G,
    S_SPEED_LOOKAHEAD,
    S_STOP_LINE,
    S_TIME_HEADWAY,
    S_UNSAFE_SAFETY,
    S_W_SAFETY,
    STOP_CAPACITY,
    STOP_DEADLINE,
    STOP_EXHAUSTED,
    STOP_ITERATION_CAP,
    STOP_NODE_BUDGET,
    UNTRIED_NOT_COMPUTED,
)
from cormcts_ros.planner.maneuvers import KEEP_LANE_MANEUVERS, Maneuver
from cormcts_ros.planner.step_model import MISSION_LATERAL_TOLERANCE_M, STANDSTILL_MPS

NS_PER_S = 1_000_000_000
ACCELERATE_MIN_MARGIN_MPS = 1e-3  # StepEvaluator.feasible_maneuvers: no accelerating this close to the bound
SPAN_EPSILON = 1e-12  # select_child: a smaller value range counts as none
PASS_MIN_SPEED_DIFF_MPS = 0.1  # profit.pass_or_yield_distance_m
MOVING_MPS = 0.1  # profit.pass_or_yield_distance_m: the other vehicle moves
LEFT, RIGHT = int(Maneuver.CHANGE_LANE_LEFT), int(Maneuver.CHANGE_LANE_RIGHT)
ACCELERATE, DECELERATE, STOP = (int(Maneuver.KEEP_LANE_ACCELERATE), int(Maneuver.KEEP_LANE_DECELERATE),
                                int(Maneuver.STOP))
KEEP_LANE_MASK = sum(1 << int(m) for m in KEEP_LANE_MANEUVERS)  # favoured after a lane change
STEP = kernels.STEP_KERNEL
BACKUP_MAX_RETURN = BACKUP_CODES["max_return"]  # ip[P_BACKUP] of mcts.backpropagate_max_return (mixed, w = 1)
BACKUP_MIXED_RETURN = BACKUP_CODES["mixed_return"]  # ip[P_BACKUP] of mcts.backpropagate_mixed_return

jit = numba.njit(cache=True, nogil=True)


@intrinsic
def _monotonic_ns(typingctx):
    """clock_gettime(CLOCK_MONOTONIC) in ns, called by symbol from compiled code (cacheable;
    a 64-bit ``struct timespec``, see ``compiled_search._clock_available``)."""
    def codegen(context, builder, signature, args):
        i64, i32 = ir.IntType(64), ir.IntType(32)
        timespec = ir.LiteralStructType([i64, i64])
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i32, [i32, timespec.as_pointer()]),
                                            "clock_gettime")
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(fn, [ir.Constant(i32, time.CLOCK_MONOTONIC), ts])
        sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
        nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
        return builder.add(builder.mul(sec, ir.Constant(i64, NS_PER_S)), nsec)
    return types.int64(), codegen


@jit
def perf_counter_s():
    """``time.perf_counter()``: the same clock, converted to seconds as CPython does."""
    ns = _monotonic_ns()
    if ns % NS_PER_S == 0:
        return float(ns // NS_PER_S)
    return float(ns) / 1e9


# --- COR-MP (profit.py, StepEvaluator._scored and helpers) -------------------------------------

@jit
def _clip01(x):
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@jit
def _utility(level, reference, loss_aversion):
    """profit.loss_averse_utility."""
    if level >= reference:
        return level
    return reference - loss_aversion * (reference - level)


@jit
def _profit_value(levels, sp):
    """profit.profit_value over ``levels`` in ResourceLevels order."""
    lam = sp[S_LOSS_AVERSION]
    value = sp[S_W_SAFETY] * _utility(levels[0], sp[S_R_SAFETY], lam)
    for k in range(1, 6):
        value = value + sp[S_W_SAFETY + k] * _utility(levels[k], sp[S_R_SAFETY + k], lam)
    return _clip01(value)


@jit
def _speed_level(mean_speed_mps, leader_speed_mps, limit_mps, tolerance):
    """profit.speed_level with profit.sustainable_speed_mps."""
    leader = 0.0 if 0.0 > leader_speed_mps else leader_speed_mps
    sustainable = leader if leader < limit_mps else limit_mps
    ratio = (0.0 if 0.0 > mean_speed_mps else mean_speed_mps) / limit_mps
    if ratio > 1.0 + tolerance:
        return _clip01(1.0 - (ratio - 1.0 - tolerance))
    level = ratio
    cap = (0.0 if 0.0 > sustainable else sustainable) / limit_mps
    if cap < level:
        level = cap
    if 1.0 < level:
        level = 1.0
    return level


@jit
def _energy_level(mean_speed_mps, mean_accel_mps2, sp):
    """profit.energy_level of profit.specific_traction_power_w_per_kg."""
    v = 0.0 if 0.0 > mean_speed_mps else mean_speed_mps
    power = v * (mean_accel_mps2 + sp[S_ROLL_G] + sp[S_AERO] * v * v)
    power = power if power > 0.0 else 0.0
    return 1.0 - _clip01(power / sp[S_ENERGY_REF])


@jit
def _objective_level(available_m, needed_m, margin_m):
    """profit.objective_level."""
    if needed_m <= 0.0:
        return 1.0
    if not math.isfinite(available_m):
        return 1.0
    return _clip01((available_m - needed_m) / margin_m)


@jit
def _pass_or_yield_m(ahead_m, behind_m, ego_speed_mps, other_speed_mps, brake_mps2):
    """profit.pass_or_yield_distance_m."""
    if ahead_m <= 0.0 or behind_m <= 0.0:
        return 0.0
    dv = ego_speed_mps - other_speed_mps
    pass_m = ego_speed_mps * ahead_m / dv if dv > PASS_MIN_SPEED_DIFF_MPS else math.inf
    t_yield = (dv + math.sqrt(dv * dv + 2.0 * brake_mps2 * behind_m)) / brake_mps2
    t_stop = ego_speed_mps / brake_mps2
    if t_yield > t_stop:
        yield_m = 0.5 * ego_speed_mps * t_stop if other_speed_mps > MOVING_MPS else math.inf
    else:
        yield_m = ego_speed_mps * t_yield - 0.5 * brake_mps2 * t_yield * t_yield
    return yield_m if yield_m < pass_m else pass_m


@jit
def _needed_m(s_m, lane, speed_mps, sample, target_lane, fs, fv, member_columns, member_half_lengths,
              member_counts, sp, ip):
    """StepEvaluator._needed_m: lane changes owed plus passing / yielding to a blocker."""
    changes = target_lane - lane
    if changes == 0:
        return 0.0
    per_change = (speed_mps if not sp[S_OBJ_MIN_SPEED] > speed_mps else sp[S_OBJ_MIN_SPEED]) \
        * sp[S_LANE_CHANGE_S] + sp[S_OBJ_BUFFER]
    needed = abs(changes) * per_change
    if ip[P_AGENTS] == 0 or ip[P_COUNTS_BLOCKERS] == 0:
        return needed
    side = lane + (1 if changes > 0 else -1)
    if side < 0 or side >= ip[P_LANES] or member_counts[side] == 0:
        return needed
    ego_headway_m = speed_mps * sp[S_TIME_HEADWAY]
    extra = 0.0
    for k in range(member_counts[side]):
        j = member_columns[side, k]
        half_lengths_m = member_half_lengths[side, k]
        ds = fs[sample, j] - s_m
        other_speed_mps = fv[sample, j]
        ahead_m = ds + half_lengths_m + sp[S_MIN_GAP] + other_speed_mps * sp[S_REAR_HEADWAY]
        behind_m = half_lengths_m + sp[S_MIN_GAP] + ego_headway_m - ds
        if ahead_m > 0.0 and behind_m > 0.0:
            distance = _pass_or_yield_m(ahead_m, behind_m, speed_mps, other_speed_mps, sp[S_DECEL])
            if distance > extra:
                extra = distance
    return needed + extra


@jit
def _objective(s_m, lane, speed_mps, sample, fs, fv, lane_data, continuing, member_columns, member_half_lengths,
               member_counts, sp, ip):
    """StepEvaluator._objective with _lane_end_escape and _continuing_lane_toward."""
    if not 0 <= lane < ip[P_LANES]:
        return 0.0
    level = 1.0
    lane_end = lane_data[lane, L_END]
    if math.isfinite(lane_end) and not (ip[P_TURN_LEFT] != 0 and ip[P_MISSION_LANE] == lane):
        other = -1
        for k in range(continuing.shape[1]):
            index = continuing[lane, k]
            if index < 0:
                break
            if lane_data[index, L_START] <= s_m <= lane_data[index, L_END]:
                other = index
                break
        if other >= 0:
            available = lane_end - s_m - sp[S_EGO_HALF_LENGTH]
            q = _objective_level(available, _needed_m(s_m, lane, speed_mps, sample, other, fs, fv, member_columns,
                                                      member_half_lengths, member_counts, sp, ip), sp[S_OBJ_MARGIN])
            if q < level:
                level = q
    if ip[P_MISSION_ACTIVE] != 0:
        available = sp[S_MISSION_CLOSE] - s_m
        q = _objective_level(available, _needed_m(s_m, lane, speed_mps, sample, ip[P_MISSION_LANE], fs, fv,
                                                  member_columns, member_half_lengths, member_counts, sp, ip),
                             sp[S_OBJ_MARGIN])
        if q < level:
            level = q
    return level


@jit
def _preferred_lane(s_m, lane_data, sp, ip):
    """StepEvaluator.preferred_lane."""
    if ip[P_MISSION_ACTIVE] != 0 and sp[S_MISSION_CLOSE] - s_m <= sp[S_APRIORI_LOOKAHEAD]:
        return ip[P_MISSION_LANE]
    for lane in range(ip[P_LANES]):
        if lane_data[lane, L_START] <= s_m <= lane_data[lane, L_END]:
            return lane
    return 0


# --- the step (StepEvaluator.step_fused + _scored) --------------------------------------------

@jit
def _merge_speed_mps(lane, s0, sample, fs, fv, lane_data, member_columns, member_half_lengths, member_counts, sp, ip):
    """StepEvaluator.merge_speed_mps: the limit of ``lane``, capped by its slowest agent ahead."""
    limit = lane_data[lane, L_LIMIT]
    if ip[P_AGENTS] == 0 or member_counts[lane] == 0:
        return limit
    found = False
    slowest = math.inf
    for k in range(member_counts[lane]):
        j = member_columns[lane, k]
        s_j = fs[sample, j]
        if s_j > s0 and s_j - s0 - member_half_lengths[lane, k] < sp[S_SPEED_LOOKAHEAD]:
            if not found or fv[sample, j] < slowest:
                slowest = fv[sample, j]
            found = True
    if not found:
        return limit
    leader = 0.0 if 0.0 > slowest else slowest  # profit.sustainable_speed_mps
    return leader if leader < limit else limit


@jit
def _expand_step(node_f, node_i, parent, slot, m, fs, fv, agent_rows, step_params, command_f, command_i, comfort,
                 lane_data, continuing, member_columns, member_half_lengths, member_counts, sp, ip):
    """Simulate maneuver ``m`` from node ``parent`` and write the child's state, value and
    levels into ``slot`` (StepEvaluator.step_fused and StepEvaluator._scored)."""
    s0, d0, v0 = node_f[parent, F_S], node_f[parent, F_D], node_f[parent, F_SPEED]
    lane, sample = node_i[parent, I_LANE], node_i[parent, I_SAMPLE]
    samples = ip[P_SAMPLES]
    cf = command_f[lane, m]
    ci = command_i[lane, m]
    target = ci[C_TARGET]
    accel = cf[C_ACCEL]
    bound = cf[C_BOUND]
    long_kind = LONG_COMMAND
    if ci[C_LANE_CHANGE] != 0:  # StepEvaluator.longitudinal_command with the state: toward the merge speed
        bound = _merge_speed_mps(min(max(target, 0), ip[P_LANES] - 1), s0, sample, fs, fv, lane_data, member_columns,
                                 member_half_lengths, member_counts, sp, ip)
        if v0 > bound:
            accel, long_kind = -sp[S_DECEL], LONG_MERGE_BRAKE
        else:
            accel = sp[S_LANE_CHANGE_ACCEL]
    d_target = cf[C_TARGET_D]
    code, used, s_end, v_end, a_end, d_end, gap_ratio, leader_speed, collided = STEP(
        fs, fv, agent_rows, step_params, sample, samples, s0, d0, v0, accel, bound, d_target,
        ci[C_LANE_CHANGE] != 0, ip[P_ENTER], ip[P_LEAVE], cf[C_ORIGIN_START], cf[C_ORIGIN_END], cf[C_TARGET_START],
        cf[C_TARGET_END], ci[C_ORIGIN_IS_MISSION] != 0, ci[C_TARGET_IS_MISSION] != 0, ip[P_MISSION_ACTIVE] != 0)
    lateral_used = 1
    if code == CODE_MISSION_DONE:
        if abs(d_end - d0) < MISSION_LATERAL_TOLERANCE_M:
            lateral_used = 0
            target = lane
        end_lane = ip[P_MISSION_LANE] if ip[P_MISSION_LANE] != 0 else target  # `target_lane or target`
        end_d, end_sample = d_end, sample + used
    else:
        end_lane, end_d, end_sample = target, d_target, sample + samples
    node_f[slot, F_S], node_f[slot, F_D], node_f[slot, F_SPEED], node_f[slot, F_ACCEL] = s_end, end_d, v_end, a_end
    node_i[slot, I_LANE], node_i[slot, I_SAMPLE] = end_lane, end_sample
    outcome = CODE_COLLISION if collided else code
    node_i[slot, I_OUTCOME] = outcome
    node_i[slot, I_HAS_LEVELS] = 1
    if outcome != CODE_RUNNING and outcome != CODE_MISSION_DONE:  # a failure: v = 0, all levels 0
        for column in range(F_SAFETY, F_ENERGY + 1):
            node_f[slot, column] = 0.0
        node_f[slot, F_VALUE] = 0.0
        return
    limit = cf[C_LIMIT]
    if target != ci[C_TARGET]:
        limit = lane_data[min(max(target, 0), ip[P_LANES] - 1), L_LIMIT]
    duration_s = used * sp[S_DT]
    if v_end == v0:
        long_kind = LONG_NONE
    mean_speed = (s_end - s0) / duration_s
    mean_accel = (v_end - v0) / duration_s
    levels = node_f[slot, F_SAFETY: F_ENERGY + 1]
    levels[0] = 0.0 if math.isnan(gap_ratio) else _clip01(gap_ratio)
    levels[1] = _speed_level(mean_speed, leader_speed, limit, sp[S_OVERSPEED_TOL])
    if outcome == CODE_MISSION_DONE:
        levels[2] = 1.0
    else:
        levels[2] = _objective(s_end, end_lane, v_end, end_sample, fs, fv, lane_data, continuing, member_columns,
                               member_half_lengths, member_counts, sp, ip)
    origin = ip[P_LANES] if parent == 0 else lane
    levels[3] = comfort[origin, m, long_kind, lateral_used]
    preferred = _preferred_lane(s_end, lane_data, sp, ip)
    levels[4] = _clip01(1.0 - abs(target - preferred) / max(1, ip[P_LANES] - 1))
    levels[5] = _energy_level(mean_speed, mean_accel, sp)
    node_f[slot, F_VALUE] = _profit_value(levels, sp)


# --- feasibility (StepEvaluator.feasible_maneuvers) ------------------------------------------

@jit
def _bounded_position_m(s0_m, v0_mps, accel_mps2, bound_mps, time_s):
    """maneuvers.bounded_position_m."""
    if accel_mps2 == 0.0 or (accel_mps2 > 0.0 and v0_mps >= bound_mps) or (accel_mps2 < 0.0 and v0_mps <= bound_mps):
        return s0_m + v0_mps * time_s
    t_reach = (bound_mps - v0_mps) / accel_mps2
    t_acc = t_reach if t_reach < time_s else time_s
    return s0_m + v0_mps * t_acc + 0.5 * accel_mps2 * t_acc * t_acc + bound_mps * (time_s - t_acc)


@jit
def _feasible_mask(node_f, node_i, node, command_f, command_i, lane_data, sp, ip):
    """Bit mask of StepEvaluator.feasible_maneuvers from a node's state."""
    duration = ip[P_SAMPLES] * sp[S_DT]
    s0, v0, lane = node_f[node, F_S], node_f[node, F_SPEED], node_i[node, I_LANE]
    half = sp[S_EGO_HALF_LENGTH]
    standing = v0 < STANDSTILL_MPS
    turn_lane = ip[P_TURN_LEFT] != 0 and ip[P_MISSION_LANE] == lane
    buffer_m = sp[S_LANE_END_BUFFER]
    lane_end = lane_data[lane, L_END]
    to_stop_line = sp[S_STOP_LINE] - s0
    no_change_zone = ip[P_INTERSECTION] != 0 and (-half <= to_stop_line <= sp[S_NO_CHANGE_BEFORE_STOP])
    mask = 0
    for m in range(MANEUVER_COUNT):
        if standing and (m == DECELERATE or m == STOP):
            continue
        bound = command_f[lane, m, C_BOUND]
        if m == ACCELERATE and v0 >= bound - ACCELERATE_MIN_MARGIN_MPS:
            continue
        front_end = _bounded_position_m(s0, v0, command_f[lane, m, C_ACCEL], bound, duration) + half
        if command_i[lane, m, C_LANE_CHANGE] != 0:
            start, end = command_f[lane, m, C_TARGET_START], command_f[lane, m, C_TARGET_END]
            if (not no_change_zone and v0 >= sp[S_MIN_CHANGE_SPEED] and start <= s0 <= end
                    and start <= front_end + buffer_m <= end):
                mask |= 1 << m
        elif turn_lane or front_end <= lane_end - buffer_m:
            mask |= 1 << m
    return mask


# --- the tree (mcts.py) -----------------------------------------------------------------------

@jit
def _is_leaf_state(node_f, node_i, node, sp, ip):
    """CorMctsPlanner._is_leaf_state (pruning)."""
    return (node_i[node, I_OUTCOME] != CODE_RUNNING or node_i[node, I_DEPTH] >= ip[P_MAX_DEPTH]
            or (node_i[node, I_HAS_LEVELS] != 0 and node_f[node, F_SAFETY] < sp[S_UNSAFE_SAFETY]))


@jit
def _maneuvers_to_try(node_f, node_i, node, command_f, command_i, lane_data, sp, ip):
    """CorMctsPlanner._maneuvers_to_try (pruning), as a mask."""
    if node_i[node, I_DEPTH] >= ip[P_MAX_DEPTH] or node_i[node, I_OUTCOME] != CODE_RUNNING:
        return 0
    if _is_leaf_state(node_f, node_i, node, sp, ip):
        return 0
    return _feasible_mask(node_f, node_i, node, command_f, command_i, lane_data, sp, ip)


@jit
def _select_child(node_f, node_i, children, node, bounds, exploration_c):
    """mcts.select_child with the normalised UCB; -1 when every child is closed."""
    visits_parent = node_i[node, I_VISITS]
    log_visits = math.log(max(visits_parent, 1))
    low = bounds[0]
    span = bounds[1] - bounds[0]
    best = -1
    best_score = -math.inf
    for k in range(node_i[node, I_CHILDREN]):
        child = children[node, k]
        if node_i[child, I_CLOSED] != 0:
            continue
        visits = node_i[child, I_VISITS]
        if visits == 0:
            return child
        exploit = node_f[child, F_ACCUMULATED] / visits
        exploit = (exploit - low) / span if span > SPAN_EPSILON else 0.5
        score = exploit + exploration_c * math.sqrt(log_visits / visits)
        if score > best_score:
            best, best_score = child, score
    return best


@jit
def _close_upward(node_i, children, node):
    """CorMctsPlanner._close_upward."""
    while node >= 0 and node_i[node, I_UNTRIED] == 0:
        for k in range(node_i[node, I_CHILDREN]):
            if node_i[children[node, k], I_CLOSED] == 0:
                return
        node_i[node, I_CLOSED] = 1
        node = node_i[node, I_PARENT]


@jit
def _backup(node_f, node_i, children, leaf, dead_end, weights, bounds, sp, ip):
    """The configured backup (``ip[P_BACKUP]``), then ValueBounds.update_path."""
    if ip[P_BACKUP] == BACKUP_MAX_RETURN:  # mcts.backpropagate_max_return: mixed with w = 1
        _backup_mixed_return(node_f, node_i, children, leaf, dead_end, weights, 1.0, sp, ip)
    elif ip[P_BACKUP] == BACKUP_MIXED_RETURN:
        _backup_mixed_return(node_f, node_i, children, leaf, dead_end, weights, sp[S_MIXED_WEIGHT], sp, ip)
    else:
        _backup_horizon_return(node_f, node_i, leaf, dead_end, weights, sp, ip)
    node = leaf
    while node >= 0 and node_i[node, I_PARENT] >= 0:
        visits = node_i[node, I_VISITS]
        mean = node_f[node, F_ACCUMULATED] / visits if visits else 0.0
        if mean < bounds[0]:
            bounds[0] = mean
        if mean > bounds[1]:
            bounds[1] = mean
        node = node_i[node, I_PARENT]


@jit
def _leaf_return(node_f, node_i, leaf, dead_end, weights, discount, horizon):
    """The raw return of the path ending at ``leaf``: its value, held to the horizon unless it failed."""
    outcome = node_i[leaf, I_OUTCOME]
    failure = outcome != CODE_RUNNING and outcome != CODE_MISSION_DONE
    leaf_value = node_f[leaf, F_VALUE]
    tail_value = 0.0 if (failure or dead_end) else leaf_value
    return leaf_value + discount * tail_value * _weight(weights, horizon - node_i[leaf, I_DEPTH])


@jit
def _best_child_return(node_f, node_i, children, node):
    """max over the children of ``node`` (at least one) of their best path return."""
    best = node_f[children[node, 0], F_BEST_RETURN]
    for k in range(1, node_i[node, I_CHILDREN]):
        best = max(best, node_f[children[node, k], F_BEST_RETURN])
    return best


@jit
def _backup_mixed_return(node_f, node_i, children, leaf, dead_end, weights, max_weight, sp, ip):
    """mcts.backpropagate_mixed_return with w = ``max_weight``."""
    discount = sp[S_DISCOUNT]
    horizon = ip[P_MAX_DEPTH]
    raw = _leaf_return(node_f, node_i, leaf, dead_end, weights, discount, horizon)
    if dead_end or node_i[leaf, I_CHILDREN] == 0:
        node_f[leaf, F_BEST_RETURN] = raw
    node = leaf
    while node >= 0:
        node_i[node, I_VISITS] += 1
        parent = node_i[node, I_PARENT]
        if parent >= 0:
            weight = _weight(weights, horizon - node_i[node, I_DEPTH] + 1)
            node_f[node, F_RETURN_SUM] += raw / weight
            if node != leaf and node_i[node, I_CHILDREN] > 0:
                node_f[node, F_BEST_RETURN] = node_f[node, F_VALUE] + discount * _best_child_return(
                    node_f, node_i, children, node)
            node_f[node, F_ACCUMULATED] = ((1.0 - max_weight) * node_f[node, F_RETURN_SUM]
                                           + max_weight * node_i[node, I_VISITS] * node_f[node, F_BEST_RETURN] / weight)
            if node_i[parent, I_PARENT] >= 0:
                raw = node_f[parent, F_VALUE] + discount * raw
        node = parent


@jit
def _backup_horizon_return(node_f, node_i, leaf, dead_end, weights, sp, ip):
    """mcts.backpropagate_horizon_return."""
    discount = sp[S_DISCOUNT]
    horizon = ip[P_MAX_DEPTH]
    raw = _leaf_return(node_f, node_i, leaf, dead_end, weights, discount, horizon)
    node = leaf
    while node >= 0:
        parent = node_i[node, I_PARENT]
        if parent >= 0:
            node_f[node, F_ACCUMULATED] += raw / _weight(weights, horizon - node_i[node, I_DEPTH] + 1)
        node_i[node, I_VISITS] += 1
        if parent >= 0 and node_i[parent, I_PARENT] >= 0:
            raw = node_f[parent, F_VALUE] + discount * raw
        node = parent


@jit
def _weight(weights, steps):
    """mcts.discounted_weight(steps), tabulated (0 for steps <= 0)."""
    return weights[steps] if steps > 0 else 0.0


@jit
def _draw(untried, after_lane_change, keep_lane_bias, draw_sums, rng):
    """mcts.draw_maneuver on a mask: the drawn maneuver (the caller clears its bit)."""
    if after_lane_change:
        total = draw_sums[untried]
    else:
        total = 0.0
        for m in range(MANEUVER_COUNT):
            if untried >> m & 1:
                total += 1.0
    threshold = rng.random() * total
    acc = 0.0
    last = -1
    for m in range(MANEUVER_COUNT):
        if not untried >> m & 1:
            continue
        last = m
        weight = 1.0
        if after_lane_change and (KEEP_LANE_MASK >> m & 1):
            weight = keep_lane_bias
        acc += weight
        if threshold < acc:
            return m
    return last


@jit
def _select(node_f, node_i, children, bounds, command_f, command_i, lane_data, sp, ip):
    """CorMctsPlanner._select (pruning): the slot of the node to expand, -1 when exhausted."""
    node = 0
    while True:
        if node_i[node, I_UNTRIED] == UNTRIED_NOT_COMPUTED:
            node_i[node, I_UNTRIED] = _maneuvers_to_try(node_f, node_i, node, command_f, command_i, lane_data, sp, ip)
        if node_i[node, I_UNTRIED] != 0:
            return node
        best = _select_child(node_f, node_i, children, node, bounds, sp[S_EXPLORATION_C])
        if best < 0:
            node_i[node, I_CLOSED] = 1
            parent = node_i[node, I_PARENT]
            if parent < 0:
                return -1
            _close_upward(node_i, children, parent)
            node = 0
            if node_i[0, I_CLOSED] != 0:
                return -1
            continue
        node = best


@jit
def _prune(node_f, node_i, children, failed, leaf, child, weights, bounds, sp, ip):
    """CorMctsPlanner._prune: cut the failed ``child`` from ``leaf``."""
    count = node_i[leaf, I_CHILDREN]
    k = 0
    while children[leaf, k] != child:
        k += 1
    for j in range(k, count - 1):
        children[leaf, j] = children[leaf, j + 1]
    node_i[leaf, I_CHILDREN] = count - 1
    failed[leaf, node_i[leaf, I_FAILED]] = node_i[child, I_MANEUVER]
    node_i[leaf, I_FAILED] += 1
    if node_i[leaf, I_UNTRIED] != 0:
        return
    if node_i[leaf, I_CHILDREN] == 0 and leaf != 0:
        _backup(node_f, node_i, children, leaf, True, weights, bounds, sp, ip)
        node_i[leaf, I_CLOSED] = 1
        _close_upward(node_i, children, node_i[leaf, I_PARENT])
    else:
        _close_upward(node_i, children, leaf)


@jit
def search_loops(node_f, node_i, children, failed, counters, bounds, fs, fv, agent_rows, step_params, command_f,
                 command_i, comfort, lane_data, continuing, member_columns, member_half_lengths, member_counts,
                 draw_sums, weights, sp, ip, rng):
    """CorMctsPlanner._search (pruning, horizon-, max- or mixed-return backup, normalised UCB).

    Returns a STOP_* code; STOP_CAPACITY when the node arrays are full (the caller grows
    them and calls again: all loop state is in the arrays, ``counters`` and ``bounds``).
    """
    capacity = node_f.shape[0]
    nodes, iterations, max_depth = counters[K_NODES], counters[K_ITERATIONS], counters[K_MAX_DEPTH]
    stop = STOP_EXHAUSTED
    while True:
        if nodes >= ip[P_NODE_LIMIT]:
            stop = STOP_NODE_BUDGET
            break
        if nodes >= capacity:
            stop = STOP_CAPACITY
            break
        if perf_counter_s() >= sp[S_DEADLINE]:
            stop = STOP_DEADLINE
            break
        if iterations >= ip[P_ITERATION_CAP]:
            stop = STOP_ITERATION_CAP
            break
        leaf = _select(node_f, node_i, children, bounds, command_f, command_i, lane_data, sp, ip)
        if leaf < 0:
            break
        iterations += 1
        parent_maneuver = node_i[leaf, I_MANEUVER]
        after_lane_change = parent_maneuver == LEFT or parent_maneuver == RIGHT
        m = _draw(node_i[leaf, I_UNTRIED], after_lane_change, sp[S_KEEP_LANE_BIAS], draw_sums, rng)
        node_i[leaf, I_UNTRIED] &= ~(1 << m)
        child = nodes
        node_i[child, I_PARENT] = leaf
        node_i[child, I_MANEUVER] = m
        node_i[child, I_DEPTH] = node_i[leaf, I_DEPTH] + 1
        node_i[child, I_VISITS] = 0
        node_i[child, I_CLOSED] = 0
        node_i[child, I_CHILDREN] = 0
        node_i[child, I_FAILED] = 0
        node_i[child, I_UNTRIED] = UNTRIED_NOT_COMPUTED
        node_f[child, F_ACCUMULATED] = 0.0
        _expand_step(node_f, node_i, leaf, child, m, fs, fv, agent_rows, step_params, command_f, command_i, comfort,
                     lane_data, continuing, member_columns, member_half_lengths, member_counts, sp, ip)
        children[leaf, node_i[leaf, I_CHILDREN]] = child
        node_i[leaf, I_CHILDREN] += 1
        if _is_leaf_state(node_f, node_i, child, sp, ip):
            node_i[child, I_UNTRIED] = 0
            node_i[child, I_CLOSED] = 1
        nodes += 1
        outcome = node_i[child, I_OUTCOME]
        if outcome != CODE_RUNNING and outcome != CODE_MISSION_DONE:
            _prune(node_f, node_i, children, failed, leaf, child, weights, bounds, sp, ip)
            continue
        _backup(node_f, node_i, children, child, False, weights, bounds, sp, ip)
        if node_i[child, I_DEPTH] > max_depth:
            max_depth = node_i[child, I_DEPTH]
        if node_i[child, I_CLOSED] != 0:
            _close_upward(node_i, children, leaf)
    counters[K_NODES], counters[K_ITERATIONS], counters[K_MAX_DEPTH] = nodes, iterations, max_depth
    return stop


# --- numba's cache and the other files this code depends on ------------------------------------
#
# numba re-validates a cached function against its own source file only, but this code bakes
# in constants of compiled_search / evaluation / maneuvers and links the step kernel of
# kernels.py. A digest of all of them is kept next to numba's cache; when it changes, this
# module's cache entries are dropped (``Dispatcher._cache.flush``) before anything compiles.
DEPENDENCY_STAMP_NAME = "compiled_search_loops.deps"


def _dependency_digest() -> str:
    sources = (kernels, compiled_search, evaluation, maneuvers, sys.modules[__name__])
    digest = hashlib.sha256()
    for module in sources:
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()


def _flush_if_stale() -> None:
    functions = [f for f in globals().values()
                 if isinstance(f, numba.core.registry.CPUDispatcher) and f.py_func.__module__ == __name__]
    stamp = Path(functions[0]._cache.cache_path) / DEPENDENCY_STAMP_NAME
    digest = _dependency_digest()
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    for function in functions:
        function._cache.flush()
    try:
        stamp.write_text(digest)
    except OSError:
        pass  # an unwritable cache: numba then compiles every time anyway


_flush_if_stale()
