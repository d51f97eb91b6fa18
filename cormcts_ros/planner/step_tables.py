"""The per-plan tables the step kernel reads: named records, built once per plan.

:mod:`.step_kernel` is written against these numpy structured arrays (field access by
name, ``table[i]["field"]``), which both backends read: the Python backend as numpy
arrays, the numba backend as records compiled to plain struct access. They are grouped
in :class:`StepTables`, one argument for every kernel.

- ``params``: one :data:`PARAMS` record, the scalar constants of a plan (time grid, ego
  size, safety and profit parameters, mission, rules);
- ``commands``: :data:`COMMAND` records by (lane, maneuver), what a maneuver does from a
  lane (``StepModel.command``);
- ``lanes``: :data:`LANE` records by lane (drivable stretch, limit, agents in it);
- ``continuing``: per lane, the lanes that continue beyond its end, nearest first (-1 pads);
- ``members``: :data:`MEMBER` records by (lane, k), the agents in each lane;
- ``agents``: :data:`AGENT` records by forecast column, the interaction geometry;
- ``comfort``: q_comfort by (origin row, maneuver, longitudinal peak, lateral peak used),
  see :func:`comfort_table`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, lateral_peak_mps2, profile_code
from cormcts_ros.planner.profit import GRAVITY_MPS2, comfort_level
from cormcts_ros.planner.rear_guard import guard_samples
from cormcts_ros.planner.scene import MissionKind

MANEUVER_COUNT = len(ALL_MANEUVERS)
F8, I8, B1 = np.float64, np.int64, np.bool_

PARAMS = np.dtype(
    [
        # time grid and ego
        ("dt_s", F8),
        ("samples_per_step", I8),
        ("lane_change_s", F8),
        ("lane_change_profile", I8),  # maneuvers.lateral_progress code
        ("ego_half_length_m", F8),
        ("enter_index", I8),
        ("leave_index", I8),  # lane-change samples at which the body enters / has left
        # interaction (safety resource)
        ("min_gap_m", F8),
        ("time_headway_s", F8),
        ("ttc_ref_s", F8),
        ("rear_headway_s", F8),
        ("cut_in_decel_mps2", F8),
        ("speed_lookahead_m", F8),
        ("speed_closing_time_s", F8),
        # the lane-change gap model (gap_acceptance; config.gap)
        ("gap_in_search", B1),
        ("gap_follower_reaction_s", F8),
        ("gap_follower_decel_mps2", F8),
        ("gap_ego_reaction_s", F8),
        ("gap_ego_decel_mps2", F8),
        ("gap_time_gap_s", F8),
        ("gap_min_gap_m", F8),
        ("gap_zipper_distance_m", F8),
        ("gap_zipper_max_speed_mps", F8),
        # samples from a lane change's start to the end of its rear guard (0: off)
        ("gap_rear_guard_samples", I8),
        # road and mission
        ("lane_count", I8),
        ("mission_active", B1),
        ("mission_lane", I8),
        ("mission_open_s_m", F8),
        ("mission_close_s_m", F8),
        ("turn_left_mission", B1),
        ("apriori_lookahead_m", F8),
        ("has_intersection", B1),
        ("stop_line_s_m", F8),
        # rules (feasibility)
        ("lane_end_buffer_m", F8),
        ("no_change_before_stop_m", F8),
        ("min_change_start_speed_mps", F8),
        # maneuvers
        ("decel_mps2", F8),
        ("lane_change_accel_mps2", F8),
        # objective, speed and energy resources
        ("objective_min_speed_mps", F8),
        ("objective_buffer_m", F8),
        ("objective_margin_m", F8),
        ("counts_blockers", B1),
        ("overspeed_tolerance", F8),
        ("rolling_accel_mps2", F8),
        ("aero_per_m", F8),
        ("energy_reference_w_per_kg", F8),
        # profit: weights and reference levels in ResourceLevels order, loss aversion
        ("w_safety", F8),
        ("w_speed", F8),
        ("w_objective", F8),
        ("w_comfort", F8),
        ("w_apriori_lane", F8),
        ("w_energy", F8),
        ("r_safety", F8),
        ("r_speed", F8),
        ("r_objective", F8),
        ("r_comfort", F8),
        ("r_apriori_lane", F8),
        ("r_energy", F8),
        ("loss_aversion", F8),
    ],
    align=True,
)

COMMAND = np.dtype(
    [
        ("target", I8),  # lane the maneuver ends in (may be off the road)
        ("lane_change", B1),
        ("accel_mps2", F8),
        ("bound_mps", F8),  # longitudinal command toward the limit (StepModel.command)
        ("target_d_m", F8),  # lateral position the maneuver ends at
        ("origin_start_s_m", F8),
        ("origin_end_s_m", F8),  # drivable stretch of the lane it starts from
        ("target_start_s_m", F8),
        ("target_end_s_m", F8),  # of the target lane (inf, inf: no such lane)
        ("origin_is_mission", B1),
        ("target_is_mission", B1),
        ("limit_mps", F8),  # speed limit of the target lane (clamped to the road)
    ],
    align=True,
)

LANE = np.dtype(
    [("start_s_m", F8), ("end_s_m", F8), ("limit_mps", F8), ("members", I8)], align=True
)

MEMBER = np.dtype([("column", I8), ("half_length_sum_m", F8)], align=True)

AGENT = np.dtype(
    [
        ("d_m", F8),
        ("half_length_sum_m", F8),
        ("half_width_sum_m", F8),
        ("corridor_m", F8),
        # the gap model counts the agent in a lane whose centre is closer than
        # max(corridor_m, lane_corridor_m): its box overlaps the ego's there, or its body is
        # in that lane (gap_acceptance.lane_corridor_m)
        ("lane_corridor_m", F8),
        # the agent exists from this forecast sample on (a predicted merge: its copy in the
        # lane it merges into appears when it is predicted to merge; 0 = from now)
        ("active_from_sample", I8),
        # until this forecast sample the agent does not react to the ego and its gap behind
        # the ego counts (a new follower under the rear guard, step_kernel.rear_guard_row;
        # 0 = none)
        ("unaware_until_sample", I8),
    ],
    align=True,
)

# Longitudinal peak of a step, the third index of the comfort table.
LONG_NONE = 0  # the speed did not change
LONG_COMMAND = 1  # |the command's acceleration|
LONG_MERGE_BRAKE = 2  # a lane change braking to the merge speed: decel_mps2
LONG_KINDS = 3


class StepTables(NamedTuple):
    """Everything the step kernel reads besides the forecast and the state (see the module)."""

    params: np.ndarray  # (1,) PARAMS
    commands: np.ndarray  # (lanes, maneuvers) COMMAND
    lanes: np.ndarray  # (lanes,) LANE
    continuing: np.ndarray  # (lanes, max(lanes - 1, 1)) int64
    members: np.ndarray  # (lanes, widest lane) MEMBER
    agents: np.ndarray  # (agents,) AGENT
    comfort: np.ndarray  # (lanes + 1, maneuvers, LONG_KINDS, 2) float64; row ``lanes`` is the root


def rear_guard_samples(config) -> int:
    """Samples from a lane change's start to the end of its rear guard (0: off; config.gap)."""
    guard_s = config.gap.rear_guard_s
    if guard_s <= 0.0:
        return 0
    m = config.maneuver
    return guard_samples(m.lane_change_duration_s + guard_s, m.sample_dt_s)


def params_record(config, road, mission, enter_index: int, leave_index: int) -> np.ndarray:
    """The :data:`PARAMS` record of a plan (``config``: PlannerConfig; ``mission`` active or
    not)."""
    pc, rules, m, gap = config.profit, config.rules, config.maneuver, config.gap
    w, ref = pc.weights, pc.references
    intersection = road.intersection
    active = mission.kind is not MissionKind.DRIVE_ON and mission.target_lane is not None
    values = {
        "dt_s": m.sample_dt_s,
        "samples_per_step": m.samples_per_step,
        "lane_change_s": m.lane_change_duration_s,
        "lane_change_profile": profile_code(m.lane_change_profile),
        "ego_half_length_m": 0.5 * config.vehicle.length_m,
        "enter_index": enter_index,
        "leave_index": leave_index,
        "min_gap_m": pc.safety_min_gap_m,
        "time_headway_s": pc.safety_time_headway_s,
        "ttc_ref_s": pc.safety_ttc_ref_s,
        "rear_headway_s": pc.rear_time_headway_s,
        "cut_in_decel_mps2": pc.cut_in_safe_decel_mps2,
        "speed_lookahead_m": pc.speed_lookahead_m,
        "speed_closing_time_s": pc.speed_closing_time_s,
        "gap_in_search": gap.in_search,
        "gap_follower_reaction_s": gap.follower_reaction_s,
        "gap_follower_decel_mps2": gap.follower_decel_mps2,
        "gap_ego_reaction_s": gap.ego_reaction_s,
        "gap_ego_decel_mps2": gap.ego_decel_mps2,
        "gap_time_gap_s": gap.time_gap_s,
        "gap_min_gap_m": gap.min_gap_m,
        "gap_zipper_distance_m": gap.zipper_distance_m,
        "gap_zipper_max_speed_mps": gap.zipper_max_speed_mps,
        "gap_rear_guard_samples": rear_guard_samples(config),
        "lane_count": road.lane_count,
        "mission_active": active,
        "mission_lane": mission.target_lane if mission.target_lane is not None else -1,
        "mission_open_s_m": mission.open_s_m,
        "mission_close_s_m": mission.close_s_m,
        "turn_left_mission": mission.kind is MissionKind.TURN_LEFT,
        "apriori_lookahead_m": pc.apriori_lookahead_m,
        "has_intersection": intersection is not None,
        "stop_line_s_m": intersection.stop_line_s_m if intersection is not None else np.inf,
        "lane_end_buffer_m": rules.lane_end_buffer_m,
        "no_change_before_stop_m": rules.no_lane_change_before_intersection_m,
        "min_change_start_speed_mps": rules.min_lane_change_start_speed_mps,
        "decel_mps2": m.decel_mps2,
        "lane_change_accel_mps2": m.lane_change_accel_mps2,
        "objective_min_speed_mps": pc.objective_min_speed_mps,
        "objective_buffer_m": pc.objective_buffer_m,
        "objective_margin_m": pc.objective_margin_m,
        "counts_blockers": pc.objective_counts_blockers,
        "overspeed_tolerance": pc.overspeed_tolerance,
        "rolling_accel_mps2": pc.energy_roll_coeff * GRAVITY_MPS2,
        "aero_per_m": pc.energy_aero_per_mass,
        "energy_reference_w_per_kg": pc.energy_ref_power_w_per_kg,
        "w_safety": w.safety,
        "w_speed": w.speed,
        "w_objective": w.objective,
        "w_comfort": w.comfort,
        "w_apriori_lane": w.apriori_lane,
        "w_energy": w.energy,
        "r_safety": ref.safety,
        "r_speed": ref.speed,
        "r_objective": ref.objective,
        "r_comfort": ref.comfort,
        "r_apriori_lane": ref.apriori_lane,
        "r_energy": ref.energy,
        "loss_aversion": pc.loss_aversion,
    }
    return np.array([tuple(values[name] for name in PARAMS.names)], dtype=PARAMS)


def lane_table(road, agent_lane: np.ndarray) -> np.ndarray:
    """The :data:`LANE` records of ``road`` (``agent_lane``: the lane of each agent)."""
    table = np.zeros(road.lane_count, dtype=LANE)
    table["start_s_m"] = [lane.start_s_m for lane in road.lanes]
    table["end_s_m"] = [lane.end_s_m for lane in road.lanes]
    table["limit_mps"] = [lane.speed_limit_mps for lane in road.lanes]
    if agent_lane.size:
        table["members"] = np.bincount(agent_lane, minlength=road.lane_count)[: road.lane_count]
    return table


def continuing_table(lanes: np.ndarray) -> np.ndarray:
    """Per lane, the other lanes that end after it does, nearest first, then rightmost (-1
    pads)."""
    count = lanes.shape[0]
    ends = lanes["end_s_m"]
    table = np.full((count, max(count - 1, 1)), -1, dtype=np.int64)
    for lane in range(count):
        ordered = sorted(
            (i for i in range(count) if i != lane and ends[i] > ends[lane]),
            key=lambda i: (abs(i - lane), i),
        )
        table[lane, : len(ordered)] = ordered
    return table


def member_table(
    agent_lane: np.ndarray, half_length_sum_m: np.ndarray, lane_count: int
) -> np.ndarray:
    """The :data:`MEMBER` records: the agents of each lane, in column order."""
    counts = (
        np.bincount(agent_lane, minlength=lane_count)
        if agent_lane.size
        else np.zeros(lane_count, int)
    )
    table = np.zeros((lane_count, max(int(counts.max(initial=0)), 1)), dtype=MEMBER)
    for lane in range(lane_count):
        columns = np.flatnonzero(agent_lane == lane)
        table[lane, : columns.size]["column"] = columns
        table[lane, : columns.size]["half_length_sum_m"] = half_length_sum_m[columns]
    return table


def agent_table(
    d_m: np.ndarray,
    half_length_sum_m: np.ndarray,
    half_width_sum_m: np.ndarray,
    corridor_m: np.ndarray,
    active_from_sample: np.ndarray | None = None,
    unaware_until_sample: np.ndarray | None = None,
    lane_corridor_m: np.ndarray | None = None,
) -> np.ndarray:
    """The :data:`AGENT` records, by forecast column (``active_from_sample`` None: all now;
    ``unaware_until_sample`` None: none under a rear guard; ``lane_corridor_m`` None: lane
    membership by ``corridor_m`` alone)."""
    table = np.zeros(d_m.shape[0], dtype=AGENT)
    table["d_m"], table["half_length_sum_m"] = d_m, half_length_sum_m
    table["half_width_sum_m"], table["corridor_m"] = half_width_sum_m, corridor_m
    table["lane_corridor_m"] = corridor_m if lane_corridor_m is None else lane_corridor_m
    if active_from_sample is not None:
        table["active_from_sample"] = active_from_sample
    if unaware_until_sample is not None:
        table["unaware_until_sample"] = unaware_until_sample
    return table


def comfort_rows(commands: np.ndarray, origins: list[tuple[int, float]], config) -> np.ndarray:
    """q_comfort rows for origins (lane, d at the step start), see :func:`comfort_table`."""
    m = config.maneuver
    table = np.zeros((len(origins), MANEUVER_COUNT, LONG_KINDS, 2))
    memo: dict[tuple[float, float], float] = {}
    for row, (lane, d0_m) in enumerate(origins):
        for maneuver in range(MANEUVER_COUNT):
            command = commands[lane, maneuver]
            peak_lat = lateral_peak_mps2(
                d0_m,
                float(command["target_d_m"]),
                m.lane_change_duration_s,
                profile_code(m.lane_change_profile),
            )
            peaks_long = (0.0, abs(float(command["accel_mps2"])), abs(-m.decel_mps2))
            for kind, peak_long in enumerate(peaks_long):
                for lat_used in (0, 1):
                    key = (peak_long, peak_lat if lat_used else 0.0)
                    value = memo.get(key)
                    if value is None:
                        value = memo[key] = comfort_level(key[0], key[1], config.profit)
                    table[row, maneuver, kind, lat_used] = value
    return table


def comfort_table(
    lane_rows: np.ndarray, commands: np.ndarray, root_lane: int, root_d_m: float, config
) -> np.ndarray:
    """q_comfort by (origin, maneuver, longitudinal peak, lateral peak used).

    Origin ``lane`` for a state on that lane's centre (every state but the root) and
    ``lanes`` for the root (its d and lane are the ego's). The longitudinal peak is 0
    (:data:`LONG_NONE`), the command's |acceleration| (:data:`LONG_COMMAND`) or, for a lane
    change braking to its merge speed, ``decel_mps2`` (:data:`LONG_MERGE_BRAKE`); the
    lateral one the cosine profile's peak or 0: these values cover every step, so
    ``math.hypot`` runs in Python only.
    """
    root = comfort_rows(commands, [(root_lane, root_d_m)], config)
    return np.concatenate((lane_rows, root))
