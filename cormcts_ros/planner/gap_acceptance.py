"""The one lane-change gap model: which gaps in the target lane a lane change may take.

Written once as shared math (:func:`jitable`): the tree search's step kernel runs it on the
forecast at every lane change it simulates (``gap.in_search``), and the supervisor's safety
gate (:mod:`.safety_gate`) runs it on the current scene, with the same parameters
(:class:`~cormcts_ros.planner.config.GapAcceptanceConfig`), so the gate refuses only what the
search, too, saw as unsafe.

Every vehicle whose box would overlap the ego's corridor once the ego is in the target lane,
or whose body reaches into the target lane (a straddler, e.g. one changing lanes itself),
counts, not only the nearest on each side. Behind the ego (a new follower at ``v_f``, the
ego at ``v_e``), the needed bumper-to-bumper gap is

    g_f = min_gap + v_f T + dv rho_f + dv^2 / (2 b_f),   dv = max(v_f - v_e, 0)

(the follower keeps its speed for its reaction time rho_f, then brakes at no more than b_f to
the ego's speed); ahead of it (a new leader at ``v_l``)

    g_l = min_gap + v_e T + dv rho_e + dv^2 / (2 b_e),   dv = max(v_e - v_l, 0).

A vehicle alongside has a negative gap and is never acceptable.

Zipper merging: a follower no faster than ``yield_max_speed_mps`` is taken to let the ego
in (it brakes for the ego, so its current position does not bind). The step kernel passes
``gap.zipper_max_speed_mps`` for the forecast's future of a merge out of an ending lane near
its end (:func:`.step_kernel.zipper_merge`); the present (the root, the supervisor's gate)
passes :data:`NO_YIELDING`: whether a driver actually lets the ego in is seen, not assumed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from cormcts_ros.planner.backends.shared import jitable
from cormcts_ros.planner.config import GapAcceptanceConfig

NO_YIELDING = -1.0  # [m/s] yield_max_speed_mps when no follower is taken to let the ego in
# [m] a vehicle whose body reaches this far into a lane is in it (a straddler is in both lanes;
# ordinary lane-position noise of 0.5-1 m keeps a car's body out of the next lane)
LANE_OCCUPANCY_M = 0.3


def lane_corridor_m(agent_width_m: np.ndarray, lane_width_m: float) -> np.ndarray:
    """Per agent, the lateral distance to a lane's centre below which its body reaches
    :data:`LANE_OCCUPANCY_M` into that lane (``lane_width_m``: the road's narrowest lane)."""
    return 0.5 * lane_width_m + 0.5 * np.asarray(agent_width_m) - LANE_OCCUPANCY_M


@jitable
def in_lane(agent, lane_d_m: float) -> bool:
    """Whether the gap model counts ``agent`` (an AGENT record) in the lane centred at
    ``lane_d_m``: its box would overlap the ego's there, or its body is in that lane."""
    return abs(agent["d_m"] - lane_d_m) < max(agent["corridor_m"], agent["lane_corridor_m"])


@jitable
def needed_gap_m(
    rear_speed_mps: float,
    front_speed_mps: float,
    reaction_s: float,
    decel_mps2: float,
    time_gap_s: float,
    min_gap_m: float,
) -> float:
    """Gap the rear vehicle needs behind the front one (module docstring: g_f with the new
    follower as the rear vehicle, g_l with the ego as the rear vehicle)."""
    closing = max(rear_speed_mps - front_speed_mps, 0.0)
    return (
        min_gap_m
        + max(rear_speed_mps, 0.0) * time_gap_s
        + closing * reaction_s
        + closing * closing / (2.0 * decel_mps2)
    )


@jitable
def target_lane_gaps(
    ego_s_m: float,
    ego_speed_mps: float,
    target_d_m: float,
    agent_s_m,
    agent_speed_mps,
    agents,
    sample: int,
    follower_reaction_s: float,
    follower_decel_mps2: float,
    ego_reaction_s: float,
    ego_decel_mps2: float,
    time_gap_s: float,
    min_gap_m: float,
    yield_max_speed_mps: float,
) -> tuple:
    """The worst new leader and new follower of a lane change toward ``target_d_m``.

    ``agents`` are the step tables' AGENT records (:func:`.step_tables.agent_table`) and
    ``agent_s_m`` / ``agent_speed_mps`` their positions and speeds (at least as many). Agents
    count that are in the target lane (:func:`in_lane`: their box would overlap the ego's
    there, or their body reaches into it) and that exist at forecast row ``sample``
    (``active_from_sample``). Returns
    (leader, leader gap, leader needed, follower, follower gap, follower needed): on each side
    the agent index with the smallest gap minus needed gap (-1 and gaps inf / 0 when there
    is none). The lane change is acceptable when both gaps are at least what is needed.
    Followers no faster than ``yield_max_speed_mps`` let the ego in and do not count (module
    docstring).
    """
    leader, follower = -1, -1
    leader_gap, leader_need = math.inf, 0.0
    follower_gap, follower_need = math.inf, 0.0
    leader_margin, follower_margin = math.inf, math.inf
    for j in range(agents.shape[0]):
        if not in_lane(agents[j], target_d_m) or sample < agents[j]["active_from_sample"]:
            continue
        ds = agent_s_m[j] - ego_s_m
        gap = abs(ds) - agents[j]["half_length_sum_m"]
        if ds >= 0.0:
            need = needed_gap_m(
                ego_speed_mps,
                agent_speed_mps[j],
                ego_reaction_s,
                ego_decel_mps2,
                time_gap_s,
                min_gap_m,
            )
            if gap - need < leader_margin:
                leader, leader_gap, leader_need, leader_margin = j, gap, need, gap - need
        elif agent_speed_mps[j] > yield_max_speed_mps:
            need = needed_gap_m(
                agent_speed_mps[j],
                ego_speed_mps,
                follower_reaction_s,
                follower_decel_mps2,
                time_gap_s,
                min_gap_m,
            )
            if gap - need < follower_margin:
                follower, follower_gap, follower_need, follower_margin = j, gap, need, gap - need
    return leader, leader_gap, leader_need, follower, follower_gap, follower_need


@jitable
def gaps_acceptable(
    leader_gap_m: float, leader_need_m: float, follower_gap_m: float, follower_need_m: float
) -> bool:
    """Whether both sides of :func:`target_lane_gaps` leave at least the needed gap."""
    return leader_gap_m >= leader_need_m and follower_gap_m >= follower_need_m


class TargetLaneGaps(NamedTuple):
    """:func:`target_lane_gaps` with names (indices into the agents given; -1: none)."""

    leader: int
    leader_gap_m: float
    leader_needed_m: float
    follower: int
    follower_gap_m: float
    follower_needed_m: float

    @property
    def acceptable(self) -> bool:
        return gaps_acceptable(
            self.leader_gap_m, self.leader_needed_m, self.follower_gap_m, self.follower_needed_m
        )


def gaps_of_agents(
    ego_s_m: float,
    ego_speed_mps: float,
    target_d_m: float,
    agent_s_m: np.ndarray,
    agent_speed_mps: np.ndarray,
    agents: np.ndarray,
    config: GapAcceptanceConfig,
) -> TargetLaneGaps:
    """:func:`target_lane_gaps` of the present (nobody is assumed to let the ego in) with the
    parameters of ``config``."""
    return TargetLaneGaps(
        *target_lane_gaps(
            ego_s_m,
            ego_speed_mps,
            target_d_m,
            agent_s_m,
            agent_speed_mps,
            agents,
            0,
            config.follower_reaction_s,
            config.follower_decel_mps2,
            config.ego_reaction_s,
            config.ego_decel_mps2,
            config.time_gap_s,
            config.min_gap_m,
            NO_YIELDING,
        )
    )
