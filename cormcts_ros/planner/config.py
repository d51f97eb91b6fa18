"""Typed, frozen, validated configuration of the planner core.

Every tunable number of the planner lives here, with its unit and the reason for its
default. Each dataclass validates itself in ``__post_init__`` and raises
:class:`ConfigError` naming the offending field, so a bad YAML file or ROS parameter is
reported at the boundary, never deep inside the search.

``config_from_dict`` builds any of these from nested plain dictionaries (YAML, ROS
parameters) and rejects unknown keys and wrong types by name.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, Mapping, TypeVar


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


def _require(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"{key}: {message}")


def _positive(value: float, key: str) -> None:
    _require(
        math.isfinite(value) and value > 0.0, key, f"must be a finite number > 0, got {value!r}"
    )


def _non_negative(value: float, key: str) -> None:
    _require(
        math.isfinite(value) and value >= 0.0, key, f"must be a finite number >= 0, got {value!r}"
    )


def _unit_interval(value: float, key: str) -> None:
    _require(
        math.isfinite(value) and 0.0 <= value <= 1.0, key, f"must be in [0, 1], got {value!r}"
    )


@dataclass(frozen=True)
class VehicleConfig:
    """Footprint of the ego vehicle."""

    length_m: float = 4.5  # [m] a compact car
    width_m: float = 1.8  # [m]

    def __post_init__(self) -> None:
        _positive(self.length_m, "vehicle.length_m")
        _positive(self.width_m, "vehicle.width_m")


# the executor's lateral profile of a lane change (maneuvers.lateral_progress; index = code)
LATERAL_PROFILES = ("cosine", "minimum_jerk")


@dataclass(frozen=True)
class ManeuverConfig:
    """Kinematics of the six maneuvers (see docs/planner.md, "Maneuvers")."""

    # [s] one tree level = one maneuver (= the COR-MP horizon, so level 1 sees what COR-MP sees)
    step_duration_s: float = 5.0
    lane_change_duration_s: float = 3.0  # [s] lateral move from lane centre to lane centre
    # shape of that move, as the executor drives it: "cosine" (1 - cos(pi t/T)) / 2 or
    # "minimum_jerk" 10 u^3 - 15 u^4 + 6 u^5, u = t/T (maneuvers.lateral_progress)
    lane_change_profile: str = "cosine"
    sample_dt_s: float = 0.25  # [s] time step at which trajectories are checked
    accel_mps2: float = 1.0  # [m/s^2] KEEP_LANE_ACCELERATE, until the speed limit
    decel_mps2: float = 1.5  # [m/s^2] KEEP_LANE_DECELERATE, until standstill
    stop_decel_mps2: float = 3.0  # [m/s^2] STOP: firm braking to standstill
    # [m/s^2] speed adaptation during a lane change (overtaking)
    lane_change_accel_mps2: float = 1.0
    baseline_horizon_s: float = 5.0  # [s] the fixed horizon of the COR-MP baseline (paper)

    def __post_init__(self) -> None:
        for name in (
            "step_duration_s",
            "lane_change_duration_s",
            "sample_dt_s",
            "accel_mps2",
            "decel_mps2",
            "stop_decel_mps2",
            "baseline_horizon_s",
        ):
            _positive(getattr(self, name), f"maneuver.{name}")
        _non_negative(self.lane_change_accel_mps2, "maneuver.lane_change_accel_mps2")
        _require(
            self.lane_change_profile in LATERAL_PROFILES,
            "maneuver.lane_change_profile",
            f"must be one of {LATERAL_PROFILES}, got {self.lane_change_profile!r}",
        )
        _require(
            self.lane_change_duration_s <= self.step_duration_s,
            "maneuver.lane_change_duration_s",
            "must not exceed step_duration_s (a lane change completes within one step)",
        )
        _require(
            self.lane_change_duration_s <= self.baseline_horizon_s,
            "maneuver.lane_change_duration_s",
            "must not exceed baseline_horizon_s",
        )
        steps = self.step_duration_s / self.sample_dt_s
        _require(
            abs(steps - round(steps)) < 1e-6,
            "maneuver.sample_dt_s",
            "must divide step_duration_s into a whole number of samples",
        )
        _require(
            round(steps) <= 200, "maneuver.sample_dt_s", "gives more than 200 samples per step"
        )

    @property
    def samples_per_step(self) -> int:
        """Number of trajectory samples in one maneuver step."""
        return int(round(self.step_duration_s / self.sample_dt_s))


PREDICTION_MODELS = ("constant_velocity", "idm")


@dataclass(frozen=True)
class PredictionConfig:
    """How the other agents are predicted, and which of them are considered."""

    model: str = "idm"  # "constant_velocity" (in lane) or "idm" (car-following in lane)
    max_agents: int = 32  # the nearest agents (by |s - s_ego|) within range are kept
    range_ahead_m: float = 250.0  # [m] agents farther ahead are ignored
    range_behind_m: float = 100.0  # [m] agents farther behind are ignored
    idm_time_headway_s: float = 1.5  # [s] IDM T
    idm_min_gap_m: float = 2.0  # [m] IDM s0
    idm_max_accel_mps2: float = 1.0  # [m/s^2] IDM a
    idm_comfort_decel_mps2: float = 2.0  # [m/s^2] IDM b
    idm_delta: float = 4.0  # [-] IDM acceleration exponent
    idm_desired_speed_factor: float = 1.0  # [-] desired speed = factor x current speed
    # [m/s] an agent next to the ego's lane moving toward it at least this fast (lateral speed,
    # or speed x sin(heading) where no lateral speed is measured) and due to touch it within
    # cut_in_horizon_s is predicted in the ego's lane too (prediction.cutting_in; 0 = off,
    # the paper's reading: agents keep their lane). Lane-position noise has no such speed.
    cut_in_lateral_speed_mps: float = 0.0
    cut_in_horizon_s: float = 2.0  # [s] how soon the agent's box must reach the ego's lane
    # [s] the cut-in must be seen this long without a break (one cycle's noise is not a cut-in)
    cut_in_persistence_s: float = 0.3
    # vehicles in a lane that ends (acceleration lanes, lane drops) are predicted to merge into
    # the neighbouring lane before its end, when the gap model (gap.*) accepts their gap, or at
    # the end at the latest (prediction.predict_merges; off: they keep their lane, the paper's)
    merge_from_ending_lanes: bool = False

    def __post_init__(self) -> None:
        _require(
            self.model in PREDICTION_MODELS,
            "prediction.model",
            f"must be one of {PREDICTION_MODELS}, got {self.model!r}",
        )
        _require(
            isinstance(self.max_agents, int) and 0 <= self.max_agents <= 10_000,
            "prediction.max_agents",
            f"must be an integer in [0, 10000], got {self.max_agents!r}",
        )
        for name in (
            "range_ahead_m",
            "range_behind_m",
            "idm_time_headway_s",
            "idm_max_accel_mps2",
            "idm_comfort_decel_mps2",
            "idm_delta",
            "idm_desired_speed_factor",
        ):
            _positive(getattr(self, name), f"prediction.{name}")
        _non_negative(self.idm_min_gap_m, "prediction.idm_min_gap_m")
        for name in ("cut_in_lateral_speed_mps", "cut_in_horizon_s", "cut_in_persistence_s"):
            _non_negative(getattr(self, name), f"prediction.{name}")
        _require(
            isinstance(self.merge_from_ending_lanes, bool),
            "prediction.merge_from_ending_lanes",
            "must be a boolean",
        )


@dataclass(frozen=True)
class ResourceWeights:
    """Weights w_i of the six COR-MP resources; they must sum to 1 so that v is in [0, 1]."""

    safety: float = 0.30
    speed: float = 0.32
    objective: float = 0.20
    comfort: float = 0.08
    apriori_lane: float = 0.05
    energy: float = 0.05

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _unit_interval(getattr(self, f.name), f"profit.weights.{f.name}")
        total = sum(getattr(self, f.name) for f in dataclasses.fields(self))
        _require(abs(total - 1.0) < 1e-6, "profit.weights", f"must sum to 1, got {total:.6f}")


@dataclass(frozen=True)
class ResourceReferences:
    """Reference levels qbar_i: below them a resource counts as lost (loss-averse slope)."""

    safety: float = 1.0
    speed: float = 0.8
    objective: float = 1.0
    comfort: float = 0.4
    apriori_lane: float = 0.0
    energy: float = 0.5

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _unit_interval(getattr(self, f.name), f"profit.references.{f.name}")


@dataclass(frozen=True)
class ProfitConfig:
    """The COR-MP profit model (docs/profit_model.md)."""

    weights: ResourceWeights = field(default_factory=ResourceWeights)
    references: ResourceReferences = field(default_factory=ResourceReferences)
    loss_aversion: float = 2.25  # [-] lambda: a loss weighs this much more than a gain
    # safety
    safety_min_gap_m: float = 2.0  # [m] bumper-to-bumper gap always required
    safety_time_headway_s: float = 1.0  # [s] gap per speed required to a leader
    rear_time_headway_s: float = 0.5  # [s] gap per speed a follower needs after a lane change
    cut_in_safe_decel_mps2: float = 2.0  # [m/s^2] braking a cut-in may ask of the new follower
    safety_ttc_ref_s: float = 4.0  # [s] time-to-collision at and above which closing in is safe
    lateral_margin_m: float = 0.3  # [m] added to half widths to decide "same corridor"
    # speed / efficiency
    speed_lookahead_m: float = 150.0  # [m] a slower leader this close caps the sustainable speed
    overspeed_tolerance: float = 0.05  # [-] fraction above the limit before the resource drops
    # [s] a slower leader's free gap (beyond the gap the ego needs behind it) counts as
    # progress closed over this time: a queue far ahead does not make driving up to it
    # worthless (0: the leader's speed is the cap, however far ahead; the paper profile)
    speed_closing_time_s: float = 0.0
    # comfort
    comfort_long_accel_ref_mps2: float = 3.0  # [m/s^2] |a_long| at which comfort is gone
    comfort_lat_accel_ref_mps2: float = 4.0  # [m/s^2] peak a_lat at which comfort is gone
    # objective
    objective_margin_m: float = 20.0  # [m] spare distance over the need for a full resource
    objective_buffer_m: float = 10.0  # [m] added to each lane change's distance
    objective_min_speed_mps: float = 3.0  # [m/s] speed floor when estimating lane-change distance
    # add the distance to pass / yield to a blocking vehicle
    objective_counts_blockers: bool = True
    # a-priori lane
    apriori_lookahead_m: float = 600.0  # [m] within this of a mission point, its lane is preferred
    # energy
    energy_roll_coeff: float = 0.012  # [-] rolling resistance coefficient
    energy_aero_per_mass: float = 2.6e-4  # [1/m] 0.5 rho Cd A / m for a compact car
    # [W/kg] specific traction power that empties the resource
    energy_ref_power_w_per_kg: float = 20.0

    def __post_init__(self) -> None:
        _require(
            math.isfinite(self.loss_aversion) and self.loss_aversion >= 1.0,
            "profit.loss_aversion",
            f"must be >= 1 (losses weigh at least as much as gains), got {self.loss_aversion!r}",
        )
        for name in (
            "safety_time_headway_s",
            "safety_ttc_ref_s",
            "cut_in_safe_decel_mps2",
            "speed_lookahead_m",
            "comfort_long_accel_ref_mps2",
            "comfort_lat_accel_ref_mps2",
            "objective_margin_m",
            "objective_min_speed_mps",
            "apriori_lookahead_m",
            "energy_ref_power_w_per_kg",
        ):
            _positive(getattr(self, name), f"profit.{name}")
        _require(
            isinstance(self.objective_counts_blockers, bool),
            "profit.objective_counts_blockers",
            "must be a boolean",
        )
        for name in (
            "safety_min_gap_m",
            "rear_time_headway_s",
            "lateral_margin_m",
            "overspeed_tolerance",
            "speed_closing_time_s",
            "objective_buffer_m",
            "energy_roll_coeff",
            "energy_aero_per_mass",
        ):
            _non_negative(getattr(self, name), f"profit.{name}")


DECISION_RULES = ("max_accumulated", "max_mean")
BACKENDS = ("auto", "numba", "python")  # who runs the search's math (cormcts_ros.planner.backends)
BACKUP_RULES = ("paper", "horizon_return", "max_return", "mixed_return")


@dataclass(frozen=True)
class SearchConfig:
    """The COR-MCTS tree search (paper, section Method)."""

    node_budget: int = 50  # [-] nodes in the tree, root included (paper: 50)
    time_budget_s: float = 1.0  # [s] wall-clock deadline per plan (paper: 1 s)
    exploration_c: float = math.sqrt(2.0)  # [-] UCB constant c (paper: sqrt 2)
    discount: float = 0.9  # [-] gamma in U <- U + gamma^t v (paper: 0.9)
    keep_lane_bias: float = 2.0  # [-] sampling weight of keep-lane actions after a lane change
    decision_rule: str = "max_accumulated"  # paper eq. 3: argmax U; or "max_mean": argmax U/m
    pruning: bool = True  # drop infeasible actions; do not expand unsafe / terminal states
    # "paper" (eq. 2), "horizon_return", "max_return", "mixed_return": docs/planner.md
    backup: str = "horizon_return"
    normalize_ucb: bool = True  # min-max normalise U/m over siblings before adding the UCB bonus
    # [-] "mixed_return": U/m = (1 - w) mean path return + w best path return
    mixed_max_weight: float = 0.5
    max_depth: int = 12  # [-] tree levels below the root (bounds the prediction horizon)
    seed: int = 0  # seed of the expansion RNG; same seed and input give the same decision
    # "numba" (compiled), "python" (no numba needed, slow) or "auto": numba when available
    backend: str = "auto"

    def __post_init__(self) -> None:
        _require(
            isinstance(self.node_budget, int) and 2 <= self.node_budget <= 1_000_000,
            "search.node_budget",
            f"must be an integer in [2, 1000000], got {self.node_budget!r}",
        )
        _require(
            math.isfinite(self.time_budget_s) and 0.0 < self.time_budget_s <= 1.0,
            "search.time_budget_s",
            f"must be in (0, 1] s, got {self.time_budget_s!r}",
        )
        _non_negative(self.exploration_c, "search.exploration_c")
        _require(
            math.isfinite(self.discount) and 0.0 < self.discount <= 1.0,
            "search.discount",
            f"must be in (0, 1], got {self.discount!r}",
        )
        _positive(self.keep_lane_bias, "search.keep_lane_bias")
        _require(
            self.decision_rule in DECISION_RULES,
            "search.decision_rule",
            f"must be one of {DECISION_RULES}, got {self.decision_rule!r}",
        )
        _require(isinstance(self.pruning, bool), "search.pruning", "must be a boolean")
        _require(isinstance(self.normalize_ucb, bool), "search.normalize_ucb", "must be a boolean")
        _require(
            self.backup in BACKUP_RULES,
            "search.backup",
            f"must be one of {BACKUP_RULES}, got {self.backup!r}",
        )
        _require(
            math.isfinite(self.mixed_max_weight) and 0.0 <= self.mixed_max_weight <= 1.0,
            "search.mixed_max_weight",
            f"must be in [0, 1], got {self.mixed_max_weight!r}",
        )
        _require(
            isinstance(self.max_depth, int) and 1 <= self.max_depth <= 100,
            "search.max_depth",
            f"must be an integer in [1, 100], got {self.max_depth!r}",
        )
        _require(
            isinstance(self.seed, int) and self.seed >= 0,
            "search.seed",
            f"must be an integer >= 0, got {self.seed!r}",
        )
        _require(
            self.backend in BACKENDS,
            "search.backend",
            f"must be one of {BACKENDS}, got {self.backend!r}",
        )


@dataclass(frozen=True)
class RulesConfig:
    """Behaviour rules the search must respect (feasibility), beyond physics."""

    lane_end_buffer_m: float = 5.0  # [m] keep-lane maneuvers end this far before a lane end
    # [m] no lane changes this close to a stop line
    no_lane_change_before_intersection_m: float = 30.0
    # [m/s] a lane change in progress is not braked below this unless it must be (a car
    # standing half-way does not finish its change)
    min_lane_change_speed_mps: float = 2.0
    # [m/s] no lane change starts slower than this (no sideways crawl; the vehicle profile:
    # 0, a lane change accelerates toward the speed of the lane it enters, so the ego pulls
    # out from behind a stalled vehicle or out of a queue from a standstill)
    min_lane_change_start_speed_mps: float = 2.0
    # [-] a lane change in progress is reversed only when continuing it is less safe than this
    # (0.25: the level below which the search does not expand a state; 0: only when all fail)
    abort_below_safety_level: float = 0.25

    def __post_init__(self) -> None:
        _non_negative(self.min_lane_change_speed_mps, "rules.min_lane_change_speed_mps")
        _non_negative(
            self.min_lane_change_start_speed_mps, "rules.min_lane_change_start_speed_mps"
        )
        _unit_interval(self.abort_below_safety_level, "rules.abort_below_safety_level")
        _non_negative(self.lane_end_buffer_m, "rules.lane_end_buffer_m")
        _non_negative(
            self.no_lane_change_before_intersection_m, "rules.no_lane_change_before_intersection_m"
        )


@dataclass(frozen=True)
class GapAcceptanceConfig:
    """The one lane-change gap model (:mod:`.gap_acceptance`): search and safety gate use it.

    A lane change is acceptable when, in the lane it enters, every vehicle behind (the new
    followers) can avoid the ego by braking at no more than ``follower_decel_mps2`` after
    noticing it within ``follower_reaction_s``, and the ego can settle behind every vehicle
    ahead (its new leaders) braking at ``ego_decel_mps2`` after ``ego_reaction_s``; both keep
    ``min_gap_m`` plus ``time_gap_s`` at the rear vehicle's speed. A faster vehicle
    approaching in the target lane is judged by the braking it would need, never assumed
    to keep its own gap. A vehicle alongside (negative gap) is never acceptable.
    """

    # the search treats a lane change into an unacceptable gap as a collision (every depth);
    # off in the paper's profile (its search has no such rule)
    in_search: bool = False
    # [s] the new follower keeps its speed this long before it brakes (a human driver)
    follower_reaction_s: float = 1.0
    # [m/s^2] the most braking a lane change may ask of the new follower (comfortable braking)
    follower_decel_mps2: float = 2.0
    # [s] the ego keeps its speed this long before it brakes (planning cycle + actuation)
    ego_reaction_s: float = 0.3
    # [m/s^2] the ego's braking toward its new leader
    ego_decel_mps2: float = 3.0
    # [s] time gap at the rear vehicle's speed kept on top of min_gap_m, ahead and behind
    time_gap_s: float = 0.8
    # [m] bumper-to-bumper gap kept in every case
    min_gap_m: float = 2.0
    # [m] zipper merging: within this distance before the end of the ego's lane, a lane change
    # the search simulates into the lane that goes on counts on the slow vehicles behind the
    # ego there to let it in (0 = off; the observed present, root and gate, never does)
    zipper_distance_m: float = 0.0
    # [m/s] only vehicles no faster than this let a merging vehicle in (queued, slow traffic)
    zipper_max_speed_mps: float = 10.0
    # [s] rear guard: from the start of the ego's lane change until this long after its end,
    # the new followers in the lane it enters are taken not to react to the ego (they follow
    # their own leaders in the forecast), their gap behind it counts in the safety level and
    # in a lane change overlapping one is a collision, so the ego's own motion keeps them
    # off; afterwards they are responsible for their gap (the at-fault window of
    # worlds/fault.py). 0 = off (the paper's: responsible at once)
    rear_guard_s: float = 0.0

    def __post_init__(self) -> None:
        _require(isinstance(self.in_search, bool), "gap.in_search", "must be a boolean")
        for name in (
            "follower_reaction_s",
            "ego_reaction_s",
            "time_gap_s",
            "min_gap_m",
            "zipper_distance_m",
            "zipper_max_speed_mps",
            "rear_guard_s",
        ):
            _non_negative(getattr(self, name), f"gap.{name}")
        _positive(self.follower_decel_mps2, "gap.follower_decel_mps2")
        _positive(self.ego_decel_mps2, "gap.ego_decel_mps2")


@dataclass(frozen=True)
class ReuseConfig:
    """Tree reuse across planning cycles (docs/planner.md, "Tree reuse").

    Steps are anchored in time: the maneuver chosen at time t0 runs until t0 + one step,
    and while the world matches the tree's prediction, each cycle grows the subtree under
    it (the plan for the next step) instead of starting a new tree. At the step boundary
    that subtree becomes the root and its best child the next maneuver. Any mismatch
    beyond the tolerances, a new or vanished agent nearby, a time jump or a different
    executed maneuver rebuilds the tree from the current state.
    """

    # [-] keep the subtree under the running maneuver across cycles (off by default)
    enabled: bool = False
    ego_position_tolerance_m: float = 1.0  # [m] |s| error of the ego against its predicted motion
    ego_lateral_tolerance_m: float = 0.3  # [m] |d| error of the ego
    ego_speed_tolerance_mps: float = 0.5  # [m/s] speed error of the ego
    agent_position_tolerance_m: float = 2.0  # [m] |s| error of a nearby agent against its forecast
    # [m] |d| error of a nearby agent (a lane change shows here)
    agent_lateral_tolerance_m: float = 0.5
    agent_speed_tolerance_mps: float = 1.0  # [m/s] speed error of a nearby agent
    agent_range_ahead_m: float = 120.0  # [m] agents this far ahead of the ego are checked
    agent_range_behind_m: float = 60.0  # [m] and this far behind
    # [s] a cycle this close before the step boundary counts as at it
    boundary_early_s: float = 0.15
    # [s] later than this past the boundary: the step was missed, rebuild
    boundary_late_s: float = 0.3
    max_tree_nodes: int = 20_000  # [-] a reused tree never grows beyond this (memory bound)
    # [-] commit only when the chosen child holds this share of the root visits
    min_commit_visit_share: float = 0.0
    # [m/s] never commit to a step that ends slower (when to leave a stop is the decision)
    min_commit_speed_mps: float = 1.0

    def __post_init__(self) -> None:
        _require(isinstance(self.enabled, bool), "reuse.enabled", "must be a boolean")
        for name in (
            "ego_position_tolerance_m",
            "ego_lateral_tolerance_m",
            "ego_speed_tolerance_mps",
            "agent_position_tolerance_m",
            "agent_lateral_tolerance_m",
            "agent_speed_tolerance_mps",
            "agent_range_ahead_m",
            "agent_range_behind_m",
            "boundary_early_s",
            "boundary_late_s",
            "min_commit_speed_mps",
        ):
            _non_negative(getattr(self, name), f"reuse.{name}")
        _unit_interval(self.min_commit_visit_share, "reuse.min_commit_visit_share")
        _require(
            isinstance(self.max_tree_nodes, int) and 2 <= self.max_tree_nodes <= 1_000_000,
            "reuse.max_tree_nodes",
            f"must be an integer in [2, 1000000], got {self.max_tree_nodes!r}",
        )


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the planner core needs besides the scene."""

    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    maneuver: ManeuverConfig = field(default_factory=ManeuverConfig)
    prediction: PredictionConfig = field(default_factory=PredictionConfig)
    profit: ProfitConfig = field(default_factory=ProfitConfig)
    search: SearchConfig = field(default_factory=SearchConfig)
    rules: RulesConfig = field(default_factory=RulesConfig)
    reuse: ReuseConfig = field(default_factory=ReuseConfig)
    gap: GapAcceptanceConfig = field(default_factory=GapAcceptanceConfig)


ConfigT = TypeVar("ConfigT")


def config_from_dict(
    cls: type[ConfigT], data: Mapping[str, Any] | None, prefix: str = ""
) -> ConfigT:
    """Build the frozen dataclass ``cls`` from nested mappings.

    Unknown keys and values of the wrong type raise :class:`ConfigError` naming the full
    dotted key; missing keys keep their defaults. Integers are accepted for float fields.
    """
    data = dict(data or {})
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key (known: {', '.join(sorted(names))})")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        key = f"{prefix}{name}"
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, Mapping):
                raise ConfigError(f"{key}: must be a mapping, got {type(value).__name__}")
            kwargs[name] = config_from_dict(hint, value, prefix=f"{key}.")  # type: ignore[arg-type]
        else:
            kwargs[name] = _coerce(value, hint, key)
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # pragma: no cover - defensive
        raise ConfigError(f"{prefix.rstrip('.') or cls.__name__}: {exc}") from exc


def _coerce(value: Any, hint: Any, key: str) -> Any:
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: must be a boolean, got {type(value).__name__} {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: must be an integer, got {type(value).__name__} {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: must be a number, got {type(value).__name__} {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: must be a string, got {type(value).__name__} {value!r}")
        return value
    return value


def config_to_dict(config: Any) -> dict[str, Any]:
    """The nested plain-dict form of a config dataclass (inverse of config_from_dict)."""
    return dataclasses.asdict(config)
