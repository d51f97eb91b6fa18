"""The closed-loop world: road, ego (through its controller), reacting traffic, and the
rules that end an episode. Pure Python + numpy, fixed time step.

Road coordinates throughout (s along, d left, lane 0 rightmost), on the straight road of
the scenario. Boxes are axis-aligned in (s, d) (headings stay below a few degrees).

Episode-ending rules, checked after every step in this order:

1. ``collision``: the ego's box overlaps a vehicle's box; who was at fault is
   :mod:`cormcts_ros.worlds.fault`'s verdict (:meth:`World.collision_fault`). With
   non-reactive traffic (``traffic_reacts_to_ego`` False) a collision the ego is not at
   fault for (a follower that ignores it runs into it, a vehicle changes lanes into it)
   does not end the episode: that vehicle leaves the world, its kind recorded in
   ``contacts_not_at_fault``, and the ego's decisions stay under test.
2. Mission: ``exit_taken`` when the ego is in the exit's lane (its box inside the lane, up
   to ``mission_lane_tolerance_m``) with its centre inside the diverge window;
   ``missed_exit`` when its centre passes the window's end otherwise. ``turn_made`` when
   the ego's front reaches the stop line in the left-turn lane; ``missed_turn`` when it
   reaches it in another lane.
3. ``off_road``: the ego's centre is beyond the road edge, or its front is past the end of
   the lane its centre is in (a turn lane ends at the stop line: rule 2 decides there).
4. ``goal_reached`` (drive_on missions): the ego's centre passes ``goal_s_m``.
5. ``stuck``: less than ``stuck_speed_mps * stuck_time_s`` of progress in the last
   ``stuck_time_s`` (:class:`~cormcts_ros.worlds.outcome.ProgressWindow`, SUMO's test too):
   at a lane end, behind a standing vehicle, or a planner that stops for no reason.
6. ``timeout``: ``duration_s`` has elapsed.
"""

from __future__ import annotations

import math

import numpy as np

from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.scene import Agent, EgoState, MissionKind, Scene
from cormcts_ros.worlds.fault import (
    EgoAtImpact,
    EgoMotionMemory,
    OtherAtImpact,
    classify_collision,
)
from cormcts_ros.worlds.outcome import EpisodeOutcome, ProgressWindow
from cormcts_ros.worlds.scenario import ScenarioInstance
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.controller import EgoController, PathObstacle
from cormcts_ros.worlds.sim.traffic import NO_LANE_CHANGE, Body, Traffic


class World:
    """One episode's world, built from a scenario instance."""

    def __init__(
        self,
        instance: ScenarioInstance,
        config: WorldConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.instance = instance
        self.config = config or WorldConfig()
        self.road = instance.road
        self.mission = instance.mission
        seed = instance.seed if instance.seed is not None else 0
        self.rng = rng if rng is not None else np.random.default_rng(seed)
        ego = instance.ego_state()
        self.ego = EgoController(
            self.road, self.config.controller, ego.s_m, ego.d_m, ego.speed_mps
        )
        self.traffic = Traffic(self.road, instance.vehicles, self.config, self.rng)
        self.steps = 0
        self.time_s = 0.0  # = steps * dt_s (no accumulated round-off)
        self.progress = ProgressWindow(self.config.stuck_time_s, self.config.stuck_speed_mps)
        self.outcome = EpisodeOutcome.RUNNING
        lead = next((v for v in instance.vehicles if v.role == "lead"), None)
        self.lead_id: int | None = lead.vehicle_id if lead is not None else None
        self.collided_with: int | None = None  # id of the first vehicle the ego collided with
        # non-reactive traffic: the kinds of the collisions the ego was not at fault for
        self.contacts_not_at_fault: list[str] = []
        self.ego_memory = EgoMotionMemory()

    # --- what the planner sees ----------------------------------------------------------

    def ego_body(self) -> Body:
        e, c = self.ego, self.config
        return Body(e.s_m, e.d_m, e.speed_mps, c.ego_length_m, c.ego_width_m, e.lane)

    def ego_state(self) -> EgoState:
        e = self.ego
        return EgoState(e.s_m, e.d_m, e.speed_mps, e.accel_mps2, e.heading_rad)

    def sensed_agents(self) -> list[Agent]:
        """Vehicles within sensing range of the ego, as the planner's Agents (exact states,
        with the heading and lateral speed of a lane change in progress)."""
        t, c = self.traffic, self.config
        ds = t.s_m - self.ego.s_m
        keep = np.flatnonzero((ds <= c.sensing_ahead_m) & (ds >= -c.sensing_behind_m))
        heading_rad = t.heading_rad
        return [
            Agent(
                int(t.ids[i]),
                float(t.s_m[i]),
                float(t.d_m[i]),
                float(t.speed_mps[i]),
                float(t.length_m[i]),
                float(t.width_m[i]),
                float(heading_rad[i]),
                float(t.lateral_speed_mps[i]),
            )
            for i in keep
        ]

    @property
    def accepts_decisions(self) -> bool:
        """The ego is always the planner's to drive."""
        return True

    def scene(self) -> Scene:
        """The planner's input for the current state (core API: Scene.build)."""
        return Scene.build(self.ego_state(), self.sensed_agents(), self.road, self.mission)

    # --- stepping -----------------------------------------------------------------------

    def command(self, maneuver: Maneuver) -> bool:
        """Hand a decision to the ego's controller; True when it started a lane change."""
        return self.ego.command(maneuver)

    def step(self) -> EpisodeOutcome:
        """Advance the world by one ``dt_s`` and return the (possibly terminal) outcome."""
        if self.outcome.terminal:
            return self.outcome
        dt = self.config.dt_s
        obstacle = self.path_obstacle()
        ego_before = self.ego_body()  # traffic reacts to the ego's state at the start of the step
        self.ego.step(dt, obstacle)
        self.traffic.step(self.time_s, dt, ego_before)
        self.steps += 1
        self.time_s = self.steps * dt
        self.ego_memory.update(self.time_s, self.ego.accel_mps2, self.ego.changing_lane)
        self.outcome = self._check()
        return self.outcome

    # --- interaction helpers ------------------------------------------------------------

    def _in_path(self, margin_m: float) -> np.ndarray:
        t = self.traffic
        return (
            np.abs(t.d_m - self.ego.d_m) < 0.5 * (t.width_m + self.config.ego_width_m) + margin_m
        )

    def path_obstacle(self) -> PathObstacle | None:
        """Nearest obstacle ahead in the ego's path: a vehicle, or the end of the ego's lane."""
        t, e = self.traffic, self.ego
        best: PathObstacle | None = None
        if len(t):
            gap = t.s_m - e.s_m - 0.5 * (t.length_m + self.config.ego_length_m)
            ahead = np.flatnonzero(
                self._in_path(self.config.controller.aeb_lateral_margin_m) & (t.s_m > e.s_m)
            )
            if ahead.size:
                j = ahead[np.argmin(gap[ahead])]
                best = PathObstacle(float(gap[j]), float(t.speed_mps[j]), "vehicle")
        end_gap = self._lane_end_gap_m()
        if math.isfinite(end_gap) and (best is None or end_gap < best.gap_m):
            best = PathObstacle(end_gap, 0.0, "lane_end")
        return best

    def _lane_end_gap_m(self) -> float:
        """Gap from the ego's front to the end of the lane its centre is in (inf: no end)."""
        lane = self.road.lane_at_d(self.ego.d_m)
        end = self.road.lane_end_s_m(lane)
        if not math.isfinite(end):
            return math.inf
        if self.mission.kind is MissionKind.TURN_LEFT and lane == self.mission.target_lane:
            return math.inf  # the turn lane ends at the stop line, where the ego turns
        return end - self.ego.s_m - 0.5 * self.config.ego_length_m

    def min_ttc_s(self) -> float:
        """Smallest time-to-collision with a vehicle in the ego's path (ahead or behind), inf if
        none closes."""
        t, e = self.traffic, self.ego
        if len(t) == 0:
            return math.inf
        in_path = self._in_path(0.0)
        gap = np.abs(t.s_m - e.s_m) - 0.5 * (t.length_m + self.config.ego_length_m)
        closing = np.where(t.s_m > e.s_m, e.speed_mps - t.speed_mps, t.speed_mps - e.speed_mps)
        valid = in_path & (closing > 0.0) & (gap > 0.0)
        if not valid.any():
            return math.inf
        return float(np.min(gap[valid] / closing[valid]))

    def lead_position(self) -> tuple[float, float] | None:
        """(s, d) of the scenario's lead vehicle, None when it has left (turned)."""
        if self.lead_id is None:
            return None
        index = self.traffic.index_of(self.lead_id)
        if index is None:
            return None
        return float(self.traffic.s_m[index]), float(self.traffic.d_m[index])

    # --- episode-ending rules -----------------------------------------------------------

    def ego_in_lane(self, lane: int) -> bool:
        """The ego's box lies inside ``lane`` (up to ``mission_lane_tolerance_m``)."""
        if not 0 <= lane < self.road.lane_count:
            return False
        slack = (
            0.5 * (self.road.lanes[lane].width_m - self.config.ego_width_m)
            + self.config.mission_lane_tolerance_m
        )
        return abs(self.ego.d_m - self.road.lane_center_d_m(lane)) <= slack

    def _collided(self) -> bool:
        """The ego's box overlaps a vehicle's (the first one is remembered)."""
        t = self.traffic
        if len(t) == 0:
            return False
        ds = np.abs(t.s_m - self.ego.s_m)
        overlap = (ds < 0.5 * (t.length_m + self.config.ego_length_m)) & self._in_path(0.0)
        if overlap.any():
            self.collided_with = int(t.ids[np.flatnonzero(overlap)[0]])
            return True
        return False

    def reacts_to_ego(self, vehicle_id: int) -> bool:
        """Whether the vehicle reacts to the ego (``WorldConfig.traffic_reacts_to_ego``)."""
        return self.config.traffic_reacts_to_ego

    def other_since_lane_change_s(self, index: int) -> float:
        """[s] since traffic vehicle ``index`` last ended a lane change (0: changing now)."""
        t = self.traffic
        if t.lc_phase[index] != NO_LANE_CHANGE:
            return 0.0
        return self.time_s - float(t.last_change_end_s[index])

    def collision_fault(self) -> tuple[str, bool] | None:
        """(kind, ego at fault) of the ego's collision (:mod:`cormcts_ros.worlds.fault`), None
        when it has not collided (or the other vehicle has gone)."""
        if self.collided_with is None:
            return None
        t, e = self.traffic, self.ego
        hits = np.flatnonzero(t.ids == self.collided_with)
        if hits.size == 0:
            return None
        i = int(hits[0])
        ego = EgoAtImpact(
            e.s_m,
            e.d_m,
            e.lateral_speed_mps,
            e.changing_lane,
            self.ego_memory.hardest_braking_mps2(),
            self.ego_memory.since_lane_change_s(self.time_s),
            e.lc_to_d_m if e.changing_lane else None,
            self.ego_memory.since_lane_change_start_s(self.time_s),
        )
        other = OtherAtImpact(
            float(t.s_m[i]),
            float(t.d_m[i]),
            float(t.lateral_speed_mps[i]),
            self.reacts_to_ego(self.collided_with),
            self.other_since_lane_change_s(i),
        )
        return classify_collision(ego, other)

    def _mission_outcome(self) -> EpisodeOutcome:
        m, e = self.mission, self.ego
        if m.kind is MissionKind.TAKE_EXIT and m.target_lane is not None:
            if m.open_s_m <= e.s_m <= m.close_s_m and self.ego_in_lane(m.target_lane):
                return EpisodeOutcome.EXIT_TAKEN
            if e.s_m > m.close_s_m:
                return EpisodeOutcome.MISSED_EXIT
        if (
            m.kind is MissionKind.TURN_LEFT
            and m.target_lane is not None
            and self.road.intersection is not None
        ):
            if e.s_m + 0.5 * self.config.ego_length_m >= self.road.intersection.stop_line_s_m:
                return (
                    EpisodeOutcome.TURN_MADE
                    if self.ego_in_lane(m.target_lane)
                    else EpisodeOutcome.MISSED_TURN
                )
        return EpisodeOutcome.RUNNING

    def _off_road(self) -> bool:
        e = self.ego
        if not self.road.on_road(e.d_m):
            return True
        lane = self.road.lane_at_d(e.d_m)
        return not self.road.lane_exists(lane, e.s_m) or self._lane_end_gap_m() < 0.0

    def _collision_ends_episode(self) -> bool:
        """Rule 1 (module docstring): True on a collision that ends the episode."""
        while self._collided():
            if self.config.traffic_reacts_to_ego:
                return True
            fault = self.collision_fault()
            if fault is None or fault[1]:
                return True
            self.traffic.remove(self.collided_with)
            self.collided_with = None
            self.contacts_not_at_fault.append(fault[0])
        return False

    def _check(self) -> EpisodeOutcome:
        if self._collision_ends_episode():
            return EpisodeOutcome.COLLISION
        mission = self._mission_outcome()
        if mission.terminal:
            return mission
        if self._off_road():
            return EpisodeOutcome.OFF_ROAD
        if self.mission.kind is MissionKind.DRIVE_ON and self.ego.s_m >= self.instance.goal_s_m:
            return EpisodeOutcome.GOAL_REACHED
        if self.progress.update(self.time_s, self.ego.s_m) is not None:
            return EpisodeOutcome.STUCK
        if self.time_s >= self.instance.duration_s - 1e-9:
            return EpisodeOutcome.TIMEOUT
        return EpisodeOutcome.RUNNING
