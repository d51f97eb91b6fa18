"""Run one SUMO episode in-process (libsumo) and judge it from SUMO's own state.

One episode (:class:`SumoEpisode`, a :class:`~cormcts_ros.worlds.protocol.World`):
generate (or reuse) the network, start SUMO with honest settings and insert the vehicles
(:mod:`.episode_setup`), then step at ``step_length_s``. Every ``decision_period_s`` the
planner gets a scene from :mod:`.perception` and its maneuver goes through
:mod:`.actuation` (the closed loop is :func:`cormcts_ros.worlds.episode.drive`, as in
every world); without a planner (``sumo_driver``) SUMO's own model drives the ego on the
mission route. Outcomes are judged after every step (:mod:`.outcomes`).

The route of a planner-driven ego follows the lane it is in at the decision point (lane 0
-> ramp, lane 1 -> main road; lane 1 -> left turn, lane 0 -> straight on): a fixed route to
the ramp would make SUMO stop the ego at the end of the wrong lane instead of letting it
miss the exit. Once the tactical decision is over (mission done by the planner's own
test, or in the split's junction) SUMO's own model drives the last metres.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from cormcts_ros.planner import Maneuver
from cormcts_ros.planner.registry import Planner
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.scene import Scene
from cormcts_ros.worlds.episode import PlanRecord, decision_digest, drive
from cormcts_ros.worlds.maneuver_metrics import LaneChangeEvent, maneuver_metrics
from cormcts_ros.worlds.outcome import EpisodeOutcome
from cormcts_ros.worlds.sumo.actuation import ManeuverActuator
from cormcts_ros.worlds.sumo.episode_setup import (
    EGO_ID,
    LEAD_ID,
    HarnessConfig,
    define_routes,
    define_types,
    hold_fixed_vehicles,
    insert_vehicles,
    remove_uninserted,
    sumo_command,
)
from cormcts_ros.worlds.sumo.networks import SumoNetwork, network_for
from cormcts_ros.worlds.sumo.outcomes import EpisodeResult, OutcomeMonitor
from cormcts_ros.worlds.sumo.perception import SumoPerception, VehicleReading
from cormcts_ros.worlds.sumo.scenarios import EpisodeSpec

__all__ = [
    "EGO_ID",
    "LEAD_ID",
    "EpisodeResult",
    "HarnessConfig",
    "SumoEpisode",
    "decision_over",
    "run_episode",
    "sumo_command",
]


# --- the episode -----------------------------------------------------------------------


@dataclass
class _Trace:
    start_s_m: float
    lane: int
    lane_changes: int = 0
    min_accel_mps2: float = 0.0
    maneuvers: dict = field(default_factory=dict)
    accel_mps2: list = field(default_factory=list)  # per step, from speed differences
    lane_change_events: list = field(default_factory=list)  # LaneChangeEvent per lane crossing


def decision_over(
    network: SumoNetwork, perception: SumoPerception, reading: VehicleReading
) -> bool:
    """The tactical decision is over: mission done by the planner's own test, or in the split's
    junction.

    Then SUMO's own model drives the ego onto the ramp / through the turn (the next
    mission of a vehicle stack would be "follow the ramp"); the outcome is still judged
    by the edge the ego reaches.
    """
    if not network.has_decision_point:
        return False
    in_junction = network.roles.in_decision_junction(reading.edge_id)
    return in_junction or perception.mission_done(reading)


class SumoEpisode:
    """One running episode (libsumo started in ``__init__``); used by run_episode and the ROS
    bridge.

    Per step: :meth:`command` a maneuver when a decision is due (or arrives), then
    :meth:`step`; :attr:`outcome` is set by the first step that ends the episode.
    ``planner_drives_ego`` puts the ego under :mod:`.actuation` control; without it SUMO's
    own model drives it on the mission route (``sumo_driver``).
    """

    def __init__(
        self,
        spec: EpisodeSpec,
        config: HarnessConfig | None = None,
        planner_drives_ego: bool = True,
    ) -> None:
        import libsumo  # deferred: the SUMO extra is optional; one simulation per process

        self.sim = libsumo
        self.spec = spec
        self.config = config or HarnessConfig()
        self.wall_start_s = time.perf_counter()
        self.network = network_for(spec.network)
        self.sim.start(sumo_command(self.network, spec.seed, self.config))
        self._open = True
        try:
            self._set_up(planner_drives_ego)
        except Exception:
            self.close()
            raise

    def _set_up(self, planner_drives_ego: bool) -> None:
        sim, spec, network, config = self.sim, self.spec, self.network, self.config
        routes = define_routes(sim, network)
        define_types(sim, spec, ego_sigma=0.0 if planner_drives_ego else spec.sigma)
        follow_lane = planner_drives_ego and bool(network.roles.lane_routes)
        ego_route = _initial_ego_route(network, spec.ego_lane) if follow_lane else None
        insert_vehicles(
            sim, spec, network, ego_route[0] if ego_route else routes["mission"], routes
        )
        sim.simulationStep()
        self.insertion_failures = remove_uninserted(sim, spec)
        hold_fixed_vehicles(sim, spec)
        if spec.lead is not None:
            sim.vehicle.setLaneChangeMode(LEAD_ID, 0)  # the paper's slow vehicle keeps its lane
        self.perception = SumoPerception(sim, network, EGO_ID, config.perception)
        self.perception.subscribe()
        self.reading = self.perception.ego_reading()
        self.road = network.road_at(self.reading.s_m)
        self.actuator = ManeuverActuator(
            sim, EGO_ID, self.road, config.planner.maneuver, config.decision_period_s
        )
        self._update_road(self.reading)
        if planner_drives_ego:
            self.actuator.engage(self.reading.speed_mps)
        self._route = list(ego_route[1] if ego_route else network.roles.mission_route)
        self.start_time_s = sim.simulation.getTime()
        duration = config.duration_s if config.duration_s is not None else spec.duration_s
        self.monitor = OutcomeMonitor(
            network, config.stuck_time_s, config.stuck_speed_mps, duration, self.start_time_s
        )
        self.trace = _Trace(self.reading.s_m, self.road.lane_at_d(self.reading.d_m))
        self.steps = 0
        self.outcome = EpisodeOutcome.RUNNING
        self.outcome_detail = ""

    def _update_road(self, reading: VehicleReading) -> None:
        """The road window at the ego, and the bands of the ego's edge (lane-change requests)."""
        self.road = self.network.road_at(reading.s_m)
        self.perception.road = self.road
        self.actuator.road = self.road
        offset = self.network.route_road.band_offset(reading.edge_id)
        if offset is not None:  # on a junction the last edge's bands stay
            self.actuator.set_edge_bands(offset)

    # --- the loop -------------------------------------------------------------------

    @property
    def accepts_decisions(self) -> bool:
        """True while maneuvers are applied (a planner drives, the tactical decision is not
        over)."""
        return self.actuator.engaged

    @property
    def decision_every_steps(self) -> int:
        """SUMO steps per decision period."""
        return int(round(self.config.decision_period_s / self.config.step_length_s))

    @property
    def time_s(self) -> float:
        """Simulation time since the episode started [s]."""
        return float(self.sim.simulation.getTime()) - self.start_time_s

    def scene(self) -> Scene:
        """The planner's input now (road coordinates, the road window at the ego)."""
        return self.perception.scene(self.reading)

    def ego_state(self):
        return self.perception.ego_state(self.reading)

    def command(self, maneuver: Maneuver) -> bool:
        """Apply a decision (ignored once the tactical decision is over); True when it
        requested a lane change."""
        if not self.accepts_decisions:
            return False
        self.trace.maneuvers[maneuver.name] = self.trace.maneuvers.get(maneuver.name, 0) + 1
        return self.actuator.command(maneuver, self.ego_state())

    def step(self) -> EpisodeOutcome:
        """Advance SUMO by one step and judge it; RUNNING until the episode ends."""
        if self.outcome.terminal:
            return self.outcome
        sim, network, reading = self.sim, self.network, self.reading
        previous_s_m = reading.s_m
        if self.accepts_decisions:
            self.actuator.step(reading.speed_mps, self.config.step_length_s)
            self._follow_lane_route(reading)
        sim.simulationStep()
        self.steps += 1
        present = EGO_ID in sim.vehicle.getIDList()
        if present:
            previous_speed = reading.raw_speed_mps
            self.reading = reading = self.perception.ego_reading()
            self._update_road(reading)
            _update_trace(
                self.trace,
                self.road,
                reading,
                previous_speed,
                self.config.step_length_s,
                self.time_s,
            )
            if self.accepts_decisions and decision_over(network, self.perception, reading):
                self.actuator.release()  # SUMO drives the last metres through the junction
        judged = self.monitor.check(
            sim,
            sim.simulation.getTime(),
            present,
            reading.edge_id,
            reading.s_m,
            self.road.lane_at_d(reading.d_m),
            reading.speed_mps,
            previous_s_m,
        )
        if judged is not None:
            self.outcome, self.outcome_detail = judged
        return self.outcome

    def _follow_lane_route(self, reading: VehicleReading) -> None:
        """At a split, let the ego's route follow the lane it is in (see module doc)."""
        roles = self.network.roles
        if not roles.lane_routes or reading.edge_id != roles.approach_edge:
            return
        route = list(
            roles.lane_routes[min(max(reading.lane_index, 0), len(roles.lane_routes) - 1)]
        )
        if route != self._route:
            self.sim.vehicle.setRoute(EGO_ID, route[route.index(roles.approach_edge) :])
            self._route = route

    # --- the result -----------------------------------------------------------------

    def result(self, planner_name: str, plans: list[PlanRecord] | None = None) -> EpisodeResult:
        """The judged result (call after the outcome is set); ``plans``: the decisions of
        :func:`~cormcts_ros.worlds.episode.drive` (their planning times are reported)."""
        if not self.outcome.terminal:
            raise RuntimeError("episode: no outcome yet")
        spec, trace, monitor, reading = self.spec, self.trace, self.monitor, self.reading
        detail = self.outcome_detail
        if self.outcome is EpisodeOutcome.STUCK:
            detail = monitor.note_hard_stop(detail, trace.min_accel_mps2)
        plan_times_ms = [p.elapsed_ms for p in plans or ()]
        sim_time_s = self.sim.simulation.getTime() - self.start_time_s
        distance = reading.s_m - trace.start_s_m
        return EpisodeResult(
            scenario=spec.scenario,
            planner=planner_name,
            seed=spec.seed,
            nominal=spec.nominal,
            outcome=self.outcome.value,
            detail=detail,
            sim_time_s=round(sim_time_s, 3),
            distance_m=round(distance, 3),
            mean_speed_mps=round(distance / sim_time_s, 4) if sim_time_s > 0 else 0.0,
            lane_changes=trace.lane_changes,
            decisions=len(plan_times_ms),
            plan_times_ms=tuple(round(t, 4) for t in plan_times_ms),
            ego_collisions=monitor.ego_collisions,
            background_collisions=len(monitor.background_collisions),
            background_teleports=len(monitor.background_teleports),
            insertion_failures=self.insertion_failures,
            min_accel_mps2=round(trace.min_accel_mps2, 3),
            final_edge=reading.edge_id,
            final_s_m=round(reading.s_m, 3),
            final_lane=self.road.lane_at_d(reading.d_m),
            feature_s_m=round(self.network.feature_s_m, 3),
            wall_time_s=round(time.perf_counter() - self.wall_start_s, 3),
            maneuvers=dict(trace.maneuvers),
            lane_change_requests=self.actuator.lane_change_requests,
            decision_digest=decision_digest(plans or []),
            **maneuver_metrics(
                trace.lane_change_events,
                0,  # SUMO completes every lane change it starts
                [p.maneuver for p in plans] if plans else [],
                sim_time_s,
                trace.accel_mps2,
                self.config.step_length_s,
            ),
        )

    def close(self) -> None:
        """Close SUMO (idempotent)."""
        if self._open:
            self._open = False
            self.sim.close()

    def __enter__(self) -> "SumoEpisode":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _initial_ego_route(network: SumoNetwork, ego_band: int) -> tuple[str, tuple[str, ...]]:
    """(route id, edges) the ego departs on: its lane's route when it starts on the split's
    edge, else the mission route (re-routed by lane once it reaches that edge)."""
    roles = network.roles
    if roles.route[0] != roles.approach_edge:
        return "mission", roles.mission_route
    offset = network.route_road.band_offset(roles.approach_edge) or 0
    index = min(max(ego_band - offset, 0), len(roles.lane_routes) - 1)
    return f"lane{index}", roles.lane_routes[index]


def _update_trace(
    trace: _Trace,
    road: Road,
    reading: VehicleReading,
    previous_speed_mps: float,
    dt_s: float,
    time_s: float,
) -> None:
    lane = road.lane_at_d(reading.d_m)
    if lane != trace.lane:
        trace.lane_changes += 1
        trace.lane_change_events.append(LaneChangeEvent(time_s, 1 if lane > trace.lane else -1))
        trace.lane = lane
    # from speed differences: SUMO's getAcceleration does not show emergency stops at lane ends
    accel = (reading.raw_speed_mps - previous_speed_mps) / dt_s
    trace.accel_mps2.append(accel)
    trace.min_accel_mps2 = min(trace.min_accel_mps2, accel)


def run_episode(
    spec: EpisodeSpec,
    planner: Planner | None,
    config: HarnessConfig | None = None,
    name: str | None = None,
) -> EpisodeResult:
    """Run one episode in this process with libsumo and return its judged result.

    ``planner`` None: SUMO's own model drives the ego (``sumo_driver``); a supervised
    planner (:func:`~cormcts_ros.planner.supervised.make_decision_pipeline`) brings its
    supervisor.
    """
    config = config or HarnessConfig()
    with SumoEpisode(spec, config, planner is not None) as episode:
        _, plans = drive(episode, planner, episode.decision_every_steps)
        return episode.result(name or getattr(planner, "name", "sumo_driver"), plans)
