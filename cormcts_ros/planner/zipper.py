"""Zipper merging: which vehicle lets which merging vehicle in, at a lane drop.

Near the end of a lane that ends, a vehicle in it must merge into the lane it continues
into. There, the vehicle directly behind it in that lane lets it in: it treats the merging
vehicle as its leader and brakes for it, at no more than a bounded deceleration (zipper
merging, as drivers and SUMO's do). Each follower lets in the nearest merging vehicle ahead
of it, so the vehicles of both lanes alternate.

One rule for the traffic that reacts to the ego: the own world's drivers
(:mod:`cormcts_ros.worlds.sim.traffic`) and the CommonRoad world's reactive vehicles
(:mod:`cormcts_ros.worlds.commonroad.traffic`). The search's side of a zipper merge (slow
followers near the lane end let the ego in) is :func:`.step_kernel.zipper_merge`.
"""

from __future__ import annotations

import numpy as np

from cormcts_ros.planner.road import Road

STANDING_MPS = 0.5  # [m/s] a yielding vehicle slower than this stands: its patience runs


def merge_targets(
    road: Road, s_m: np.ndarray, lanes: np.ndarray, zipper_distance_m: float
) -> np.ndarray:
    """Per vehicle, the lane it has to merge into now (-1: none).

    A vehicle merges when its lane ends within ``zipper_distance_m`` ahead of ``s_m`` (and
    it is not past the end) and a lane that goes on is next to it
    (:meth:`.road.Road.continuing_lane_toward`).
    """
    targets = np.full(len(s_m), -1, dtype=np.int64)
    if zipper_distance_m <= 0.0:
        return targets
    for i, (s, lane) in enumerate(zip(s_m, lanes)):
        lane = int(lane)
        if not 0 <= lane < road.lane_count:
            continue
        to_end_m = road.lane_end_s_m(lane) - float(s)
        if not 0.0 <= to_end_m <= zipper_distance_m:
            continue
        other = road.continuing_lane_toward(lane, float(s))
        if other is not None and abs(other - lane) == 1:
            targets[i] = other
    return targets


def can_open_gap(
    gap_m: float, closing_speed_mps: float, min_gap_m: float, yield_decel_mps2: float
) -> bool:
    """Whether a follower ``gap_m`` behind a merging vehicle, closing on it at
    ``closing_speed_mps``, can still leave it ``min_gap_m`` braking at ``yield_decel_mps2``."""
    room_m = gap_m - min_gap_m
    if room_m <= 0.0:
        return False
    closing = max(closing_speed_mps, 0.0)
    return closing * closing / (2.0 * room_m) <= yield_decel_mps2


def standing_time_s(standing_s: float, speed_mps: float, dt_s: float) -> float:
    """A yielding vehicle's time stood waiting for its merger after one more step of
    ``dt_s`` at ``speed_mps`` (it drives on once this passes the worlds' patience)."""
    return standing_s + dt_s if speed_mps < STANDING_MPS else standing_s


def zipper_leaders(
    s_m: np.ndarray, lanes: np.ndarray, targets: np.ndarray, can_yield: np.ndarray
) -> np.ndarray:
    """Per vehicle, the merging vehicle it lets in (-1: none).

    ``lanes``: each vehicle's lane; ``targets``: :func:`merge_targets`; ``can_yield``: which
    vehicles may let someone in (e.g. not the ego, not a vehicle changing lanes). The
    follower of a merging vehicle is the nearest vehicle behind it (or beside it, its
    station not ahead) in the target lane; a follower of several lets in the nearest.
    """
    leaders = np.full(len(s_m), -1, dtype=np.int64)
    for m in np.flatnonzero(targets >= 0):
        behind = np.flatnonzero(
            can_yield & (lanes == targets[m]) & (s_m <= s_m[m]) & (np.arange(len(s_m)) != m)
        )
        if behind.size == 0:
            continue
        f = behind[np.argmax(s_m[behind])]
        if leaders[f] < 0 or s_m[m] < s_m[leaders[f]]:
            leaders[f] = m
    return leaders
