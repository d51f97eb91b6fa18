"""COR-MP: the Conservation-of-Resources profit model, v in [0, 1].

Six resources, each a level q_i in [0, 1] (1 = fully preserved). Conservation of
Resources theory says a loss weighs more than an equal gain, so each level passes through
a loss-averse utility with reference level qbar_i and slope lambda below it:

    u_i(q) = q                          if q >= qbar_i
    u_i(q) = qbar_i - lambda (qbar_i - q)  otherwise (may be negative)

    v = clip(sum_i w_i u_i(q_i), 0, 1),  sum_i w_i = 1

The equations, units and the reasons for each constant are in docs/profit_model.md.
Every resource is a small pure function of plain numbers, so that it can be checked by
hand; those the search scores steps with are shared math (:func:`jitable`): the numba
backend compiles the same functions.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields

from cormcts_ros.planner.backends.shared import jitable
from cormcts_ros.planner.config import ProfitConfig

GRAVITY_MPS2 = 9.81  # [m/s^2]
PASS_MIN_SPEED_DIFF_MPS = 0.1  # [m/s] a smaller speed advantage never passes the blocker
MOVING_MPS = 0.1  # [m/s] a slower blocker counts as standing: waiting for it never clears it


@dataclass(frozen=True, slots=True)
class ResourceLevels:
    """The six resource levels q_i of one state, each in [0, 1]."""

    safety: float
    speed: float
    objective: float
    comfort: float
    apriori_lane: float
    energy: float

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


RESOURCE_NAMES: tuple[str, ...] = tuple(f.name for f in fields(ResourceLevels))


@jitable
def clip01(x: float) -> float:
    """x clipped to [0, 1] (NaN stays NaN)."""
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@jitable
def loss_averse_utility(level: float, reference: float, loss_aversion: float) -> float:
    """u(q): identity above the reference, slope ``loss_aversion`` below it.

    Below the reference u may be negative (down to qbar (1 - lambda)): a lost resource
    drags the whole state down instead of merely contributing nothing, so driving at
    20 km/h is still worth more than standing. The sum v is clipped to [0, 1].
    """
    if level >= reference:
        return level
    return reference - loss_aversion * (reference - level)


@jitable
def utility_sum(levels: tuple, weights: tuple, references: tuple, loss_aversion: float) -> float:
    """v = clip(sum_i w_i u_i(q_i), 0, 1) over six-tuples in ResourceLevels order."""
    value = weights[0] * loss_averse_utility(levels[0], references[0], loss_aversion)
    for k in range(1, 6):
        value = value + weights[k] * loss_averse_utility(levels[k], references[k], loss_aversion)
    return clip01(value)


def profit_value(levels: ResourceLevels, config: ProfitConfig) -> float:
    """v of ``levels`` under ``config`` (:func:`utility_sum`)."""
    return utility_sum(
        astuple(levels), astuple(config.weights), astuple(config.references), config.loss_aversion
    )


def weighted_utilities(levels: ResourceLevels, config: ProfitConfig) -> dict[str, float]:
    """w_i u_i(q_i) per resource (their sum is v); used to explain a decision."""
    w, ref, lam = config.weights, config.references, config.loss_aversion
    return {
        name: getattr(w, name)
        * loss_averse_utility(getattr(levels, name), getattr(ref, name), lam)
        for name in RESOURCE_NAMES
    }


# --- the six resources -----------------------------------------------------------------


@jitable
def required_gap_m(follower_speed_mps: float, time_headway_s: float, min_gap_m: float) -> float:
    """Bumper-to-bumper gap a follower at this speed (>= 0) needs: s_min + v * T."""
    return min_gap_m + follower_speed_mps * time_headway_s


@jitable
def safety_level(gap_ratio: float) -> float:
    """q_safety = clip(min over pairs and samples of gap / required gap, 0, 1).

    ``gap_ratio`` is that minimum (inf when nobody is near); 0 means touching or worse.
    """
    if math.isnan(gap_ratio):
        return 0.0
    return clip01(gap_ratio)


@jitable
def pass_or_yield_distance_m(
    ahead_m: float,
    behind_m: float,
    ego_speed_mps: float,
    other_speed_mps: float,
    brake_mps2: float,
) -> float:
    """Distance the ego travels to clear a vehicle that blocks a lane change it still owes.

    ``ahead_m`` is how far the ego must gain to be clear ahead of it, ``behind_m`` how
    far it must drop back to be clear behind it (<= 0: already clear). Passing takes
    ahead / dv at the current speed difference; yielding brakes at ``brake_mps2``. The
    cheaper of the two is returned (inf when neither is possible).
    """
    if ahead_m <= 0.0 or behind_m <= 0.0:
        return 0.0
    dv = ego_speed_mps - other_speed_mps
    pass_m = ego_speed_mps * ahead_m / dv if dv > PASS_MIN_SPEED_DIFF_MPS else math.inf
    # yield: 0.5 b t^2 - dv t = behind  ->  t = (dv + sqrt(dv^2 + 2 b behind)) / b
    t_yield = (dv + math.sqrt(dv * dv + 2.0 * brake_mps2 * behind_m)) / brake_mps2
    t_stop = ego_speed_mps / brake_mps2
    if t_yield > t_stop:  # the ego would have to stop before the other has moved clear
        yield_m = 0.5 * ego_speed_mps * t_stop if other_speed_mps > MOVING_MPS else math.inf
    else:
        yield_m = ego_speed_mps * t_yield - 0.5 * brake_mps2 * t_yield * t_yield
    return yield_m if yield_m < pass_m else pass_m


@jitable
def sustainable_speed_mps(limit_mps: float, leader_speed_mps: float) -> float:
    """Speed the ego's lane lets it keep: a slower leader within lookahead caps it (inf: none)."""
    leader = 0.0 if 0.0 > leader_speed_mps else leader_speed_mps
    return leader if leader < limit_mps else limit_mps


@jitable
def leader_sustained_speed_mps(
    leader_speed_mps: float, free_gap_m: float, closing_time_s: float
) -> float:
    """Speed a slower leader lets the ego keep: its own speed plus the free gap closed over
    ``closing_time_s``.

    ``free_gap_m`` is the gap beyond what the ego needs behind the leader
    (:func:`required_gap_m` at the leader's speed). A queue 140 m ahead leaves 14 m/s to
    drive up to it over 10 s, while a leader already at the needed gap caps the ego at its
    own speed. ``closing_time_s`` <= 0: the leader's speed, however far ahead it is.
    """
    leader = 0.0 if 0.0 > leader_speed_mps else leader_speed_mps
    if closing_time_s <= 0.0 or free_gap_m <= 0.0:
        return leader
    return leader + free_gap_m / closing_time_s


@jitable
def speed_level(
    mean_speed_mps: float, sustainable_mps: float, limit_mps: float, overspeed_tolerance: float
) -> float:
    """q_speed = progress toward the limit: min(mean speed, sustainable speed) / limit.

    Speed above what the lane sustains is no progress (it ends in braking behind the
    leader), so closing in on a slow leader gains nothing, while a free lane does.
    Above limit * (1 + tolerance) the level falls linearly, reaching 0 at twice the limit.
    """
    ratio = (0.0 if 0.0 > mean_speed_mps else mean_speed_mps) / limit_mps
    if ratio > 1.0 + overspeed_tolerance:
        return clip01(1.0 - (ratio - 1.0 - overspeed_tolerance))
    level = ratio
    cap = (0.0 if 0.0 > sustainable_mps else sustainable_mps) / limit_mps
    if cap < level:
        level = cap
    if 1.0 < level:
        level = 1.0
    return level


def comfort_level(
    peak_long_accel_mps2: float, peak_lat_accel_mps2: float, config: ProfitConfig
) -> float:
    """q_comfort = 1 - clip(hypot(|a_long| / a_long_ref, a_lat / a_lat_ref), 0, 1).

    Tabulated per plan (``step_tables.comfort_table``): the few peaks a step can have
    are known in advance, and ``math.hypot`` stays CPython's in both backends.
    """
    x = abs(peak_long_accel_mps2) / config.comfort_long_accel_ref_mps2
    y = abs(peak_lat_accel_mps2) / config.comfort_lat_accel_ref_mps2
    return 1.0 - clip01(math.hypot(x, y))


@jitable
def lane_change_distance_m(
    lane_changes: int,
    speed_mps: float,
    lane_change_duration_s: float,
    min_speed_mps: float,
    buffer_m: float,
) -> float:
    """Distance needed for ``lane_changes`` lane changes: n (max(v, v_min) T_lc + buffer)."""
    per_change = (
        speed_mps if not min_speed_mps > speed_mps else min_speed_mps
    ) * lane_change_duration_s + buffer_m
    return abs(lane_changes) * per_change


@jitable
def objective_level(available_m: float, needed_m: float, margin_m: float) -> float:
    """q_objective = clip((available - needed) / margin, 0, 1); 1 when nothing is needed."""
    if needed_m <= 0.0:
        return 1.0
    if not math.isfinite(available_m):
        return 1.0
    return clip01((available_m - needed_m) / margin_m)


@jitable
def apriori_lane_level(lane: int, preferred_lane: int, lane_count: int) -> float:
    """q_apriori = 1 - |lane - preferred| / max(1, lanes - 1)."""
    return clip01(1.0 - abs(lane - preferred_lane) / max(1, lane_count - 1))


@jitable
def specific_traction_power_w_per_kg(
    speed_mps: float, accel_mps2: float, rolling_accel_mps2: float, aero_per_m: float
) -> float:
    """Traction power per vehicle mass: v (a + c_rr g + k_aero v^2), only when positive.

    ``rolling_accel_mps2`` is c_rr g, ``aero_per_m`` is 0.5 rho Cd A / m.
    """
    v = 0.0 if 0.0 > speed_mps else speed_mps
    power = v * (accel_mps2 + rolling_accel_mps2 + aero_per_m * v * v)
    return power if power > 0.0 else 0.0


@jitable
def energy_level(mean_power_w_per_kg: float, reference_power_w_per_kg: float) -> float:
    """q_energy = 1 - clip(mean specific traction power / reference power, 0, 1)."""
    return 1.0 - clip01(mean_power_w_per_kg / reference_power_w_per_kg)
