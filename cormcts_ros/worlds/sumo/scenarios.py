"""SUMO evaluation scenarios: the network family, the paper's slow lead, background traffic.

Each scenario fixes the network kind and the lanes of the ego and of the interacting slow
vehicle (the paper: a 20 km/h lead ahead of the ego, 50 km/h limit, ego starting at
20 km/h), and the background traffic that SUMO's own models drive: a demand entering at
the upstream end (Poisson arrivals per lane), vehicles placed around the ego at the start,
and the Krauss driver imperfection ``sigma``.

:func:`episode_spec` turns (scenario, seed) into a concrete :class:`EpisodeSpec` with a
seeded numpy Generator, drawing from the same ranges as the shipped scenario families
(``config/scenarios/*.yaml``: lane end / exit / stop line 110-260 m (120-280 m for the
intersection), lead 20-45 m ahead at 15-30 km/h, ego 15-30 km/h, 0-15 extra vehicles).
The nominal case (``nominal=True``) is the paper's: feature at the nominal station, lead
30 m ahead at 20 km/h, ego at 20 km/h, no background traffic.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.worlds.scenario import FAMILY_SCENARIO_NAMES
from cormcts_ros.worlds.sumo.networks import (
    CURVED_SUFFIX,
    EXIT_WINDOW_M,
    SPEED_LIMIT_MPS,
    SUMO_SCENARIO_NAMES,
    UPSTREAM_M,
    NetworkParams,
    RouteNetworkParams,
    base_scenario,
)

KPH_PER_MPS = 3.6  # [km/h per m/s]
# [m] sampled feature stations are rounded, so few networks are generated
FEATURE_ROUNDING_M = 10.0
INITIAL_SPAN_M = (
    -60.0,
    250.0,
)  # [m] initial background vehicles are placed this far around the ego
INITIAL_MIN_SPACING_M = 25.0  # [m] between placed vehicles in one lane
INITIAL_EGO_CLEARANCE_M = 15.0  # [m] placed vehicles keep at least this from the ego (any lane)
# [m] nobody is placed in the ego's lane between the ego and lead + this
LEAD_CORRIDOR_MARGIN_M = 25.0
# [m] placed vehicles stay this far before a lane end / split / stop line
FEATURE_CLEARANCE_M = 30.0
INITIAL_SPEED_FRACTION = (0.6, 1.0)  # [-] of the limit, for placed vehicles
MIN_DURATION_S = 70.0  # [s] scenario files: duration_s 70
DURATION_FOLLOW_FACTOR = 1.3  # [-] time limit >= this x the time to the goal behind the lead
DURATION_MARGIN_S = 15.0  # [s] added to the follow time
# every vehicle (ego, lead, background) gets SUMO's passenger defaults except where noted
VEHICLE_LENGTH_M = 4.5  # [m] = PlannerConfig().vehicle.length_m
VEHICLE_WIDTH_M = 1.8  # [m]
VEHICLE_MIN_GAP_M = 2.5  # [m] SUMO default standstill gap
VEHICLE_ACCEL_MPS2 = 2.6  # [m/s^2] SUMO default; bounds the ego under speed mode 6
VEHICLE_DECEL_MPS2 = 4.5  # [m/s^2] SUMO default
VEHICLE_EMERGENCY_DECEL_MPS2 = 9.0  # [m/s^2] SUMO default
VEHICLE_TAU_S = 1.0  # [s] SUMO default Krauss reaction time
EGO_PLACEMENT_ID = "ego"
# [-] placed speeds stay below this x the safe speed behind their leader
INSERTION_SPEED_MARGIN = 0.9


@dataclass(frozen=True)
class TrafficSpec:
    """Background traffic of a scenario, driven by SUMO's Krauss and LC2013 models."""

    demand_vph_per_lane: float = 300.0  # [veh/h] entering at the upstream end, per lane
    sigma: float = 0.5  # [-] Krauss driver imperfection (SUMO default 0.5)
    speed_factor_dev: float = 0.1  # [-] spread of desired speed / limit (SUMO default 0.1)
    initial_vehicles: tuple[int, int] = (0, 15)  # placed around the ego at t = 0 (family range)
    mission_share: float = 0.3  # [-] fraction routed onto the mission edge (ramp, left turn)


@dataclass(frozen=True)
class SumoScenario:
    """One SUMO scenario: network kind, ego and lead lanes, traffic, time limit."""

    name: str
    description: str
    nominal_feature_s_m: float  # [m] lane end / diverge start / stop line in the nominal case
    feature_range_m: tuple[float, float]  # [m] family range of the feature station
    ego_lane: int
    traffic: TrafficSpec
    lanes: int = 2
    # lanes that reach the mission edge at the split (None: all)
    mission_lanes: tuple[int, ...] | None = None
    # lanes that reach the other edges at the split (None: all)
    through_lanes: tuple[int, ...] | None = None

    @property
    def kind(self) -> str:
        """The straight scenario this is (``exit`` for ``exit_curved``)."""
        return base_scenario(self.name)

    def placed_route_is_mission(self, lane: int, rng: np.random.Generator) -> bool:
        """Route of a vehicle placed in ``lane`` near the split: one its lane can follow."""
        to_mission = lane in (
            self.mission_lanes if self.mission_lanes is not None else range(self.lanes)
        )
        through = lane in (
            self.through_lanes if self.through_lanes is not None else range(self.lanes)
        )
        if to_mission and through:
            return bool(rng.random() < self.traffic.mission_share)
        return to_mission

    @property
    def lead_lane(self) -> int:
        """The paper's slow vehicle is ahead of the ego in the ego's lane."""
        return self.ego_lane


SCENARIOS: dict[str, SumoScenario] = {
    "lane_end": SumoScenario(
        "lane_end",
        "left lane drops 2->1 (paper scenario 1)",
        160.0,
        (110.0, 260.0),
        0,
        TrafficSpec(300.0, 0.5),
    ),
    "exit": SumoScenario(
        "exit",
        "exit ramp off the right lane (paper scenario 2)",
        160.0,
        (110.0, 260.0),
        0,
        TrafficSpec(300.0, 0.5, mission_share=0.3),
        mission_lanes=(0,),
        through_lanes=(0, 1),
    ),
    "intersection_left_turn": SumoScenario(
        "intersection_left_turn",
        "left-turn lane at an intersection (Fig. 1c)",
        180.0,
        (120.0, 280.0),
        1,
        TrafficSpec(200.0, 0.5, mission_share=0.3),
        mission_lanes=(1,),
        through_lanes=(0,),
    ),
    "lane_end_3to2": SumoScenario(
        "lane_end_3to2",
        "three lanes narrowing to two (leftmost drops)",
        160.0,
        (110.0, 260.0),
        1,
        TrafficSpec(300.0, 0.5),
        lanes=3,
    ),
    "open_road": SumoScenario(
        "open_road",
        "two lanes, nothing ends: overtaking is right",
        160.0,
        (160.0, 160.0),
        0,
        TrafficSpec(300.0, 0.5),
    ),
    "open_road_3lane": SumoScenario(
        "open_road_3lane",
        "three lanes, nothing ends",
        160.0,
        (160.0, 160.0),
        1,
        TrafficSpec(300.0, 0.5),
        lanes=3,
    ),
}
assert tuple(SCENARIOS) == SUMO_SCENARIO_NAMES
# the curved variants: the same scenario on the network bent along networks.CURVES
SCENARIOS.update(
    {
        f"{name}{CURVED_SUFFIX}": dataclasses.replace(
            scenario,
            name=f"{name}{CURVED_SUFFIX}",
            description=f"{scenario.description}, on a curved road",
        )
        for name, scenario in list(SCENARIOS.items())
    }
)


@dataclass(frozen=True)
class VehiclePlacement:
    """A vehicle present at t = 0 (the lead or background), centre at station ``s_m``."""

    vehicle_id: str
    s_m: float  # [m] centre of the vehicle
    lane: int
    speed_mps: float
    # route onto the mission edge (ramp / left turn) instead of the main road
    to_mission: bool = False
    length_m: float = VEHICLE_LENGTH_M  # [m] (trucks of the generated families: 12-18 m)
    width_m: float = VEHICLE_WIDTH_M  # [m]
    # [m/s] its own type's top speed (None: the background type's, the lane limit):
    # trucks, queued vehicles
    max_speed_mps: float | None = None
    keeps_lane: bool = False  # no lane changes of its own (queued, stalled vehicles)
    stalled: bool = False  # stands for the whole episode (a SUMO stop)


@dataclass(frozen=True)
class Arrival:
    """A background vehicle entering at the upstream end at ``depart_s``."""

    vehicle_id: str
    depart_s: float  # [s]
    lane: int  # SUMO lane index on the entry edge
    to_mission: bool = False
    edge_id: str = ""  # entry edge ("": the start of the route)


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything one SUMO episode starts from; built reproducibly from (scenario, seed)."""

    scenario: str
    seed: int
    nominal: bool
    network: NetworkParams | RouteNetworkParams
    ego_lane: int  # the ego's band (the planner's lane) at the start
    ego_speed_mps: float
    lead: VehiclePlacement | None  # the paper's slow vehicle (none on a user's network)
    background: tuple[VehiclePlacement, ...]
    arrivals: tuple[Arrival, ...]
    sigma: float
    speed_factor_dev: float
    duration_s: float
    ego_s_m: float = 0.0


def get_scenario(name: str) -> SumoScenario:
    """The SUMO scenario called ``name`` (a ConfigError lists the known ones)."""
    if name not in SCENARIOS:
        raise ConfigError(
            f"scenario: unknown SUMO scenario {name!r} (known: {', '.join(SCENARIOS)}; "
            f"generated families: {', '.join(FAMILY_SCENARIO_NAMES)})"
        )
    return SCENARIOS[name]


def check_scenario(name: str) -> None:
    """ConfigError unless ``name`` is a SUMO scenario or a generated family."""
    if name not in FAMILY_SCENARIO_NAMES:
        get_scenario(name)


def goal_distance_estimate_m(scenario: SumoScenario, feature_s_m: float) -> float:
    """Distance from the start to where the episode is decided (for the time limit)."""
    if scenario.kind == "exit":
        return feature_s_m + EXIT_WINDOW_M
    if scenario.kind.startswith("open_road"):
        return 500.0
    return feature_s_m + 50.0


def episode_duration_s(scenario: SumoScenario, feature_s_m: float, lead_speed_mps: float) -> float:
    """Time limit: the scenario files' 70 s, longer when following the lead needs more.

    Open roads keep 70 s: a planner that never passes the slow lead times out there
    (the scenario file's semantics: "a timid planner loses time").
    """
    if scenario.kind.startswith("open_road"):
        return MIN_DURATION_S
    follow_s = goal_distance_estimate_m(scenario, feature_s_m) / max(lead_speed_mps, 1.0)
    return max(MIN_DURATION_S, DURATION_FOLLOW_FACTOR * follow_s + DURATION_MARGIN_S)


def _feature_s(scenario: SumoScenario, rng: np.random.Generator | None) -> float:
    if rng is None:
        return scenario.nominal_feature_s_m
    low, high = scenario.feature_range_m
    return float(FEATURE_ROUNDING_M * round(rng.uniform(low, high) / FEATURE_ROUNDING_M))


def _lane_usable_until_m(scenario: SumoScenario, lane: int, feature_s_m: float) -> float:
    """Last station where a vehicle may be placed in ``lane`` at t = 0."""
    if scenario.kind.startswith("open_road"):
        return math.inf
    if scenario.kind == "exit":
        return feature_s_m + EXIT_WINDOW_M - FEATURE_CLEARANCE_M
    return feature_s_m - FEATURE_CLEARANCE_M


def _place_background(
    scenario: SumoScenario,
    feature_s_m: float,
    lead: VehiclePlacement,
    count: int,
    rng: np.random.Generator,
) -> list[VehiclePlacement]:
    placed: list[VehiclePlacement] = []
    attempts = 0
    while len(placed) < count and attempts < 50 * max(count, 1):
        attempts += 1
        lane = int(rng.integers(0, scenario.lanes))
        s = float(rng.uniform(*INITIAL_SPAN_M))
        speed = float(rng.uniform(*INITIAL_SPEED_FRACTION)) * SPEED_LIMIT_MPS
        to_mission = scenario.placed_route_is_mission(lane, rng)
        if (
            s > _lane_usable_until_m(scenario, lane, feature_s_m)
            or abs(s) < INITIAL_EGO_CLEARANCE_M
        ):
            continue
        if (
            lane == scenario.ego_lane
            and -INITIAL_EGO_CLEARANCE_M <= s <= lead.s_m + LEAD_CORRIDOR_MARGIN_M
        ):
            continue
        others = placed + [lead]
        if any(v.lane == lane and abs(v.s_m - s) < INITIAL_MIN_SPACING_M for v in others):
            continue
        placed.append(VehiclePlacement(f"bg{len(placed)}", s, lane, speed, to_mission))
    return placed


def _arrivals(
    scenario: SumoScenario, duration_s: float, rng: np.random.Generator
) -> list[Arrival]:
    """Poisson arrivals per lane at the upstream end over the episode."""
    rate_per_s = scenario.traffic.demand_vph_per_lane / 3600.0
    arrivals: list[Arrival] = []
    if rate_per_s <= 0.0:
        return arrivals
    for lane in range(scenario.lanes):
        t = float(rng.exponential(1.0 / rate_per_s))
        while t < duration_s:
            to_mission = bool(rng.random() < scenario.traffic.mission_share)
            arrivals.append(Arrival(f"in{lane}_{len(arrivals)}", round(t, 1), lane, to_mission))
            t += float(rng.exponential(1.0 / rate_per_s))
    return sorted(arrivals, key=lambda a: (a.depart_s, a.lane))


def safe_follow_speed_mps(gap_m: float, leader_speed_mps: float) -> float:
    """Highest speed that can still stop behind a leader braking at VEHICLE_DECEL_MPS2.

    Stopping-distance rule with reaction time tau: v tau + v^2 / 2b <= g + vl^2 / 2b,
    g = bumper gap - min gap. SUMO refuses to insert a vehicle faster than its own
    version of this (and then blocks the edge), so placed speeds are capped below it.
    """
    b, tau = VEHICLE_DECEL_MPS2, VEHICLE_TAU_S
    g = max(gap_m - VEHICLE_MIN_GAP_M, 0.0)
    return max(-b * tau + math.sqrt((b * tau) ** 2 + leader_speed_mps**2 + 2.0 * b * g), 0.0)


def cap_speeds(vehicles: list[VehiclePlacement]) -> list[VehiclePlacement]:
    """Cap each vehicle's speed below the safe speed behind its leader in its lane."""
    capped: dict[str, VehiclePlacement] = {}
    for vehicle in sorted(vehicles, key=lambda v: -v.s_m):  # leaders are capped first
        ahead = [v for v in capped.values() if v.lane == vehicle.lane and v.s_m > vehicle.s_m]
        speed = vehicle.speed_mps
        if ahead:
            leader = min(ahead, key=lambda v: v.s_m)
            gap = leader.s_m - vehicle.s_m - 0.5 * (leader.length_m + vehicle.length_m)
            speed = min(
                speed, INSERTION_SPEED_MARGIN * safe_follow_speed_mps(gap, leader.speed_mps)
            )
        capped[vehicle.vehicle_id] = dataclasses.replace(vehicle, speed_mps=speed)
    return [capped[v.vehicle_id] for v in vehicles]


def episode_spec(name: str, seed: int, nominal: bool = False) -> EpisodeSpec:
    """The episode of scenario ``name`` for ``seed`` (nominal: the paper's case, no traffic).

    A generated family (``FAMILY_SCENARIO_NAMES``) is the own world's instance of the same
    seed (:mod:`.family_episodes`).
    """
    if name in FAMILY_SCENARIO_NAMES:
        from cormcts_ros.worlds.sumo.family_episodes import family_episode_spec

        return family_episode_spec(name, seed, nominal)
    scenario = get_scenario(name)
    if nominal:
        feature = scenario.nominal_feature_s_m
        lead = VehiclePlacement("lead", 30.0, scenario.lead_lane, 20.0 / KPH_PER_MPS, True)
        duration = episode_duration_s(scenario, feature, lead.speed_mps)
        return EpisodeSpec(
            name,
            seed,
            True,
            NetworkParams(name, feature),
            scenario.ego_lane,
            20.0 / KPH_PER_MPS,
            lead,
            (),
            (),
            0.0,
            0.0,
            duration,
        )
    rng = np.random.default_rng([seed, SUMO_SCENARIO_NAMES.index(scenario.kind)])
    feature = _feature_s(scenario, rng)
    lead = VehiclePlacement(
        "lead",
        float(rng.uniform(20.0, 45.0)),
        scenario.lead_lane,
        float(rng.uniform(15.0, 30.0)) / KPH_PER_MPS,
        True,
    )
    ego_speed = float(rng.uniform(15.0, 30.0)) / KPH_PER_MPS
    duration = episode_duration_s(scenario, feature, lead.speed_mps)
    low, high = scenario.traffic.initial_vehicles
    background = _place_background(scenario, feature, lead, int(rng.integers(low, high + 1)), rng)
    arrivals = _arrivals(scenario, duration, rng)
    ego = VehiclePlacement(EGO_PLACEMENT_ID, 0.0, scenario.ego_lane, ego_speed)
    capped = cap_speeds([lead, ego] + background)
    lead, ego_speed, background = capped[0], capped[1].speed_mps, capped[2:]
    return EpisodeSpec(
        name,
        seed,
        False,
        NetworkParams(name, feature),
        scenario.ego_lane,
        ego_speed,
        lead,
        tuple(background),
        tuple(arrivals),
        scenario.traffic.sigma,
        scenario.traffic.speed_factor_dev,
        duration,
    )


def upstream_start_s_m() -> float:
    """Station of the upstream end of the road (where arrivals enter)."""
    return -UPSTREAM_M


def with_overrides(
    spec: EpisodeSpec, ego_lane: int | None = None, feature_s_m: float | None = None
) -> EpisodeSpec:
    """The same episode with the ego in another lane and/or the scenario feature elsewhere.

    Used by the ROS bridge and tests (e.g. an exit episode where the ego starts in the
    left lane and must change right to take the exit).
    """
    scenario = get_scenario(spec.scenario)
    if ego_lane is not None and not 0 <= ego_lane < scenario.lanes:
        raise ConfigError(f"ego_lane: lane {ego_lane} does not exist ({scenario.lanes} lanes)")
    network = (
        spec.network
        if feature_s_m is None
        else dataclasses.replace(spec.network, feature_s_m=feature_s_m)
    )
    spec = dataclasses.replace(
        spec, network=network, ego_lane=spec.ego_lane if ego_lane is None else ego_lane
    )
    if ego_lane is not None:
        clear = [
            v
            for v in spec.background
            if v.lane != ego_lane or abs(v.s_m - spec.ego_s_m) >= INITIAL_MIN_SPACING_M
        ]
        spec = dataclasses.replace(spec, background=tuple(clear))
    return spec
