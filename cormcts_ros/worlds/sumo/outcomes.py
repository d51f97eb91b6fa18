"""Episode outcomes judged from SUMO's state, and the per-episode result record.

Checked after every step, first one wins (docs/sumo.md, "Outcomes"):

- ``collision``: SUMO reports a collision involving the ego
  (``--collision.action warn`` keeps both vehicles, ``--collision.mingap-factor 0``
  counts only physical contact, junctions are checked too);
- ``teleport``: SUMO teleports the ego (it was jammed for ``--time-to-teleport``), or the
  ego left the simulation without reaching a decision;
- ``missed_exit`` / ``missed_turn``: the ego reached an edge that fails the mission (the
  main road past the exit, straight on / right at the intersection);
- ``exit_taken`` / ``turn_made``: the ego reached the mission edge (the ramp, the
  left-turn edge); ``goal_reached``: on a drive-on road it passed the goal station (50 m
  past the lane end; 500 m on open roads);
- ``stuck``: the ego made less than ``stuck_speed_mps * stuck_time_s`` of progress in the
  last ``stuck_time_s`` (our own detection; SUMO would only teleport it much later);
- ``timeout``: the time limit passed (open roads: a planner that never passes the lead).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cormcts_ros.worlds.outcome import EpisodeOutcome, ProgressWindow
from cormcts_ros.worlds.sumo.networks import SumoNetwork
from cormcts_ros.worlds.sumo.scenarios import (
    EGO_PLACEMENT_ID,
    VEHICLE_EMERGENCY_DECEL_MPS2,
    VEHICLE_LENGTH_M,
)

EGO_ID = EGO_PLACEMENT_ID
ERROR_OUTCOME = "error"  # the outcome of an episode that raised (reported, never hidden)


@dataclass(frozen=True)
class EpisodeResult:
    """What one episode produced (one row of episodes.jsonl)."""

    scenario: str
    planner: str
    seed: int
    nominal: bool
    outcome: str
    detail: str
    sim_time_s: float  # [s] simulated time until the outcome
    distance_m: float  # [m] along the road
    mean_speed_mps: float  # [m/s] distance / time
    lane_changes: int
    decisions: int
    plan_times_ms: tuple[float, ...]
    ego_collisions: int
    background_collisions: int
    background_teleports: int
    insertion_failures: int
    min_accel_mps2: float  # [m/s^2] hardest braking of the ego (emergency stops show here)
    final_edge: str
    final_s_m: float
    final_lane: int
    feature_s_m: float  # [m] requested lane end / diverge start / stop line
    wall_time_s: float
    maneuvers: dict[str, int] = field(default_factory=dict)
    # sha256 (16 hex) of the decisions: (time, executed, planner's, rule)
    decision_digest: str = ""
    # changeLane requests sent; more than lane_changes = SUMO waited for gaps
    lane_change_requests: int = 0
    # cormcts_ros.worlds.maneuver_metrics (lane changes = the ego crossing into another lane)
    lane_change_starts: int = 0
    lane_change_aborts: int = 0
    lane_change_reversals: int = 0
    speed_command_changes_per_min: float | None = None  # None: SUMO's own driver (no commands)
    max_abs_jerk_mps3: float = 0.0

    @property
    def success(self) -> bool:
        return self.outcome != ERROR_OUTCOME and EpisodeOutcome(self.outcome).success


@dataclass
class OutcomeMonitor:
    """Checks SUMO's state after every step; the first outcome ends the episode."""

    network: SumoNetwork
    stuck_time_s: float  # [s] window of the stuck test (<= 0: off)
    stuck_speed_mps: float  # [m/s] mean speed over the window below which the ego is stuck
    duration_s: float
    start_time_s: float
    progress: ProgressWindow = field(init=False)  # the stuck test
    background_collisions: set = field(default_factory=set)
    background_teleports: set = field(default_factory=set)
    ego_collisions: int = 0
    last_edge: str = ""

    def __post_init__(self) -> None:
        self.progress = ProgressWindow(self.stuck_time_s, self.stuck_speed_mps)

    def check(
        self,
        sim: Any,
        now_s: float,
        ego_present: bool,
        edge: str,
        s_m: float,
        lane: int,
        speed_mps: float,
        previous_s_m: float,
    ) -> tuple[EpisodeOutcome, str] | None:
        """The outcome after this step, or None; ``previous_s_m`` is the ego's station before
        it."""
        collision = self._collisions(sim)
        if collision:
            return EpisodeOutcome.COLLISION, collision
        teleports = set(sim.simulation.getStartingTeleportIDList())
        if EGO_ID in teleports:
            return (
                EpisodeOutcome.TELEPORT,
                f"SUMO teleported the ego from s={previous_s_m:.1f} m (jammed too long)",
            )
        self.background_teleports |= teleports
        if not ego_present:
            return self._vanished()
        self.last_edge = edge
        roles = self.network.roles
        if edge in roles.mission_edges:
            return self._done, f"reached {edge}"
        if edge in roles.miss_edges:
            return (
                self._missed,
                f"reached {edge} instead of {'/'.join(roles.mission_edges)} (lane {lane})",
            )
        if not self.network.has_decision_point and s_m >= self.network.goal_s_m:
            return (
                EpisodeOutcome.GOAL_REACHED,
                f"passed the goal s={self.network.goal_s_m:.0f} m in lane {lane}",
            )
        stuck = self._stuck(now_s, s_m, lane, speed_mps)
        if stuck:
            return EpisodeOutcome.STUCK, stuck
        if now_s - self.start_time_s >= self.duration_s - 1e-9:
            return EpisodeOutcome.TIMEOUT, f"time limit {self.duration_s:.0f} s at s={s_m:.1f} m"
        return None

    def _collisions(self, sim: Any) -> str:
        for c in sim.simulation.getCollisions():
            if EGO_ID in (c.collider, c.victim):
                self.ego_collisions += 1
                other = c.victim if c.collider == EGO_ID else c.collider
                role = "ran into" if c.collider == EGO_ID else "was hit by"
                return (
                    f"ego {role} {other} ({c.type}) on lane {c.lane} at lane position "
                    f"{c.pos:.1f} m"
                )
            self.background_collisions.add(tuple(sorted((c.collider, c.victim))))
        return ""

    @property
    def _done(self) -> EpisodeOutcome:
        return EpisodeOutcome.mission_done(self.network.mission.kind)

    @property
    def _missed(self) -> EpisodeOutcome:
        return EpisodeOutcome.mission_missed(self.network.mission.kind)

    def _vanished(self) -> tuple[EpisodeOutcome, str]:
        roles = self.network.roles
        if self.last_edge in roles.mission_edges:
            return self._done, f"arrived via {self.last_edge}"
        if self.last_edge in roles.miss_edges:
            return self._missed, f"arrived via {self.last_edge}"
        return (
            EpisodeOutcome.TELEPORT,
            f"the ego left the simulation on {self.last_edge!r} without an outcome",
        )

    def _stuck(self, now_s: float, s_m: float, lane: int, speed_mps: float) -> str:
        """Stuck (:class:`~cormcts_ros.worlds.outcome.ProgressWindow`): less than
        ``stuck_speed_mps * stuck_time_s`` of progress in the last ``stuck_time_s``."""
        progress_m = self.progress.update(now_s, s_m)
        if progress_m is None:
            return ""
        road = self.network.road_at(s_m)
        end = road.lane_end_s_m(lane) if 0 <= lane < road.lane_count else math.inf
        where = (
            f", {end - s_m - 0.5 * VEHICLE_LENGTH_M:.1f} m before the end of lane {lane}"
            if math.isfinite(end)
            else ""
        )
        return (
            f"{progress_m:.1f} m of progress in {self.stuck_time_s:.0f} s, at s={s_m:.1f} m in "
            f"lane {lane}{where}"
        )

    def note_hard_stop(self, detail: str, min_accel_mps2: float) -> str:
        """Say so when SUMO stopped the ego harder than a car can brake (it drove into a lane
        end)."""
        if min_accel_mps2 < -VEHICLE_EMERGENCY_DECEL_MPS2 - 0.5:
            return (
                f"{detail}; SUMO stopped the ego at {min_accel_mps2:.0f} m/s^2 (a crash into the "
                f"lane end)"
            )
        return detail
