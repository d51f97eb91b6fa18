"""SUMO episodes of the generated scenario families: the own world's instance, in SUMO.

A family (``config/scenarios/<name>.yaml`` with ``layout`` and ``traffic`` sections,
:data:`cormcts_ros.worlds.scenario.FAMILY_SCENARIO_NAMES`) is drawn once, by
:func:`cormcts_ros.worlds.scenario.sample_instance` with the episode seed, and the same
instance runs in both worlds: :func:`network_params` generates its road
(:mod:`.networks`: lane count, limit, lane drop or exit on either side) and
:func:`family_episode_spec` places its ego and vehicles at t = 0:

- the slow vehicle (role ``lead``) is the episode's lead (keeps its speed and lane);
- queued and stalled vehicles keep their lane (SUMO lane-change mode 0); queued ones
  drive at most at the queue's speed, stalled ones stand (a SUMO stop);
- trucks get their length, width and top speed; other vehicles are SUMO's background
  (Krauss, LC2013, desired speed = the limit x a speed factor around 1).

During the episode background cars arrive at the upstream end of every lane (Poisson)
at the traffic's flow, density x mean desired speed (at most ``MAX_DEMAND_VPH_PER_LANE``),
from a generator seeded by (seed, ``SEED_STREAM``), so the instance draws are the own
world's. Start speeds are capped for SUMO's insertion (:func:`.scenarios.cap_speeds`).
"""

from __future__ import annotations

import math

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.worlds.scenario import ScenarioInstance, load_scenario, sample_instance
from cormcts_ros.worlds.sumo.networks import EXIT_WINDOW_M, NetworkParams
from cormcts_ros.worlds.sumo.scenarios import (
    EGO_PLACEMENT_ID,
    Arrival,
    EpisodeSpec,
    TrafficSpec,
    VehiclePlacement,
    cap_speeds,
)
from cormcts_ros.worlds.traffic_mix import ROLE_LEAD, ROLE_QUEUE, ROLE_STALLED, ROLE_TRAFFIC

KPH_PER_MPS = 3.6  # [km/h per m/s]
SEED_STREAM = 11  # [-] second word of the arrivals' Generator seed (scenarios: 0-5, routes: 7)
MAX_DEMAND_VPH_PER_LANE = 1800.0  # [veh/h] about a lane's capacity
OPEN_ROAD_FEATURE_S_M = 160.0  # [m] unused by the open-road network (NetworkParams default)
TRUCK_LENGTH_MIN_M = 10.0  # [m] longer vehicles get their own top speed (trucks)


def network_params(name: str, instance: ScenarioInstance) -> NetworkParams:
    """The generated network of a family instance (its layout's lanes, limit and feature)."""
    layout = instance.layout
    if layout is None:
        raise ConfigError(f"scenario {name}: has no layout section (not a generated family)")
    if abs(instance.ego_s_m) > 1e-9:
        raise ConfigError(f"scenario {name}: the ego must start at s = 0 m in SUMO")
    limit_mps = layout.speed_limit_kph / KPH_PER_MPS
    common = {"lane_width_m": layout.lane_width_m, "speed_limit_mps": limit_mps}
    if layout.lane_drop_s_m is not None:
        return NetworkParams(
            name, layout.lane_drop_s_m, layout="lane_drop", lanes=layout.lanes, **common
        )
    if layout.exit is not None:
        if not math.isclose(layout.exit.length_m, EXIT_WINDOW_M):
            raise ConfigError(
                f"scenario {name}: layout.exit.length_m must be {EXIT_WINDOW_M:g} m in SUMO "
                "(its diverge window)"
            )
        return NetworkParams(
            name,
            layout.exit.diverge_start_s_m,
            layout=f"exit_{layout.exit.side}",
            lanes=layout.lanes,
            **common,
        )
    return NetworkParams(
        name, OPEN_ROAD_FEATURE_S_M, layout="open_road", lanes=layout.lanes, **common
    )


def _placement(vehicle, is_lead: bool) -> VehiclePlacement:
    """A scenario vehicle as a SUMO placement (see the module docstring)."""
    desired = vehicle.desired_speed_mps
    truck = vehicle.length_m >= TRUCK_LENGTH_MIN_M
    max_speed = None
    if vehicle.role == ROLE_QUEUE or (vehicle.role == ROLE_TRAFFIC and truck):
        max_speed = desired if desired is not None else vehicle.speed_mps
    return VehiclePlacement(
        "lead" if is_lead else f"v{vehicle.vehicle_id}",
        vehicle.s_m,
        vehicle.lane,
        vehicle.speed_mps,
        False,
        vehicle.length_m,
        vehicle.width_m,
        max_speed,
        vehicle.role in (ROLE_QUEUE, ROLE_STALLED),
        vehicle.role == ROLE_STALLED,
    )


def _arrivals(
    instance: ScenarioInstance, duration_s: float, rng: np.random.Generator
) -> list[Arrival]:
    """Poisson arrivals per lane at the upstream end at the traffic's flow."""
    mix = instance.traffic
    if mix is None or mix.density_veh_per_km <= 0.0:
        return []
    arrivals: list[Arrival] = []
    for lane in range(instance.road.lane_count):
        speed_mps = float(np.mean(mix.speed_fraction)) * instance.road.speed_limit_mps(lane)
        demand_vph = min(mix.density_veh_per_km * speed_mps * KPH_PER_MPS, MAX_DEMAND_VPH_PER_LANE)
        rate_per_s = demand_vph / 3600.0
        t = float(rng.exponential(1.0 / rate_per_s))
        while t < duration_s:
            arrivals.append(Arrival(f"in{lane}_{len(arrivals)}", round(t, 1), lane))
            t += float(rng.exponential(1.0 / rate_per_s))
    return sorted(arrivals, key=lambda a: (a.depart_s, a.lane))


def family_episode_spec(name: str, seed: int, nominal: bool = False) -> EpisodeSpec:
    """The SUMO episode of family ``name`` for ``seed``: the own world's instance of it."""
    scenario = load_scenario(name)
    instance = scenario.nominal() if nominal else sample_instance(scenario, seed)
    network = network_params(name, instance)
    lead_vehicle = next((v for v in instance.vehicles if v.role == ROLE_LEAD), None)
    others = [_placement(v, False) for v in instance.vehicles if v is not lead_vehicle]
    lead = _placement(lead_vehicle, True) if lead_vehicle is not None else None
    ego = VehiclePlacement(
        EGO_PLACEMENT_ID, instance.ego_s_m, instance.ego_lane, instance.ego_speed_mps
    )
    capped = cap_speeds(([lead] if lead is not None else []) + [ego] + others)
    if lead is not None:
        lead, capped = capped[0], capped[1:]
    ego_speed, background = capped[0].speed_mps, capped[1:]
    traffic = TrafficSpec()
    arrivals = _arrivals(instance, instance.duration_s, np.random.default_rng([seed, SEED_STREAM]))
    return EpisodeSpec(
        name,
        seed,
        nominal,
        network,
        instance.ego_lane,
        ego_speed,
        lead,
        tuple(background),
        tuple(arrivals),
        traffic.sigma,
        traffic.speed_factor_dev,
        instance.duration_s,
        instance.ego_s_m,
    )
