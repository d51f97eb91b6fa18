"""Hot-path kernels: the ego's trajectory against the predicted agents, for one step.

Two kernels, each written as plain loops that numba compiles when it is installed (the
optional ``fast`` extra) and ``CORMCTS_NO_NUMBA`` is not set; without numba the planner
uses numpy code with the same contract instead:

- :func:`interaction_numpy`: the agent interaction of one step with numpy, contract
  below (the numpy path's reference; ``test/planner/backends/test_kernels.py`` checks it on
  hand-made cases).
- ``STEP_KERNEL`` (:func:`_step_loops`; numpy twin ``StepEvaluator.step_numpy``): a whole
  step, ego motion + road events + interaction, in one call.
- ``IDM_KERNEL`` (:func:`idm_extend_loops`; numpy twin ``AgentForecast._extend_numpy``):
  the IDM forecast. ``test/planner/backends/test_step_kernel.py`` checks both pairs agree.

Contract of :func:`interaction_numpy` (arrays: samples k = 0..n-1, agents j = 0..m-1):
- a non-follower agent whose box overlaps the ego's at any sample is a collision
  -> (0, inf, True);
- min_ratio is the smallest, over samples and non-follower agents ahead of the ego in its
  corridor, of min(gap / (s_min + v_ego T), gap / (closing speed x T_ttc));
- for a lane change, followers that were outside the ego's starting corridor and are in
  its corridor at the end (the new followers of the target lane) add the cut-in ratio
  min(gap / (s_min + v_f T_rear), b_safe / b_needed) at the step start;
- leader_speed is the slowest non-follower ahead in the corridor within the lookahead at
  the last sample (inf when none).
"""

from __future__ import annotations

import math
import os

import numpy as np

INF = math.inf


def _numba():
    """The numba module, or None when it is missing or disabled by ``CORMCTS_NO_NUMBA``."""
    if os.environ.get("CORMCTS_NO_NUMBA"):
        return None
    try:
        import numba  # type: ignore
    except ImportError:
        return None
    return numba


_NUMBA = _numba()


def _jitable(func):
    """Make a helper of the kernels callable from compiled code too (plain Python without numba)."""
    return _NUMBA.extending.register_jitable(func) if _NUMBA is not None else func


def interaction_numpy(s_e, d_e, v_e, s_a, v_a, agent_d, half_length_sum, half_width_sum, corridor, follower,
                      start_s, start_v, ego_s0, ego_d0, ego_v0, lane_change, min_gap_m, time_headway_s,
                      ttc_ref_s, rear_headway_s, cut_in_decel_mps2, lookahead_m):
    """Vectorised reference implementation (see the module docstring)."""
    ds = s_a - s_e[:, None]
    dd = np.abs(agent_d - d_e[:, None])
    gap = np.abs(ds) - half_length_sum
    if bool(np.any((gap < 0.0) & (dd < half_width_sum) & ~follower)):
        return 0.0, INF, True
    in_corridor = (dd < corridor) & ~follower
    ahead = in_corridor & (ds > 0.0)
    need_front = min_gap_m + v_e * time_headway_s
    closing = np.maximum(v_e[:, None] - v_a, 1e-6)
    ratio = np.where(ahead, np.minimum(gap / need_front[:, None], gap / (closing * ttc_ref_s)), INF)
    min_ratio = float(ratio.min()) if ratio.size else INF
    if lane_change:
        entered = follower & (np.abs(agent_d - ego_d0) >= corridor) & (dd[-1] < corridor)
        if entered.any():
            g = ego_s0 - start_s[entered] - half_length_sum[entered]
            v_f = start_v[entered]
            need_gap = min_gap_m + v_f * rear_headway_s
            closing_rear = np.maximum(v_f - ego_v0, 0.0)
            room = np.maximum(g - min_gap_m, 1e-6)
            needed = closing_rear * closing_rear / (2.0 * room)
            braking = np.where(needed > 0.0, cut_in_decel_mps2 / np.maximum(needed, 1e-9), INF)
            min_ratio = min(min_ratio, float(np.minimum(np.where(g > 0.0, g / need_gap, 0.0), braking).min()))
    leaders = ahead[-1] & (gap[-1] < lookahead_m)
    leader_speed = float(v_a[-1][leaders].min()) if leaders.any() else INF
    return min_ratio, leader_speed, False


# --- the fused step kernel ---------------------------------------------------------------
#
# One call does what ``StepEvaluator.step_numpy`` does with about twenty small numpy
# calls: the ego's bounded motion and cosine lateral profile, the first road event
# (off road, mission done, mission failed; see ``StepEvaluator._road_outcome``) and the
# interaction with the agents (the contract above), reading the agents straight from the
# forecast arrays instead of copying a window. Outcome codes:
STEP_RUNNING = 0
STEP_MISSION_DONE = 1
STEP_OFF_ROAD = 2
STEP_MISSION_FAILED = 3

# Layout of the ``agent`` rows and the ``params`` vector of :func:`_step_loops`.
AGENT_D, AGENT_HALF_LENGTH_SUM, AGENT_HALF_WIDTH_SUM, AGENT_CORRIDOR = 0, 1, 2, 3
(P_DT, P_LANE_CHANGE_S, P_EGO_HALF_LENGTH, P_MIN_GAP, P_TIME_HEADWAY, P_TTC_REF, P_REAR_HEADWAY,
 P_CUT_IN_DECEL, P_LOOKAHEAD, P_MISSION_OPEN, P_MISSION_CLOSE) = range(11)
PARAM_COUNT = 11


@_jitable
def _first_off_road_loops(s_e, i0, i1, n, lane_start_m, lane_end_m, half_length_m):
    """First sample in [i0, i1) off the lane's drivable stretch (n: none).

    A lane that does not exist has ``lane_start_m = inf``: off road at once.
    """
    if s_e[i0] - half_length_m < lane_start_m:
        return i0
    limit = lane_end_m - half_length_m
    for k in range(i0, i1):
        if s_e[k] > limit:
            return k
    return n


@_jitable
def _first_inside_loops(s_e, i0, i1, n, open_s_m, close_s_m):
    """First sample in [i0, i1) inside the mission window [open, close] (n: none)."""
    k = i0
    while k < i1 and s_e[k] < open_s_m:
        k += 1
    return k if k < i1 and s_e[k] <= close_s_m else n


@_jitable
def _road_outcome_loops(s_e, n, lane_change, enter, leave, origin_start_m, origin_end_m, target_start_m,
                        target_end_m, origin_is_mission, target_is_mission, mission_active, open_s_m, close_s_m,
                        half_length_m):
    """(outcome code, sample index) of the first road event; ties: done, off road, failed."""
    if not lane_change:
        enter, leave = n, n
    first_off = n
    i1 = min(leave, n)
    if i1 > 0:
        first_off = min(first_off, _first_off_road_loops(s_e, 0, i1, n, origin_start_m, origin_end_m,
                                                         half_length_m))
    i0 = min(enter, n)
    if i0 < n:
        first_off = min(first_off, _first_off_road_loops(s_e, i0, n, n, target_start_m, target_end_m,
                                                         half_length_m))
    first_done = n
    first_fail = n
    if mission_active:
        if origin_is_mission:
            first_done = min(first_done, _first_inside_loops(s_e, 0, min(enter, n), n, open_s_m, close_s_m))
        if target_is_mission:
            first_done = min(first_done, _first_inside_loops(s_e, min(leave, n), n, n, open_s_m, close_s_m))
        k = 0
        while k < n and s_e[k] <= close_s_m:
            k += 1
        first_fail = k
    if first_done < n and first_done <= first_off and first_done <= first_fail:
        return STEP_MISSION_DONE, first_done
    if first_off < n and first_off <= first_fail:
        return STEP_OFF_ROAD, first_off
    if first_fail < n:
        return STEP_MISSION_FAILED, first_fail
    return STEP_RUNNING, n


def _step_loops(fs, fv, agent, params, sample, n, s0, d0, v0, accel, bound, d1, lane_change, enter, leave,
                origin_start_m, origin_end_m, target_start_m, target_end_m, origin_is_mission, target_is_mission,
                mission_active):
    """One maneuver step against the forecast: see the section comment above.

    ``fs``/``fv`` are the forecast's (samples + 1, columns) arrays (columns past
    ``agent.shape[1]`` are ignored); the step starts at row ``sample`` and covers rows
    ``sample + 1 .. sample + n``. Returns (code, samples used, s, v, a, d at the last used
    sample, min gap ratio, leader speed, collided); after MISSION_DONE only the samples up
    to the event are used.
    """
    dt = params[P_DT]
    s_e = np.empty(n)
    v_e = np.empty(n)
    d_e = np.empty(n)
    constant = accel == 0.0 or (accel > 0.0 and v0 >= bound) or (accel < 0.0 and v0 <= bound)
    t_reach = 0.0 if constant else (bound - v0) / accel
    duration = params[P_LANE_CHANGE_S]
    for k in range(n):
        t = dt * (k + 1.0)
        if constant:
            s_e[k] = s0 + v0 * t
            v_e[k] = v0
        else:
            t_acc = min(t, t_reach)
            v_e[k] = v0 + accel * t_acc
            s_e[k] = s0 + v0 * t_acc + 0.5 * accel * t_acc * t_acc + bound * (t - t_acc)
        if d0 == d1:
            d_e[k] = d0
        else:
            d_e[k] = d0 + (d1 - d0) * 0.5 * (1.0 - math.cos(math.pi * min(t / duration, 1.0)))
    code, index = _road_outcome_loops(s_e, n, lane_change, enter, leave, origin_start_m, origin_end_m,
                                      target_start_m, target_end_m, origin_is_mission, target_is_mission,
                                      mission_active, params[P_MISSION_OPEN], params[P_MISSION_CLOSE],
                                      params[P_EGO_HALF_LENGTH])
    used = index + 1 if code == STEP_MISSION_DONE else n
    last = used - 1
    a_last = 0.0 if constant or not dt * (last + 1.0) < t_reach else accel
    min_ratio, leader_speed, collided = _step_interaction_loops(fs, fv, agent, params, sample, used, s_e, v_e, d_e,
                                                                s0, d0, v0, lane_change)
    return code, used, s_e[last], v_e[last], a_last, d_e[last], min_ratio, leader_speed, collided


@_jitable
def _step_interaction_loops(fs, fv, agent, params, sample, n, s_e, v_e, d_e, s0, d0, v0, lane_change):
    """The interaction contract above, over the agents whose corridor the ego can touch, read in place."""
    m = agent.shape[1]
    low, high = min(d0, d_e[n - 1]), max(d0, d_e[n - 1])
    min_gap, headway, ttc_ref = params[P_MIN_GAP], params[P_TIME_HEADWAY], params[P_TTC_REF]
    lookahead = params[P_LOOKAHEAD]
    min_ratio = INF
    leader_speed = INF
    for k in range(n):
        need_front = min_gap + v_e[k] * headway
        row = sample + 1 + k
        for j in range(m):
            d_j, corridor = agent[AGENT_D, j], agent[AGENT_CORRIDOR, j]
            if not (d_j + corridor > low and d_j - corridor < high) or fs[sample, j] < s0:
                continue  # outside the swept corridor, or a follower
            ds = fs[row, j] - s_e[k]
            dd = abs(d_j - d_e[k])
            gap = abs(ds) - agent[AGENT_HALF_LENGTH_SUM, j]
            if gap < 0.0 and dd < agent[AGENT_HALF_WIDTH_SUM, j]:
                return 0.0, INF, True
            if dd < corridor and ds > 0.0:
                closing = max(v_e[k] - fv[row, j], 1e-6)
                r = min(gap / need_front, gap / (closing * ttc_ref))
                if r < min_ratio:
                    min_ratio = r
                if k == n - 1 and gap < lookahead and fv[row, j] < leader_speed:
                    leader_speed = fv[row, j]
    if lane_change:
        for j in range(m):
            d_j, corridor = agent[AGENT_D, j], agent[AGENT_CORRIDOR, j]
            if not (d_j + corridor > low and d_j - corridor < high):
                continue
            start_s = fs[sample, j]
            if not start_s < s0 or abs(d_j - d0) < corridor or abs(d_j - d_e[n - 1]) >= corridor:
                continue
            g = s0 - start_s - agent[AGENT_HALF_LENGTH_SUM, j]
            v_f = fv[sample, j]
            r = g / (min_gap + v_f * params[P_REAR_HEADWAY]) if g > 0.0 else 0.0
            closing_rear = max(v_f - v0, 0.0)
            if closing_rear > 0.0:
                room = max(g - min_gap, 1e-6)
                needed = closing_rear * closing_rear / (2.0 * room)
                r = min(r, params[P_CUT_IN_DECEL] / max(needed, 1e-9))
            if r < min_ratio:
                min_ratio = r
    return min_ratio, leader_speed, False


# --- the IDM forecast kernel -------------------------------------------------------------

def idm_extend_loops(s, v, first, last, followers, leaders, half_gap_m, desired_mps, max_accel_mps2,
                     min_gap_m, time_headway_s, delta, sqrt_ab, gap_floor_m, dt_s, samples_per_step):
    """Integrate rows ``first .. last`` of the IDM forecast in place (see ``AgentForecast.ensure``)."""
    step_s = samples_per_step * dt_s
    columns = s.shape[1]
    for k in range(first, last, samples_per_step):
        for j in range(columns):
            v[k + 2, j] = v[k, j]
        for i in range(followers.shape[0]):
            f, lead = followers[i], leaders[i]
            v_f = v[k, f]
            gap = max(s[k, lead] - s[k, f] - half_gap_m[i], gap_floor_m)
            s_star = min_gap_m + max(0.0, v_f * time_headway_s + v_f * (v_f - v[k, lead]) / sqrt_ab)
            free = 1.0 - (v_f / desired_mps[i]) ** delta
            ratio = s_star / gap
            v[k + 2, f] = max(v_f + max_accel_mps2 * (free - ratio * ratio) * step_s, 0.0)
        for j in range(columns):
            v[k + 1, j] = (v[k, j] + v[k + 2, j]) * 0.5
            s[k + 1, j] = s[k, j] + 0.5 * (v[k, j] + v[k + 1, j]) * dt_s
            s[k + 2, j] = s[k, j] + 0.5 * (v[k, j] + v[k + 2, j]) * step_s


def compile_kernels(numba) -> tuple:
    """(step, idm_extend) compiled with ``numba``."""
    jit = numba.njit(cache=True, nogil=True)
    return jit(_step_loops), jit(idm_extend_loops)


def _warm_up(step_kernel, idm_kernel) -> None:
    """Compile (or load from numba's cache) now, so that no planning cycle pays for it."""
    one = np.zeros(1)
    rows = np.zeros((3, 1))
    step_kernel(rows, rows, np.zeros((4, 1)), np.zeros(PARAM_COUNT) + 1.0, 0, 2, 0.0, 0.0, 1.0, 1.0, 2.0, 1.0,
                True, 1, 1, 0.0, 10.0, 0.0, 10.0, False, True, True)
    index = np.zeros(1, dtype=np.int64)
    idm_kernel(np.zeros((3, 2)), np.ones((3, 2)), 0, 2, index, index + 1, one, one + 1.0, 1.0, 2.0, 1.5, 4.0,
               2.0, 0.1, 0.25, 2)


if _NUMBA is not None:
    STEP_KERNEL, IDM_KERNEL = compile_kernels(_NUMBA)
    _warm_up(STEP_KERNEL, IDM_KERNEL)
else:
    STEP_KERNEL = IDM_KERNEL = None
BACKEND = "numba" if STEP_KERNEL is not None else "numpy"
