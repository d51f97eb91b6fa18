"""Hot-path kernel: the ego's trajectory against the predicted agents, for one step.

Two implementations with the same contract: a vectorised numpy one (always available)
and a compiled numba one (used when numba is installed — the optional ``fast`` extra —
and ``CORMCTS_NO_NUMBA`` is not set). ``test/core/test_kernels.py`` checks that both agree.

Contract of :func:`interaction` (arrays: samples k = 0..n-1, agents j = 0..m-1):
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


def _interaction_loops(s_e, d_e, v_e, s_a, v_a, agent_d, half_length_sum, half_width_sum, corridor, follower,
                       start_s, start_v, ego_s0, ego_d0, ego_v0, lane_change, min_gap_m, time_headway_s,
                       ttc_ref_s, rear_headway_s, cut_in_decel_mps2, lookahead_m):
    """Scalar-loop implementation of the same contract, compiled with numba."""
    n = s_e.shape[0]
    m = agent_d.shape[0]
    min_ratio = INF
    leader_speed = INF
    for k in range(n):
        need_front = min_gap_m + v_e[k] * time_headway_s
        for j in range(m):
            if follower[j]:
                continue
            ds = s_a[k, j] - s_e[k]
            dd = abs(agent_d[j] - d_e[k])
            gap = abs(ds) - half_length_sum[j]
            if gap < 0.0 and dd < half_width_sum[j]:
                return 0.0, INF, True
            if dd < corridor[j] and ds > 0.0:
                closing = max(v_e[k] - v_a[k, j], 1e-6)
                r = min(gap / need_front, gap / (closing * ttc_ref_s))
                if r < min_ratio:
                    min_ratio = r
                if k == n - 1 and gap < lookahead_m and v_a[k, j] < leader_speed:
                    leader_speed = v_a[k, j]
    if lane_change:
        for j in range(m):
            if not follower[j] or abs(agent_d[j] - ego_d0) < corridor[j]:
                continue
            if abs(agent_d[j] - d_e[n - 1]) >= corridor[j]:
                continue
            g = ego_s0 - start_s[j] - half_length_sum[j]
            v_f = start_v[j]
            r = g / (min_gap_m + v_f * rear_headway_s) if g > 0.0 else 0.0
            closing_rear = max(v_f - ego_v0, 0.0)
            if closing_rear > 0.0:
                room = max(g - min_gap_m, 1e-6)
                needed = closing_rear * closing_rear / (2.0 * room)
                r = min(r, cut_in_decel_mps2 / max(needed, 1e-9))
            if r < min_ratio:
                min_ratio = r
    return min_ratio, leader_speed, False


def _compile():
    if os.environ.get("CORMCTS_NO_NUMBA"):
        return None
    try:
        import numba  # type: ignore
    except ImportError:
        return None
    return numba.njit(cache=True, nogil=True)(_interaction_loops)


def _warm_up(kernel) -> None:
    """Compile (or load from numba's cache) now, so that no planning cycle pays for it."""
    one, two = np.zeros(1), np.zeros((1, 1))
    kernel(one, one, one, two, two, one, one, one, one, np.zeros(1, dtype=np.bool_), one, one,
           0.0, 0.0, 0.0, True, 2.0, 1.0, 4.0, 0.5, 2.0, 150.0)


_COMPILED = _compile()
if _COMPILED is not None:
    _warm_up(_COMPILED)
BACKEND = "numba" if _COMPILED is not None else "numpy"
interaction = _COMPILED if _COMPILED is not None else interaction_numpy
