"""Tactical supervisor: the planner's decision made fit for a vehicle.

Every planning cycle, :class:`TacticalSupervisor` takes the planner's decision and
applies, in order:

1. **Lane-change commitment** — once a lane change has started it is carried on until the
   ego is inside the target lane: the planner's keep-lane choices pass (every executor
   continues a started change under them, at the speed they ask for), and a planner's
   opposite lane change becomes its best keep-lane maneuver; the change is *aborted* (the
   opposite lane change is commanded, back to the origin lane) when the safety gate finds
   the target gap unsafe before the ego's centre has crossed the lane boundary. An
   executor that cannot reverse a started change (SUMO) completes it anyway; the abort
   then ends in the target lane instead of commanding a new change back, at the lane
   change's acceleration, toward the slow vehicle the ego pulled out from.
2. **Safety gate** — a new lane change must pass the planner's gap model on the current
   scene (:mod:`safety_gate`, :mod:`gap_acceptance`); otherwise the best safe maneuver
   replaces it. A running change is aborted only when the gap fails the committed model
   (no reaction time or time gap left to cover: :func:`.safety_gate.committed_gap_config`).
3. **Margin and hold times** — a new lane change must beat the best keep-lane maneuver by
   ``lane_change_margin`` in U/m (no weaving on near-equal values), none starts within
   ``lane_change_hold_s`` after one ended, and none back the way the last one came within
   ``return_hold_s`` after that one started (A -> B -> A), unless waiting would leave the
   ego too little road: its lane ends, or the mission lane's window closes, within what it
   covers in the hold left plus ``return_hold_reserve_m``.
4. **Hysteresis** — the previous maneuver is kept unless the new one is better by more
   than ``hysteresis`` in U/m (both must be feasible); never when the new one brakes
   harder (``BRAKING_ORDER``): hysteresis is for comfort, and held-back braking can run
   the ego into the vehicle ahead; never while the ego stands (slower than
   ``stuck_speed_mps``): near-equal values of standing and driving off must not keep it
   standing.
5. **Stuck recovery** (checked before 2-4) — standing (slower than ``stuck_speed_mps``) for
   more than ``stuck_time_s`` with the ego's lane ending within ``stuck_lane_end_m``
   triggers a lane change toward the continuing lane as soon as the gap passes the
   committed gap model (a zipper merge from standstill).

The supervisor is pure Python (no ROS) and deterministic; it keeps the little state the
rules need (the running lane change, the hold timer, the stuck timer, the last output).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cormcts_ros.planner.config import ConfigError, GapAcceptanceConfig, PlannerConfig
from cormcts_ros.planner.decision import Decision
from cormcts_ros.planner.maneuvers import KEEP_LANE_MANEUVERS, Maneuver
from cormcts_ros.planner.safety_gate import (
    GateResult,
    SafetyGateConfig,
    check_lane_change,
    committed_gap_config,
)
from cormcts_ros.planner.scene import Scene

LANE_CHANGE_COMPLETE_M = 0.3  # [m] within this of the target centre a lane change is complete
# the rules of a SupervisedDecision other than "planner" and "fallback" (the planner's own
# choice): the ones the evaluation counts, in the order its tables show them
OVERRIDE_RULES: tuple[str, ...] = (
    "gate",
    "abort",
    "margin",
    "hold",
    "return_hold",
    "hysteresis",
    "recovery",
    "commit",
)


# keep-lane maneuvers from the least to the most braking (hysteresis never delays braking)
BRAKING_ORDER = {
    Maneuver.KEEP_LANE_ACCELERATE: 0,
    Maneuver.KEEP_LANE_SAME_SPEED: 1,
    Maneuver.KEEP_LANE_DECELERATE: 2,
    Maneuver.STOP: 3,
}


@dataclass(frozen=True)
class SupervisorConfig:
    """Parameters of the supervisor rules (docs/ros_interface.md, "Supervisor")."""

    gate: SafetyGateConfig = field(default_factory=SafetyGateConfig)
    commit_lane_changes: bool = True
    lane_change_hold_s: float = 3.0  # [s] no new lane change this long after one ended
    hysteresis: float = 0.02  # [-] U/m margin a new maneuver needs to replace the held one
    # [-] U/m a new lane change must win by over the best keep-lane maneuver (a lane change
    # costs the others a reaction and the ego a risk the values do not carry; 0 = off)
    lane_change_margin: float = 0.02
    # [s] no lane change back the way the last one came this long after that one started: an
    # opposite change within 10 s counts as a reversal (docs/evaluation.md, "Metrics"), so a
    # pass returns after it, and a change is not undone on second thoughts (0 = off)
    return_hold_s: float = 10.5
    # [m] ... unless the ego's lane ends, or the window of the mission lane it returns to
    # closes, within this plus what it covers in the hold left
    return_hold_reserve_m: float = 50.0
    stuck_speed_mps: float = 1.0  # [m/s] slower than this counts as standing
    stuck_time_s: float = 3.0  # [s] standing this long counts as stuck
    # [m] stuck recovery applies when the ego's lane ends this close
    stuck_lane_end_m: float = 30.0

    def __post_init__(self) -> None:
        for name in (
            "lane_change_hold_s",
            "hysteresis",
            "lane_change_margin",
            "return_hold_s",
            "return_hold_reserve_m",
            "stuck_speed_mps",
            "stuck_time_s",
            "stuck_lane_end_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(
                    f"supervisor.{name}: must be a finite number >= 0, got {value!r}"
                )
        if not isinstance(self.commit_lane_changes, bool):
            raise ConfigError("supervisor.commit_lane_changes: must be a boolean")


@dataclass(frozen=True)
class SupervisedDecision:
    """What to command this cycle, and why it may differ from the planner's choice."""

    maneuver: Maneuver
    decision: Decision
    rule: str  # "planner", "fallback" or one of OVERRIDE_RULES
    reason: str
    gate: GateResult | None = None
    lane_change_active: bool = False
    stuck: bool = False


@dataclass
class _LaneChange:
    origin_lane: int
    target_lane: int
    maneuver: Maneuver
    aborted: bool = False


class TacticalSupervisor:
    """Stateful filter between the planner and the vehicle (one per ego)."""

    def __init__(
        self, config: SupervisorConfig | None = None, planner_config: PlannerConfig | None = None
    ) -> None:
        """``planner_config`` gives the gap model and the ego's size (the planner's, so the gate
        and the search judge gaps alike)."""
        self.config = config or SupervisorConfig()
        self.planner_config = planner_config or PlannerConfig()
        self._lane_change: _LaneChange | None = None
        self._hold_until_s = -math.inf
        # (time [s], lane offset) of the start of the last lane change commanded
        self._last_start: tuple[float, int] | None = None
        self._standing_since_s: float | None = None
        self._last: Maneuver | None = None

    def reset(self) -> None:
        """Forget all state (new episode, or inputs lost for long)."""
        self.__init__(self.config, self.planner_config)  # type: ignore[misc]

    @property
    def lane_change_active(self) -> bool:
        return self._lane_change is not None

    def step(self, scene: Scene, decision: Decision, now_s: float) -> SupervisedDecision:
        """The maneuver to command at time ``now_s`` [s] given the planner's ``decision``."""
        self._track_lane_change(scene, now_s)
        stuck = self._track_standing(scene, now_s)
        out = self._choose(scene, decision, now_s, stuck)
        self._remember(scene, out, now_s)
        return out

    # --- state tracking -------------------------------------------------------------------

    def _track_lane_change(self, scene: Scene, now_s: float) -> None:
        change = self._lane_change
        if change is None:
            return
        road, ego = scene.road, scene.ego

        def centred(lane: int) -> bool:
            return (
                0 <= lane < road.lane_count
                and abs(ego.d_m - road.lane_center_d_m(lane)) < LANE_CHANGE_COMPLETE_M
            )

        goal = change.origin_lane if change.aborted else change.target_lane
        # An aborted change that arrives in the target lane was completed by an executor that
        # cannot reverse a started change (SUMO): it is over; returning now would be a new
        # lane change, into whatever made the abort necessary.
        if centred(goal) or (change.aborted and centred(change.target_lane)):
            self._lane_change = None
            self._hold_until_s = now_s + self.config.lane_change_hold_s

    def _track_standing(self, scene: Scene, now_s: float) -> bool:
        if scene.ego.speed_mps < self.config.stuck_speed_mps:
            if self._standing_since_s is None:
                self._standing_since_s = now_s
            return now_s - self._standing_since_s >= self.config.stuck_time_s
        self._standing_since_s = None
        return False

    def _remember(self, scene: Scene, out: SupervisedDecision, now_s: float) -> None:
        self._last = out.maneuver
        if out.maneuver.is_lane_change and self._lane_change is None:
            self._last_start = (now_s, out.maneuver.lane_offset)
            origin = scene.road.lane_at_d(scene.ego.d_m)
            self._lane_change = _LaneChange(
                origin, origin + out.maneuver.lane_offset, out.maneuver
            )

    # --- rules ----------------------------------------------------------------------------

    def _choose(
        self, scene: Scene, decision: Decision, now_s: float, stuck: bool
    ) -> SupervisedDecision:
        cfg = self.config
        change = self._lane_change
        if change is not None and cfg.commit_lane_changes:
            return self._continue_lane_change(scene, decision, change, stuck)
        wanted = decision.maneuver
        if stuck:
            recovery = self._recovery(scene, decision)
            if recovery is not None:
                return recovery
        if wanted.is_lane_change:
            keep = self._keep_lane_within_margin(decision)
            if keep is not None:
                return SupervisedDecision(
                    keep,
                    decision,
                    "margin",
                    f"{wanted.name} not better than {keep.name} by more than "
                    f"{cfg.lane_change_margin:.3f}",
                    stuck=stuck,
                )
            if 0.0 < self._hold_until_s - now_s <= cfg.lane_change_hold_s:  # not after a jump back
                alt = self._best(decision, lambda m: not m.is_lane_change)
                return SupervisedDecision(
                    alt,
                    decision,
                    "hold",
                    f"{wanted.name} held back: {self._hold_until_s - now_s:.1f} s of the "
                    f"post-lane-change hold left",
                    stuck=stuck,
                )
            held_s = self._return_held_s(scene, wanted, now_s)
            if held_s > 0.0:
                alt = self._best(decision, lambda m: not m.is_lane_change)
                return SupervisedDecision(
                    alt,
                    decision,
                    "return_hold",
                    f"{wanted.name} held back: {held_s:.1f} s of the return hold left",
                    stuck=stuck,
                )
            gate = self._gate(scene, wanted)
            if not gate.safe:
                alt = self._best_safe(scene, decision, exclude=wanted)
                return SupervisedDecision(
                    alt,
                    decision,
                    "gate",
                    f"{wanted.name} unsafe ({gate.reason})",
                    gate,
                    stuck=stuck,
                )
            return SupervisedDecision(
                wanted, decision, "planner", decision.reason, gate, stuck=stuck
            )
        held = self._hysteresis(decision, scene.ego.speed_mps)
        if held is not None:
            return SupervisedDecision(
                held,
                decision,
                "hysteresis",
                f"kept {held.name}: {wanted.name} is not better by more than {cfg.hysteresis:.3f}",
                stuck=stuck,
            )
        return SupervisedDecision(
            wanted,
            decision,
            "fallback" if decision.fallback else "planner",
            decision.reason,
            stuck=stuck,
        )

    def _return_held_s(self, scene: Scene, wanted: Maneuver, now_s: float) -> float:
        """Seconds of the return hold left for ``wanted`` (0: not held; rule 3)."""
        last = self._last_start
        cfg = self.config
        if last is None or wanted.lane_offset != -last[1]:
            return 0.0
        left_s = last[0] + cfg.return_hold_s - now_s
        if not 0.0 < left_s <= cfg.return_hold_s:
            return 0.0  # over, or the clock went back past the last start
        road, ego, mission = scene.road, scene.ego, scene.mission
        reach_m = ego.s_m + max(ego.speed_mps, 0.0) * left_s + cfg.return_hold_reserve_m
        lane = road.lane_at_d(ego.d_m)
        if road.lane_end_s_m(lane) <= reach_m:
            return 0.0  # the ego's lane ends: it has to go
        if lane + wanted.lane_offset == mission.target_lane and mission.close_s_m <= reach_m:
            return 0.0  # the mission lane's window closes
        return left_s

    def _continue_lane_change(
        self, scene: Scene, decision: Decision, change: _LaneChange, stuck: bool
    ) -> SupervisedDecision:
        if change.aborted:
            back = (
                Maneuver.CHANGE_LANE_LEFT
                if change.maneuver is Maneuver.CHANGE_LANE_RIGHT
                else Maneuver.CHANGE_LANE_RIGHT
            )
            return SupervisedDecision(
                back,
                decision,
                "abort",
                "returning to the origin lane",
                lane_change_active=True,
                stuck=stuck,
            )
        gate = self._gate(
            scene,
            change.maneuver,
            target_lane=change.target_lane,
            gap=committed_gap_config(self.planner_config.gap),
        )
        road = scene.road
        both_exist = all(
            0 <= lane < road.lane_count for lane in (change.origin_lane, change.target_lane)
        )
        boundary_d = (
            0.5
            * (road.lane_center_d_m(change.origin_lane) + road.lane_center_d_m(change.target_lane))
            if both_exist
            else math.inf
        )
        crossed = (scene.ego.d_m - boundary_d) * change.maneuver.lane_offset > 0.0
        if not gate.safe and not crossed:
            change.aborted = True
            back = (
                Maneuver.CHANGE_LANE_LEFT
                if change.maneuver is Maneuver.CHANGE_LANE_RIGHT
                else Maneuver.CHANGE_LANE_RIGHT
            )
            return SupervisedDecision(
                back,
                decision,
                "abort",
                f"{change.maneuver.name} aborted ({gate.reason})",
                gate,
                lane_change_active=True,
                stuck=stuck,
            )
        wanted = decision.maneuver
        if wanted is change.maneuver or not wanted.is_lane_change:
            maneuver = wanted  # continues the change, at the speed the planner asks for
        else:
            maneuver = self._best(decision, lambda m: not m.is_lane_change)
        return SupervisedDecision(
            maneuver,
            decision,
            "commit",
            f"{change.maneuver.name} in progress",
            gate,
            lane_change_active=True,
            stuck=stuck,
        )

    def _keep_lane_within_margin(self, decision: Decision) -> Maneuver | None:
        """The best keep-lane maneuver when the planner's lane change does not beat it by
        ``lane_change_margin`` (None: the lane change wins, or nothing to keep)."""
        margin = self.config.lane_change_margin
        if margin <= 0.0:
            return None
        keeps = [
            v
            for v in decision.values
            if v.feasible and v.visits > 0 and not v.terminal and not v.maneuver.is_lane_change
        ]
        if not keeps:
            return None
        best = max(keeps, key=lambda v: (v.mean_value, -int(v.maneuver)))
        if decision.value_of(decision.maneuver).mean_value - best.mean_value <= margin:
            return best.maneuver
        return None

    def _hysteresis(self, decision: Decision, speed_mps: float) -> Maneuver | None:
        last = self._last
        if (
            last is None
            or last is decision.maneuver
            or last.is_lane_change
            or decision.maneuver.is_lane_change
            or speed_mps < self.config.stuck_speed_mps
        ):
            return None  # standing: a held command would keep the ego standing
        if BRAKING_ORDER.get(decision.maneuver, 0) > BRAKING_ORDER.get(last, 0):
            # never hold back harder braking: hysteresis is for comfort, not against caution
            return None
        held, new = decision.value_of(last), decision.value_of(decision.maneuver)
        if not held.feasible or held.terminal or held.visits == 0:
            return None
        if new.mean_value - held.mean_value <= self.config.hysteresis:
            return last
        return None

    def _recovery(self, scene: Scene, decision: Decision) -> SupervisedDecision | None:
        road, ego = scene.road, scene.ego
        lane = road.lane_at_d(ego.d_m)
        lane_end = road.lane_end_s_m(lane)
        mission = scene.mission
        if mission.target_lane == lane or lane_end - ego.s_m > self.config.stuck_lane_end_m:
            return None
        other = road.continuing_lane_toward(lane, ego.s_m)
        if other is None:
            return None
        maneuver = Maneuver.CHANGE_LANE_LEFT if other > lane else Maneuver.CHANGE_LANE_RIGHT
        # standing at a lane end, the ego is seen by everyone: the committed model (zipper merge)
        gate = self._gate(scene, maneuver, gap=committed_gap_config(self.planner_config.gap))
        if not gate.safe:
            return None
        return SupervisedDecision(
            maneuver,
            decision,
            "recovery",
            f"stuck at the end of lane {lane}: {maneuver.name} into a safe gap",
            gate,
            stuck=True,
        )

    @staticmethod
    def _best(decision: Decision, allowed) -> Maneuver:
        candidates = [
            v for v in decision.values if v.feasible and v.visits > 0 and allowed(v.maneuver)
        ]
        if candidates:
            return max(candidates, key=lambda v: (v.mean_value, -int(v.maneuver))).maneuver
        feasible = [v.maneuver for v in decision.values if v.feasible and allowed(v.maneuver)]
        if Maneuver.KEEP_LANE_SAME_SPEED in feasible:
            return Maneuver.KEEP_LANE_SAME_SPEED
        return feasible[0] if feasible else Maneuver.STOP

    def _best_safe(self, scene: Scene, decision: Decision, exclude: Maneuver) -> Maneuver:
        def allowed(m: Maneuver) -> bool:
            if m is exclude:
                return False
            if m in KEEP_LANE_MANEUVERS or m is Maneuver.STOP:
                return True
            return self._gate(scene, m).safe

        return self._best(decision, allowed)

    def _gate(
        self,
        scene: Scene,
        maneuver: Maneuver,
        target_lane: int | None = None,
        gap: GapAcceptanceConfig | None = None,
    ) -> GateResult:
        """The gap model's verdict (:func:`.safety_gate.check_lane_change`), unless disabled."""
        if not self.config.gate.enabled:
            lane = scene.road.lane_at_d(scene.ego.d_m) + maneuver.lane_offset
            return GateResult(
                True, lane if target_lane is None else target_lane, reason="gate disabled"
            )
        return check_lane_change(scene, maneuver, self.planner_config, target_lane, gap)
