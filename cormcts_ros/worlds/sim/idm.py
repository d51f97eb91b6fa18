"""Intelligent Driver Model: the world's car-following law (small pure functions).

    a = a_max [1 - (v / v0)^delta - (s* / s)^2],
    s* = s0 + max(0, v T + v (v - v_lead) / (2 sqrt(a_max b)))

``gap_m`` is bumper to bumper; ``inf`` means no leader. The result is clipped to
``[-max_decel_mps2, max_accel_mps2]``: IDM's interaction term is unbounded when a gap
closes, real brakes are not.
"""

from __future__ import annotations

import math

import numpy as np

from cormcts_ros.worlds.sim.config import IdmParams

MIN_GAP_FLOOR_M = 0.1  # [m] keeps s*/s finite when boxes touch (the result is then max braking)
MIN_DESIRED_SPEED_MPS = 0.1  # [m/s] keeps (v / v0) finite


def idm_accel(
    speed_mps: np.ndarray | float,
    desired_mps: np.ndarray | float,
    gap_m: np.ndarray | float,
    leader_speed_mps: np.ndarray | float,
    params: IdmParams,
) -> np.ndarray:
    """Vectorised IDM acceleration [m/s^2]; any argument may be a scalar or an array."""
    v = np.asarray(speed_mps, dtype=float)
    v0 = np.maximum(np.asarray(desired_mps, dtype=float), MIN_DESIRED_SPEED_MPS)
    gap = np.asarray(gap_m, dtype=float)
    v_lead = np.asarray(leader_speed_mps, dtype=float)
    free = 1.0 - (np.maximum(v, 0.0) / v0) ** params.delta
    has_leader = np.isfinite(gap)
    safe_gap = np.where(has_leader, np.maximum(gap, MIN_GAP_FLOOR_M), 1.0)
    dv = v - np.where(has_leader, v_lead, v)
    s_star = params.min_gap_m + np.maximum(
        0.0,
        v * params.time_headway_s
        + v * dv / (2.0 * math.sqrt(params.max_accel_mps2 * params.comfort_decel_mps2)),
    )
    interaction = np.where(has_leader, (s_star / safe_gap) ** 2, 0.0)
    accel = params.max_accel_mps2 * (free - interaction)
    return np.clip(accel, -params.max_decel_mps2, params.max_accel_mps2)


def idm_accel_scalar(
    speed_mps: float, desired_mps: float, gap_m: float, leader_speed_mps: float, params: IdmParams
) -> float:
    """Scalar :func:`idm_accel` (MOBIL evaluates a handful of these per decision)."""
    return float(idm_accel(speed_mps, desired_mps, gap_m, leader_speed_mps, params))


def equilibrium_gap_m(speed_mps: float, params: IdmParams) -> float:
    """Steady-state gap behind a leader at the same speed when v0 >> v: s0 + v T
    (approximately)."""
    return params.min_gap_m + speed_mps * params.time_headway_s
