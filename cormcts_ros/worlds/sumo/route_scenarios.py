"""Episodes on a user's network (``--net FILE --route A,B,...``): the ego and the traffic.

The road comes from the network (:func:`.networks.build_route_network`); what is drawn
per episode, from a numpy Generator seeded by the episode seed (SUMO's own ``--seed`` is
the same seed):

- the ego on the route's first edge, in ``ego_lane`` at ``ego_depart_pos_m`` (as SUMO's
  departPos), at 30-60 % of its lane's limit (nominal: 40 %);
- vehicles present at t = 0 along the modelled road, ``INITIAL_BEHIND_M`` behind the ego
  to ``INITIAL_AHEAD_M`` ahead, as many as the demand gives at 80 % of the limit
  (Poisson), in every lane where it exists, clear of the ego, of each other and of lane
  ends and the split;
- arrivals during the episode at every entry of the modelled road (the route's start and
  every on-ramp feeding it): Poisson per lane at ``demand_vph_per_lane``;
- a share of the vehicles (``MISSION_SHARE``) heads for the route's goal past the split,
  the others drive on along the main road.

No lead vehicle: the interaction is with the traffic. The nominal case has no traffic.
Everything is driven by SUMO's Krauss and LC2013 models (sigma 0.5, speed factor spread
0.1, as in the generated scenarios).
"""

from __future__ import annotations

import math

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.worlds.sumo.networks import RouteNetworkParams, SumoNetwork, build_route_network
from cormcts_ros.worlds.sumo.route_road import LanePiece
from cormcts_ros.worlds.sumo.scenarios import (
    DURATION_FOLLOW_FACTOR,
    DURATION_MARGIN_S,
    EGO_PLACEMENT_ID,
    FEATURE_CLEARANCE_M,
    INITIAL_EGO_CLEARANCE_M,
    INITIAL_MIN_SPACING_M,
    INITIAL_SPEED_FRACTION,
    MIN_DURATION_S,
    VEHICLE_LENGTH_M,
    Arrival,
    EpisodeSpec,
    TrafficSpec,
    VehiclePlacement,
    cap_speeds,
)

EGO_SPEED_FRACTION = (0.3, 0.6)  # [-] of the ego lane's limit at the start (paper: 20 of 50 km/h)
NOMINAL_EGO_SPEED_FRACTION = 0.4  # [-]
INITIAL_BEHIND_M = 60.0  # [m] vehicles at t = 0 from this far behind the ego
INITIAL_AHEAD_M = 500.0  # [m] to this far ahead
TRAFFIC_SPEED_FRACTION = 0.8  # [-] density at t = 0 = demand / (this x limit)
MISSION_SHARE = 0.3  # [-] of the traffic heads for the route's goal past the split
SLOW_SPEED_FRACTION = 0.5  # [-] the time limit allows the route at this x the limit
SEED_STREAM = 7  # [-] second word of the Generator seed (the generated scenarios use 0-5)


def _ego_piece(network: SumoNetwork, params: RouteNetworkParams) -> LanePiece:
    first = network.roles.route[0]
    piece = network.route_road.piece(first, params.ego_lane)
    if piece is None:
        raise ConfigError(f"ego_depart_lane: edge {first!r} has no lane {params.ego_lane}")
    return piece


def _usable_intervals(network: SumoNetwork, band: int) -> list[tuple[LanePiece, float, float]]:
    """Stretches of a band where vehicles may be placed: clear of its end and of the split."""
    road = network.road
    end = road.lane_end_s_m(band)
    limit = min(end, network.route_road.decision_s_m) if network.has_decision_point else end
    stretches = []
    for piece in network.route_road.pieces:
        if piece.band != band:
            continue
        high = min(piece.end_s_m, limit - FEATURE_CLEARANCE_M)
        if high > piece.start_s_m:
            stretches.append((piece, piece.start_s_m, high))
    return stretches


def _initial_vehicles(
    network: SumoNetwork, ego: VehiclePlacement, demand_vph: float, rng: np.random.Generator
) -> list[VehiclePlacement]:
    """Vehicles present at t = 0, around the ego along the modelled road."""
    low, high = ego.s_m - INITIAL_BEHIND_M, ego.s_m + INITIAL_AHEAD_M
    stretches = [
        (piece, max(a, low), min(b, high))
        for band in range(network.road.lane_count)
        for piece, a, b in _usable_intervals(network, band)
        if min(b, high) > max(a, low)
    ]
    if not stretches:
        return []
    lengths = np.array([b - a for _, a, b in stretches])
    density = [
        demand_vph / 3600.0 / (TRAFFIC_SPEED_FRACTION * p.speed_limit_mps) for p, _, _ in stretches
    ]
    count = int(rng.poisson(float(np.dot(lengths, density))))
    placed: list[VehiclePlacement] = []
    for _ in range(20 * count):
        if len(placed) >= count:
            break
        piece, a, b = stretches[int(rng.choice(len(stretches), p=lengths / lengths.sum()))]
        s = float(rng.uniform(a, b))
        speed = float(rng.uniform(*INITIAL_SPEED_FRACTION)) * piece.speed_limit_mps
        to_mission = bool(network.has_decision_point and rng.random() < MISSION_SHARE)
        if abs(s - ego.s_m) < INITIAL_EGO_CLEARANCE_M + VEHICLE_LENGTH_M:
            continue
        if any(v.lane == piece.band and abs(v.s_m - s) < INITIAL_MIN_SPACING_M for v in placed):
            continue
        placed.append(VehiclePlacement(f"bg{len(placed)}", s, piece.band, speed, to_mission))
    return placed


def _arrivals(
    network: SumoNetwork, demand_vph: float, duration_s: float, rng: np.random.Generator
) -> list[Arrival]:
    """Poisson arrivals per lane at every entry of the modelled road."""
    rate_per_s = demand_vph / 3600.0
    arrivals: list[Arrival] = []
    if rate_per_s <= 0.0:
        return arrivals
    for edge_id, lanes in network.roles.entries:
        for lane in range(lanes):
            t = float(rng.exponential(1.0 / rate_per_s))
            while t < duration_s:
                to_mission = bool(network.has_decision_point and rng.random() < MISSION_SHARE)
                vid = f"in_{edge_id}_{lane}_{len(arrivals)}"
                arrivals.append(Arrival(vid, round(t, 1), lane, to_mission, edge_id))
                t += float(rng.exponential(1.0 / rate_per_s))
    return sorted(arrivals, key=lambda a: (a.depart_s, a.edge_id, a.lane))


def route_duration_s(distance_m: float, limit_mps: float) -> float:
    """Time limit: the route at half the limit, with the generated scenarios' margins."""
    follow_s = distance_m / max(SLOW_SPEED_FRACTION * limit_mps, 1.0)
    return max(MIN_DURATION_S, DURATION_FOLLOW_FACTOR * follow_s + DURATION_MARGIN_S)


def route_episode_spec(
    params: RouteNetworkParams, seed: int, nominal: bool = False
) -> EpisodeSpec:
    """The episode on a user's network for ``seed`` (nominal: no traffic, fixed ego speed)."""
    network = build_route_network(params)
    piece = _ego_piece(network, params)
    ego_s = piece.station_m(params.ego_depart_pos_m) - 0.5 * VEHICLE_LENGTH_M
    if not math.isfinite(ego_s) or ego_s >= network.goal_s_m:
        raise ConfigError("ego_depart_pos: the ego would start at or past the goal")
    limit = piece.speed_limit_mps
    duration = route_duration_s(network.goal_s_m - ego_s, limit)
    traffic = TrafficSpec()
    if nominal:
        speed = NOMINAL_EGO_SPEED_FRACTION * limit
        return EpisodeSpec(
            params.label,
            seed,
            True,
            params,
            piece.band,
            speed,
            None,
            (),
            (),
            0.0,
            0.0,
            duration,
            ego_s,
        )
    rng = np.random.default_rng([seed, SEED_STREAM])
    speed = float(rng.uniform(*EGO_SPEED_FRACTION)) * limit
    ego = VehiclePlacement(EGO_PLACEMENT_ID, ego_s, piece.band, speed)
    demand = params.demand_vph_per_lane
    background = _initial_vehicles(network, ego, demand, rng)
    arrivals = _arrivals(network, demand, duration, rng)
    capped = cap_speeds([ego] + background)
    return EpisodeSpec(
        params.label,
        seed,
        False,
        params,
        piece.band,
        capped[0].speed_mps,
        None,
        tuple(capped[1:]),
        tuple(arrivals),
        traffic.sigma,
        traffic.speed_factor_dev,
        duration,
        ego_s,
    )
