"""One simulated maneuver step, scored with COR-MP: the math, written once.

Every function here is shared math (:func:`jitable`): the Python backend runs it as it is,
the numba backend compiles the same source (the tree search's compiled loop calls these
functions directly). They read the per-plan tables of :mod:`.step_tables` and the agents'
forecast (``fs``/``fv``: (samples + 1, columns) arrays of s and speed, row 0 = now).

A step from (s0, d0, v0) in ``lane`` under ``maneuver``:

1. the longitudinal command (a lane change adapts to the speed of the lane it enters:
   :func:`merge_speed_mps`) and the ego's closed-form motion at the samples
   ``dt .. samples dt`` (:func:`.maneuvers.bounded_motion_at`,
   :func:`.maneuvers.lateral_offset_m`);
2. the first road event (:func:`road_outcome`): off road, mission done, mission failed;
3. the interaction with the agents (:func:`interaction`): collision, the smallest gap
   ratio, the speed the leaders let the ego keep at the end;
4. the COR-MP resources of the reached state and its value v (:func:`score_step`).

Outcome codes are the ``STEP_*`` constants (``StepModel`` maps them to ``Outcome``).
"""

from __future__ import annotations

import math

import numpy as np

from cormcts_ros.planner.backends.shared import jitable
from cormcts_ros.planner.gap_acceptance import (
    NO_YIELDING,
    gaps_acceptable,
    in_lane,
    target_lane_gaps,
)
from cormcts_ros.planner.maneuvers import Maneuver, bounded_motion_at, lateral_offset_m
from cormcts_ros.planner.profit import (
    apriori_lane_level,
    energy_level,
    lane_change_distance_m,
    leader_sustained_speed_mps,
    objective_level,
    pass_or_yield_distance_m,
    required_gap_m,
    safety_level,
    specific_traction_power_w_per_kg,
    speed_level,
    sustainable_speed_mps,
    utility_sum,
)
from cormcts_ros.planner.step_tables import LONG_COMMAND, LONG_MERGE_BRAKE, LONG_NONE

STEP_RUNNING = 0
STEP_MISSION_DONE = 1
STEP_OFF_ROAD = 2  # drove past a lane end or off the road
STEP_MISSION_FAILED = 3  # passed the mission window in another lane
STEP_COLLISION = 4

STANDSTILL_MPS = 0.1  # [m/s] below this the ego counts as standing
ACCELERATE_MIN_MARGIN_MPS = 1e-3  # [m/s] no accelerating this close below the speed bound
# [m] a lane change barely begun when the mission is done did not happen
MISSION_LATERAL_TOLERANCE_M = 0.05
MIN_CLOSING_SPEED_MPS = 1e-6  # [m/s] floor of the closing speed in the time-to-collision ratio
MIN_ROOM_M = 1e-6  # [m] floor of the room a new follower has to brake in
MIN_NEEDED_DECEL_MPS2 = 1e-9  # [m/s^2] floor of the braking a cut-in asks of a new follower


@jitable
def is_failure(code: int) -> bool:
    """Whether a step outcome code is a failure (collision, off road, mission failed)."""
    return code != STEP_RUNNING and code != STEP_MISSION_DONE


@jitable
def clamped_lane(lane: int, lane_count: int) -> int:
    """``lane`` clamped to the road's lanes."""
    return min(max(lane, 0), lane_count - 1)


# --- the agents' side: merge speed, objective --------------------------------------------------


@jitable
def merge_speed_mps(tables, fs, fv, lane: int, s0_m: float, sample: int) -> float:
    """Speed a lane change into ``lane`` adapts to: what that lane sustains at the step start.

    The lane's limit, capped by what the agents ahead of the ego in that lane within
    ``speed_lookahead_m`` let it keep (:func:`leader_speed_cap_mps`: the sustainable speed
    the speed resource credits, so no credited progress is given up). A lane change that
    always accelerated toward the limit could not merge behind a slower vehicle.
    """
    p = tables.params[0]
    limit = tables.lanes[lane]["limit_mps"]
    count = tables.lanes[lane]["members"]
    cap = math.inf
    for k in range(count):
        member = tables.members[lane, k]
        j = member["column"]
        if sample < tables.agents[j]["active_from_sample"]:
            continue  # a predicted merger not in the lane yet
        gap = fs[sample, j] - s0_m - member["half_length_sum_m"]
        if fs[sample, j] > s0_m and gap < p["speed_lookahead_m"]:
            cap = min(cap, leader_speed_cap_mps(p, fv[sample, j], gap))
    return sustainable_speed_mps(limit, cap)


@jitable
def leader_speed_cap_mps(p, leader_speed_mps: float, gap_m: float) -> float:
    """Speed a leader ``gap_m`` (bumper to bumper) ahead lets the ego keep
    (:func:`.profit.leader_sustained_speed_mps` with the safety resource's needed gap)."""
    needed_m = required_gap_m(max(leader_speed_mps, 0.0), p["time_headway_s"], p["min_gap_m"])
    return leader_sustained_speed_mps(
        leader_speed_mps, gap_m - needed_m, p["speed_closing_time_s"]
    )


@jitable
def needed_distance_m(
    tables, fs, fv, s_m: float, lane: int, speed_mps: float, sample: int, target_lane: int
) -> float:
    """Distance needed to get from ``lane`` into ``target_lane``.

    n lane changes, plus the distance to pass or yield to the vehicle that blocks the
    first of them (in the adjacent lane toward the target, too close to merge next to).
    """
    p = tables.params[0]
    changes = target_lane - lane
    if changes == 0:
        return 0.0
    needed = lane_change_distance_m(
        changes,
        speed_mps,
        p["lane_change_s"],
        p["objective_min_speed_mps"],
        p["objective_buffer_m"],
    )
    if tables.agents.shape[0] == 0 or not p["counts_blockers"]:
        return needed
    side = lane + (1 if changes > 0 else -1)
    if side < 0 or side >= p["lane_count"] or tables.lanes[side]["members"] == 0:
        return needed
    ego_headway_m = speed_mps * p["time_headway_s"]
    extra = 0.0
    for k in range(tables.lanes[side]["members"]):
        member = tables.members[side, k]
        j = member["column"]
        if sample < tables.agents[j]["active_from_sample"]:
            continue
        half_lengths_m = member["half_length_sum_m"]
        ds = fs[sample, j] - s_m
        other_speed_mps = fv[sample, j]
        ahead_m = ds + half_lengths_m + p["min_gap_m"] + other_speed_mps * p["rear_headway_s"]
        behind_m = half_lengths_m + p["min_gap_m"] + ego_headway_m - ds
        if ahead_m > 0.0 and behind_m > 0.0:
            distance = pass_or_yield_distance_m(
                ahead_m, behind_m, speed_mps, other_speed_mps, p["decel_mps2"]
            )
            if distance > extra:
                extra = distance
    return needed + extra


@jitable
def objective_of_state(
    tables, fs, fv, s_m: float, lane: int, speed_mps: float, sample: int
) -> float:
    """q_objective: spare distance for the lane changes still owed (lane end, mission).

    The left-turn lane of a TURN_LEFT mission "ends" at the stop line by design.
    """
    p = tables.params[0]
    if not 0 <= lane < p["lane_count"]:
        return 0.0
    level = 1.0
    lane_end = tables.lanes[lane]["end_s_m"]
    if math.isfinite(lane_end) and not (p["turn_left_mission"] and p["mission_lane"] == lane):
        other = -1
        for k in range(tables.continuing.shape[1]):
            index = tables.continuing[lane, k]
            if index < 0:
                break
            if tables.lanes[index]["start_s_m"] <= s_m <= tables.lanes[index]["end_s_m"]:
                other = index
                break
        if other >= 0:
            available = lane_end - s_m - p["ego_half_length_m"]
            needed = needed_distance_m(tables, fs, fv, s_m, lane, speed_mps, sample, other)
            q = objective_level(available, needed, p["objective_margin_m"])
            if q < level:
                level = q
    if p["mission_active"]:
        available = p["mission_close_s_m"] - s_m
        needed = needed_distance_m(tables, fs, fv, s_m, lane, speed_mps, sample, p["mission_lane"])
        q = objective_level(available, needed, p["objective_margin_m"])
        if q < level:
            level = q
    return level


@jitable
def preferred_lane(tables, s_m: float) -> int:
    """The a-priori lane: the mission's lane when near it, else the rightmost lane at s."""
    p = tables.params[0]
    if p["mission_active"] and p["mission_close_s_m"] - s_m <= p["apriori_lookahead_m"]:
        return p["mission_lane"]
    for lane in range(p["lane_count"]):
        if tables.lanes[lane]["start_s_m"] <= s_m <= tables.lanes[lane]["end_s_m"]:
            return lane
    return 0


# --- road events -----------------------------------------------------------------------------


@jitable
def first_off_road(
    s_e, i0: int, i1: int, n: int, lane_start_m: float, lane_end_m: float, half_length_m: float
) -> int:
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


@jitable
def first_inside(s_e, i0: int, i1: int, n: int, open_s_m: float, close_s_m: float) -> int:
    """First sample in [i0, i1) inside the mission window [open, close] (n: none)."""
    k = i0
    while k < i1 and s_e[k] < open_s_m:
        k += 1
    return k if k < i1 and s_e[k] <= close_s_m else n


@jitable
def road_outcome(p, command, s_e, n: int) -> tuple[int, int]:
    """(outcome code, sample index) of the first road event along ``s_e``; n: none.

    During a lane change the ego's body occupies its origin lane until it has fully left it
    (sample ``leave_index``) and the target lane from the moment it starts to enter it
    (``enter_index``): both lanes must exist while occupied. The mission is done once the
    ego is fully inside the mission lane within the window, and failed when it passes the
    window's end without that. Ties: done, then off road, then failed (a turn lane "ends"
    at its stop line).
    """
    enter, leave = (p["enter_index"], p["leave_index"]) if command["lane_change"] else (n, n)
    half_length_m = p["ego_half_length_m"]
    first_off = n
    i1 = min(leave, n)
    if i1 > 0:
        first_off = min(
            first_off,
            first_off_road(
                s_e,
                0,
                i1,
                n,
                command["origin_start_s_m"],
                command["origin_end_s_m"],
                half_length_m,
            ),
        )
    i0 = min(enter, n)
    if i0 < n:
        first_off = min(
            first_off,
            first_off_road(
                s_e,
                i0,
                n,
                n,
                command["target_start_s_m"],
                command["target_end_s_m"],
                half_length_m,
            ),
        )
    first_done = n
    first_fail = n
    if p["mission_active"]:
        open_s_m, close_s_m = p["mission_open_s_m"], p["mission_close_s_m"]
        if command["origin_is_mission"]:
            first_done = min(
                first_done, first_inside(s_e, 0, min(enter, n), n, open_s_m, close_s_m)
            )
        if command["target_is_mission"]:
            first_done = min(
                first_done, first_inside(s_e, min(leave, n), n, n, open_s_m, close_s_m)
            )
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


# --- the agents along the step ---------------------------------------------------------------


@jitable
def rear_guard_row(
    p,
    agent,
    speed_mps: float,
    sample: int,
    d0_m: float,
    d_end_m: float,
    lane_change: bool,
    yield_max_speed_mps: float,
) -> int:
    """Forecast row until which ``agent`` (at ``speed_mps`` at ``sample``), if behind the ego
    then, is under the rear guard (config ``gap.rear_guard_s``): a new follower that does not
    react to the ego.

    The row the plan's guard gives it (``unaware_until_sample``: the ego entered its lane in
    a lane change that began before the plan), and for a lane change beginning at ``sample``
    into its lane, ``gap_rear_guard_samples`` after that start, unless it is slow enough to let
    the ego in (a zipper merge, ``yield_max_speed_mps``). A follower in the lane a lane change
    leaves is judged as behind an ego that kept its lane: no guard.
    """
    if lane_change and abs(agent["d_m"] - d0_m) < agent["corridor_m"]:
        return 0
    until = agent["unaware_until_sample"]
    guard = p["gap_rear_guard_samples"]
    if lane_change and guard > 0 and in_lane(agent, d_end_m) and speed_mps > yield_max_speed_mps:
        until = max(until, sample + guard)
    return until


@jitable
def guarded_follower_ratio(p, gap_m: float, follower_speed_mps: float, overlap: bool, ds_m: float):
    """Gap ratio of a new follower under the rear guard: its gap over the gap it needs behind
    the ego (``min_gap + v_f T_rear``, as after a cut-in); 0 when it overlaps the ego or has
    passed it (the forecast lets it drive on: the ego stays in its way)."""
    if overlap or ds_m > 0.0:
        return 0.0
    return gap_m / required_gap_m(follower_speed_mps, p["rear_headway_s"], p["min_gap_m"])


@jitable
def interaction(
    tables,
    fs,
    fv,
    sample: int,
    n: int,
    s_e,
    v_e,
    d_e,
    s0_m: float,
    d0_m: float,
    v0_mps: float,
    lane_change: bool,
    yield_max_speed_mps: float,
) -> tuple[float, float, bool]:
    """(min gap ratio, leader speed cap at the end, collided) of the ego's samples against the
    agents.

    Only agents whose corridor the ego can touch moving from d0 to its final d count.
    An agent counts from its ``active_from_sample`` on (a predicted merger appears in the lane
    it merges into then, and is no follower: it merges in beside or ahead of the ego). Agents
    behind the ego when the step starts follow it: the prediction does not make
    them react, so their overlaps are not the ego's collisions; those in the lane the ego
    starts from are responsible for their gap. Except under a rear guard
    (:func:`rear_guard_row`): until then a new follower in the lane the ego enters does not
    react to it, its :func:`guarded_follower_ratio` joins the gap ratio, and in a lane change
    its overlap is a collision. A non-follower whose box overlaps the ego's
    is a collision -> (0, inf, True). The gap ratio is the smallest, over samples and
    non-followers ahead in the ego's corridor, of min(gap / (s_min + v_ego T),
    gap / (closing speed x T_ttc)); for a lane change, the followers that enter the ego's
    corridor (the new followers of the target lane) add min(gap / (s_min + v_f T_rear),
    b_safe / b_needed), the braking the cut-in asks of them (MOBIL-style), except those no
    faster than ``yield_max_speed_mps``, which let the ego in (:func:`zipper_merge`). The
    leader speed cap is the lowest :func:`leader_speed_cap_mps` of the non-followers ahead
    in the corridor within the lookahead at the last sample (inf: none).
    """
    p = tables.params[0]
    agents = tables.agents
    m = agents.shape[0]
    low, high = min(d0_m, d_e[n - 1]), max(d0_m, d_e[n - 1])
    min_gap, headway, ttc_ref = p["min_gap_m"], p["time_headway_s"], p["ttc_ref_s"]
    lookahead = p["speed_lookahead_m"]
    min_ratio = math.inf
    leader_cap = math.inf
    guard_rows = np.zeros(m, dtype=np.int64)
    for j in range(m):
        guard_rows[j] = rear_guard_row(
            p, agents[j], fv[sample, j], sample, d0_m, d_e[n - 1], lane_change, yield_max_speed_mps
        )
    for k in range(n):
        need_front = required_gap_m(v_e[k], headway, min_gap)
        row = sample + 1 + k
        for j in range(m):
            d_j, corridor = agents[j]["d_m"], agents[j]["corridor_m"]
            active_from = agents[j]["active_from_sample"]
            if not (d_j + corridor > low and d_j - corridor < high) or row < active_from:
                continue  # outside the swept corridor, or not there yet
            follower = fs[sample, j] < s0_m and sample >= active_from
            if follower and row >= guard_rows[j]:
                continue  # responsible for its gap
            ds = fs[row, j] - s_e[k]
            dd = abs(d_j - d_e[k])
            gap = abs(ds) - agents[j]["half_length_sum_m"]
            overlap = gap < 0.0 and dd < agents[j]["half_width_sum_m"]
            if follower:  # under the rear guard
                if overlap and lane_change:
                    return 0.0, math.inf, True  # a lane change it would run into
                r = guarded_follower_ratio(p, gap, fv[row, j], overlap, ds)
                if r < min_ratio:
                    min_ratio = r
                continue
            if overlap:
                return 0.0, math.inf, True
            if dd < corridor and ds > 0.0:
                closing = max(v_e[k] - fv[row, j], MIN_CLOSING_SPEED_MPS)
                r = min(gap / need_front, gap / (closing * ttc_ref))
                if r < min_ratio:
                    min_ratio = r
                if k == n - 1 and gap < lookahead:
                    leader_cap = min(leader_cap, leader_speed_cap_mps(p, fv[row, j], gap))
    if lane_change:
        for j in range(m):
            d_j, corridor = agents[j]["d_m"], agents[j]["corridor_m"]
            if not (d_j + corridor > low and d_j - corridor < high):
                continue
            start_s = fs[sample, j]
            if (
                sample < agents[j]["active_from_sample"]
                or not start_s < s0_m
                or abs(d_j - d0_m) < corridor
                or abs(d_j - d_e[n - 1]) >= corridor
                or fv[sample, j] <= yield_max_speed_mps
            ):
                continue
            g = s0_m - start_s - agents[j]["half_length_sum_m"]
            v_f = fv[sample, j]
            r = g / required_gap_m(v_f, p["rear_headway_s"], min_gap) if g > 0.0 else 0.0
            closing_rear = max(v_f - v0_mps, 0.0)
            if closing_rear > 0.0:
                room = max(g - min_gap, MIN_ROOM_M)
                needed = closing_rear * closing_rear / (2.0 * room)
                r = min(r, p["cut_in_decel_mps2"] / max(needed, MIN_NEEDED_DECEL_MPS2))
            if r < min_ratio:
                min_ratio = r
    return min_ratio, leader_cap, False


@jitable
def lane_change_gaps_ok(
    tables,
    fs,
    fv,
    sample: int,
    s0_m: float,
    v0_mps: float,
    target_d_m: float,
    yield_max_speed_mps: float,
) -> bool:
    """Whether a lane change toward ``target_d_m`` begun at forecast row ``sample`` takes a gap
    the gap model accepts (:mod:`.gap_acceptance`, the same rule as the safety gate).

    A zipper merge in the forecast's future (``yield_max_speed_mps`` not
    :data:`.gap_acceptance.NO_YIELDING`): followers no faster than that let the ego in, and
    the leader side is left to the step's own overlap test and safety level (the vehicles
    ahead of a yielding follower drive on, the ego merges behind whichever is ahead then,
    so the forecast's spacing of the queue at this node does not decide it).
    """
    p = tables.params[0]
    gaps = target_lane_gaps(
        s0_m,
        v0_mps,
        target_d_m,
        fs[sample],
        fv[sample],
        tables.agents,
        sample,
        p["gap_follower_reaction_s"],
        p["gap_follower_decel_mps2"],
        p["gap_ego_reaction_s"],
        p["gap_ego_decel_mps2"],
        p["gap_time_gap_s"],
        p["gap_min_gap_m"],
        yield_max_speed_mps,
    )
    if yield_max_speed_mps != NO_YIELDING:
        return gaps[4] >= gaps[5]
    return gaps_acceptable(gaps[1], gaps[2], gaps[4], gaps[5])


@jitable
def zipper_merge(tables, lane: int, target: int, s0_m: float) -> bool:
    """Whether a lane change from ``lane`` into ``target`` begun at ``s0_m`` is a zipper merge:
    out of a lane that ends within ``gap.zipper_distance_m`` ahead into one that goes on
    beyond that end, with the gap model in the search (``gap.in_search``). There the slow
    vehicles of the target lane let a merging vehicle in (drivers do; the own world's and
    SUMO's do), and the ego may start it from any speed."""
    p = tables.params[0]
    if (
        not p["gap_in_search"]
        or p["gap_zipper_distance_m"] <= 0.0
        or not 0 <= target < p["lane_count"]
    ):
        return False
    end_m = tables.lanes[lane]["end_s_m"]
    return (
        math.isfinite(end_m)
        and end_m - s0_m <= p["gap_zipper_distance_m"]
        and tables.lanes[target]["end_s_m"] > end_m
    )


@jitable
def zipper_yield_speed_mps(tables, lane: int, target: int, s0_m: float, sample: int) -> float:
    """Speed up to which followers in ``target`` let the ego in, for a lane change at forecast
    row ``sample``: ``gap.zipper_max_speed_mps`` in the forecast's future of a zipper merge,
    :data:`.gap_acceptance.NO_YIELDING` otherwise (the present is observed, not assumed)."""
    if sample > 0 and zipper_merge(tables, lane, target, s0_m):
        return tables.params[0]["gap_zipper_max_speed_mps"]
    return NO_YIELDING


# --- the whole step ----------------------------------------------------------------------------


@jitable
def score_step(
    tables,
    fs,
    fv,
    s0_m: float,
    v0_mps: float,
    s_end: float,
    v_end: float,
    end_lane: int,
    end_sample: int,
    target: int,
    limit_mps: float,
    used: int,
    mission_done: bool,
    gap_ratio: float,
    leader_cap_mps: float,
    comfort: float,
) -> tuple:
    """The six COR-MP resource levels of the reached state and its value v (a step that did not
    fail)."""
    p = tables.params[0]
    duration_s = used * p["dt_s"]
    mean_speed = (s_end - s0_m) / duration_s  # exact mean of the closed-form motion
    mean_accel = (v_end - v0_mps) / duration_s
    q_safety = safety_level(gap_ratio)
    q_speed = speed_level(
        mean_speed,
        sustainable_speed_mps(limit_mps, leader_cap_mps),
        limit_mps,
        p["overspeed_tolerance"],
    )
    if mission_done:
        q_objective = 1.0
    else:
        q_objective = objective_of_state(tables, fs, fv, s_end, end_lane, v_end, end_sample)
    q_apriori = apriori_lane_level(target, preferred_lane(tables, s_end), p["lane_count"])
    power = specific_traction_power_w_per_kg(
        mean_speed, mean_accel, p["rolling_accel_mps2"], p["aero_per_m"]
    )
    q_energy = energy_level(power, p["energy_reference_w_per_kg"])
    levels = (q_safety, q_speed, q_objective, comfort, q_apriori, q_energy)
    weights = (
        p["w_safety"],
        p["w_speed"],
        p["w_objective"],
        p["w_comfort"],
        p["w_apriori_lane"],
        p["w_energy"],
    )
    references = (
        p["r_safety"],
        p["r_speed"],
        p["r_objective"],
        p["r_comfort"],
        p["r_apriori_lane"],
        p["r_energy"],
    )
    return utility_sum(levels, weights, references, p["loss_aversion"]), levels


@jitable
def simulate_step(
    tables,
    fs,
    fv,
    s0_m: float,
    d0_m: float,
    v0_mps: float,
    lane: int,
    sample: int,
    origin_row: int,
    maneuver: int,
    samples: int,
) -> tuple:
    """Simulate ``maneuver`` from (s0, d0, v0) in ``lane`` at forecast row ``sample`` for
    ``samples`` samples and score the reached state.

    ``origin_row`` selects the comfort row: ``lane_count`` for the root (its d is the
    ego's), the lane otherwise. Returns (code, s, d, v, a, lane, sample of the reached
    state, v, levels); a failure has v = 0 and all levels 0. After MISSION_DONE the step
    ends at the sample the mission is done.
    """
    p = tables.params[0]
    command = tables.commands[lane, maneuver]
    target = command["target"]
    accel = command["accel_mps2"]
    bound = command["bound_mps"]
    long_kind = LONG_COMMAND
    if command["lane_change"]:  # toward the speed of the lane it enters
        bound = merge_speed_mps(
            tables, fs, fv, clamped_lane(target, p["lane_count"]), s0_m, sample
        )
        if v0_mps > bound:
            accel, long_kind = -p["decel_mps2"], LONG_MERGE_BRAKE
        else:
            accel = p["lane_change_accel_mps2"]
    d_target = command["target_d_m"]
    dt, lane_change_s = p["dt_s"], p["lane_change_s"]
    s_e = np.empty(samples)
    v_e = np.empty(samples)
    d_e = np.empty(samples)
    for k in range(samples):
        t = dt * (k + 1.0)
        s_e[k], v_e[k], _ = bounded_motion_at(s0_m, v0_mps, accel, bound, t)
        d_e[k] = lateral_offset_m(d0_m, d_target, lane_change_s, t, p["lane_change_profile"])
    code, index = road_outcome(p, command, s_e, samples)
    used = index + 1 if code == STEP_MISSION_DONE else samples
    last = used - 1
    a_end = bounded_motion_at(s0_m, v0_mps, accel, bound, dt * (last + 1.0))[2]
    yielding_mps = NO_YIELDING
    if command["lane_change"]:
        yielding_mps = zipper_yield_speed_mps(tables, lane, target, s0_m, sample)
    if (
        command["lane_change"]
        and p["gap_in_search"]
        and not lane_change_gaps_ok(tables, fs, fv, sample, s0_m, v0_mps, d_target, yielding_mps)
    ):  # a gap the new follower cannot brake for, or the ego for its new leader: a collision
        gap_ratio, leader_cap, collided = 0.0, math.inf, True
    else:
        gap_ratio, leader_cap, collided = interaction(
            tables,
            fs,
            fv,
            sample,
            used,
            s_e,
            v_e,
            d_e,
            s0_m,
            d0_m,
            v0_mps,
            command["lane_change"],
            yielding_mps,
        )
    s_end, v_end = s_e[last], v_e[last]
    lateral_used = 1
    if code == STEP_MISSION_DONE:
        if abs(d_e[last] - d0_m) < MISSION_LATERAL_TOLERANCE_M:
            lateral_used = 0
            target = lane
        end_lane = p["mission_lane"] if p["mission_lane"] != 0 else target
        end_d, end_sample = d_e[last], sample + used
    else:
        end_lane, end_d, end_sample = target, d_target, sample + samples
    if collided:
        code = STEP_COLLISION
    if is_failure(code):
        return (
            code,
            s_end,
            end_d,
            v_end,
            a_end,
            end_lane,
            end_sample,
            0.0,
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        )
    limit = command["limit_mps"]
    if target != command["target"]:  # the mission was done before the lane change began
        limit = tables.lanes[clamped_lane(target, p["lane_count"])]["limit_mps"]
    if v_end == v0_mps:
        long_kind = LONG_NONE
    comfort = tables.comfort[origin_row, maneuver, long_kind, lateral_used]
    value, levels = score_step(
        tables,
        fs,
        fv,
        s0_m,
        v0_mps,
        s_end,
        v_end,
        end_lane,
        end_sample,
        target,
        limit,
        used,
        code == STEP_MISSION_DONE,
        gap_ratio,
        leader_cap,
        comfort,
    )
    return code, s_end, end_d, v_end, a_end, end_lane, end_sample, value, levels


# --- feasibility (the pruning rule, beyond the root) ------------------------------------------


@jitable
def feasible_mask(tables, s0_m: float, v0_mps: float, lane: int, samples: int) -> int:
    """Bit mask (bit m = Maneuver m) of the maneuvers physically and legally possible.

    Infeasible: a lane change into a lane that does not exist now or ``lane_end_buffer_m``
    beyond the end of the step, within ``no_lane_change_before_intersection_m`` of a stop
    line, or slower than ``min_lane_change_start_speed_mps`` (except a :func:`zipper_merge`, which
    may start from a standstill at the lane end); accelerating at the speed bound;
    decelerating or stopping when standing; a keep-lane maneuver that ends closer than
    ``lane_end_buffer_m`` to the end of the ego's lane (except the left-turn lane of a
    TURN_LEFT mission, which "ends" at the stop line where the mission is done). So, in
    an ending lane, stopping before its end remains feasible when nothing else is. The
    root's extra rules (a lane change in progress) are ``StepModel.feasible_maneuvers``'.
    """
    p = tables.params[0]
    if not 0 <= lane < p["lane_count"]:
        return 0
    duration = samples * p["dt_s"]
    half = p["ego_half_length_m"]
    standing = v0_mps < STANDSTILL_MPS
    turn_lane = p["turn_left_mission"] and p["mission_lane"] == lane
    buffer_m = p["lane_end_buffer_m"]
    lane_end = tables.lanes[lane]["end_s_m"]
    to_stop_line = p["stop_line_s_m"] - s0_m
    no_change_zone = p["has_intersection"] and (
        -half <= to_stop_line <= p["no_change_before_stop_m"]
    )
    mask = 0
    for m in range(tables.commands.shape[1]):
        if standing and (m == Maneuver.KEEP_LANE_DECELERATE or m == Maneuver.STOP):
            continue
        command = tables.commands[lane, m]
        bound = command["bound_mps"]
        if m == Maneuver.KEEP_LANE_ACCELERATE and v0_mps >= bound - ACCELERATE_MIN_MARGIN_MPS:
            continue
        front_end = (
            bounded_motion_at(s0_m, v0_mps, command["accel_mps2"], bound, duration)[0] + half
        )
        if command["lane_change"]:
            start, end = command["target_start_s_m"], command["target_end_s_m"]
            if (
                not no_change_zone
                and (
                    v0_mps >= p["min_change_start_speed_mps"]
                    or zipper_merge(tables, lane, command["target"], s0_m)
                )
                and start <= s0_m <= end
                and start <= front_end + buffer_m <= end
            ):
                mask |= 1 << m
        elif turn_lane or front_end <= lane_end - buffer_m:
            mask |= 1 << m
    return mask
