"""Who drives the ego in a SUMO episode.

- Our planners (``cor_mp``, ``cor_mcts``, ``cor_mcts_no_pruning``) through
  :func:`cormcts_ros.planner.make_planner`, seeded per episode.
- ``idm_mobil``: the IDM + MOBIL reference driver of the closed-loop evaluation
  (``cormcts_ros/worlds/sim/idm_mobil_planner.py``), imported only when asked for.
- ``sumo_driver``: SUMO's own Krauss + LC2013 model drives the ego on the mission's
  route (the "human" reference); no maneuvers are sent.
- Scripted policies, some deliberately bad, so tests can prove that the harness detects
  every failure kind: ``scripted_keep_lane`` (follows its leader, never changes lane: a
  sensible, timid driver), ``scripted_always_left`` (overtakes into the left lane and stays:
  stuck at a lane end, misses the exit), ``scripted_always_right`` (leaves the left-turn
  lane: misses the turn), ``scripted_ram`` (always accelerates: rear-ends the lead),
  ``scripted_stop`` (stops and stands: stuck, and teleported by SUMO when stuck detection
  is off).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from cormcts_ros.planner import PLANNER_NAMES, Maneuver, PlannerConfig, Scene, make_planner
from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.supervisor import SupervisorConfig, TacticalSupervisor

SUMO_DRIVER = "sumo_driver"
IDM_MOBIL = "idm_mobil"
IDM_MOBIL_MODULE = "cormcts_ros.worlds.sim.idm_mobil_planner"

# scripted follower thresholds (bumper-to-bumper gap to the leader in the ego's lane)
FOLLOW_STOP_GAP_M = 2.0  # [m] + FOLLOW_STOP_HEADWAY_S * v: brake hard below this
FOLLOW_STOP_HEADWAY_S = 0.5  # [s]
FOLLOW_MIN_GAP_M = 5.0  # [m] + FOLLOW_HEADWAY_S * v: decelerate below this when closing in
FOLLOW_HEADWAY_S = 1.5  # [s]
FOLLOW_FREE_GAP_M = 10.0  # [m] + FOLLOW_FREE_HEADWAY_S * v: accelerate above this
FOLLOW_FREE_HEADWAY_S = 2.5  # [s]


class Policy(Protocol):
    """Something that picks a maneuver from the scene (or lets SUMO drive)."""

    name: str
    drives_ego: bool  # False: SUMO's own model drives the ego, decide() is never called

    def decide(self, scene: Scene, now_s: float | None = None) -> tuple[Maneuver, float]:
        """(maneuver, planning time [s]) for this scene at simulation time ``now_s`` [s]."""


@dataclass
class PlannerPolicy:
    """One of our planners behind the Policy interface, optionally through the supervisor.

    With ``supervisor`` every decision goes through the core's :class:`TacticalSupervisor`
    (lane-change commitment / abort, RSS gate, hold time, hysteresis, stuck recovery), as
    the planner node runs it by default; the planning time reported is the planner's.
    """

    name: str
    planner: object
    drives_ego: bool = True
    supervisor: TacticalSupervisor | None = None

    def decide(self, scene: Scene, now_s: float | None = None) -> tuple[Maneuver, float]:
        decision = self.planner.plan(scene, now_s=now_s)  # type: ignore[attr-defined]
        maneuver = decision.maneuver
        if self.supervisor is not None:
            maneuver = self.supervisor.step(scene, decision, 0.0 if now_s is None else now_s).maneuver
        return maneuver, float(decision.elapsed_s)


@dataclass
class SumoDriverPolicy:
    """SUMO's own driver model on the mission route."""

    name: str = SUMO_DRIVER
    drives_ego: bool = False

    def decide(self, scene: Scene, now_s: float | None = None) -> tuple[Maneuver, float]:  # pragma: no cover - never called
        raise RuntimeError("sumo_driver does not decide: SUMO drives the ego")


@dataclass
class ScriptedPolicy:
    """A fixed rule from the scene to a maneuver (test policies)."""

    name: str
    rule: Callable[[Scene], Maneuver]
    drives_ego: bool = True

    def decide(self, scene: Scene, now_s: float | None = None) -> tuple[Maneuver, float]:
        start = time.perf_counter()
        maneuver = self.rule(scene)
        return maneuver, time.perf_counter() - start


def leader_gap_m(scene: Scene) -> tuple[float, float]:
    """(bumper gap [m], speed [m/s]) of the nearest agent ahead in the ego's lane; (inf, 0) if none."""
    ego, agents, road = scene.ego, scene.agents, scene.road
    if len(agents) == 0:
        return float("inf"), 0.0
    lane = road.lane_at_d(ego.d_m)
    same = road.lane_index_array(agents.d_m) == lane
    ahead = same & (agents.s_m > ego.s_m)
    if not ahead.any():
        return float("inf"), 0.0
    gaps = np.where(ahead, agents.s_m - ego.s_m - 0.5 * (agents.length_m + 4.5), np.inf)
    j = int(np.argmin(gaps))
    return float(gaps[j]), float(agents.speed_mps[j])


def follow_rule(scene: Scene) -> Maneuver:
    """Keep the lane, follow the leader with a time headway (a sensible, timid driver)."""
    gap, lead_speed = leader_gap_m(scene)
    v = scene.ego.speed_mps
    if gap < FOLLOW_STOP_GAP_M + FOLLOW_STOP_HEADWAY_S * v:
        return Maneuver.STOP
    if gap < FOLLOW_MIN_GAP_M + FOLLOW_HEADWAY_S * v and v > lead_speed:
        return Maneuver.KEEP_LANE_DECELERATE
    if gap > FOLLOW_FREE_GAP_M + FOLLOW_FREE_HEADWAY_S * v or v < lead_speed:
        return Maneuver.KEEP_LANE_ACCELERATE
    return Maneuver.KEEP_LANE_SAME_SPEED


def _change_then_follow(offset: int) -> Callable[[Scene], Maneuver]:
    def rule(scene: Scene) -> Maneuver:
        road, ego = scene.road, scene.ego
        lane = road.lane_at_d(ego.d_m)
        target = lane + offset
        if road.lane_exists(target, ego.s_m):
            return Maneuver.CHANGE_LANE_LEFT if offset > 0 else Maneuver.CHANGE_LANE_RIGHT
        return Maneuver.KEEP_LANE_ACCELERATE
    return rule


SCRIPTED_RULES: dict[str, Callable[[Scene], Maneuver]] = {
    "scripted_keep_lane": follow_rule,
    "scripted_always_left": _change_then_follow(+1),
    "scripted_always_right": _change_then_follow(-1),
    "scripted_ram": lambda scene: Maneuver.KEEP_LANE_ACCELERATE,
    "scripted_stop": lambda scene: Maneuver.STOP,
}

POLICY_NAMES: tuple[str, ...] = PLANNER_NAMES + (IDM_MOBIL, SUMO_DRIVER) + tuple(SCRIPTED_RULES)


def idm_mobil_available() -> bool:
    """True when the IDM + MOBIL reference driver module exists in this tree."""
    try:
        return importlib.util.find_spec(IDM_MOBIL_MODULE) is not None
    except ModuleNotFoundError:  # no cormcts_ros.worlds.sim package at all
        return False


def _make_idm_mobil() -> object:
    """Build the IDM + MOBIL driver with its own defaults; it offers ``plan(scene) -> Decision``."""
    if not idm_mobil_available():
        raise ConfigError(f"planner: idm_mobil needs {IDM_MOBIL_MODULE} (not present in this tree)")
    module = importlib.import_module(IDM_MOBIL_MODULE)
    return module.IdmMobilPlanner()


def make_policy(name: str, seed: int = 0, config: PlannerConfig | None = None, supervised: bool = False) -> Policy:
    """The policy called ``name``; planners get ``search.seed = seed``.

    ``supervised``: our planners and idm_mobil decide through a fresh
    :class:`TacticalSupervisor` with its default rules (the other policies ignore it).
    """
    config = config or PlannerConfig()
    config = dataclasses.replace(config, search=dataclasses.replace(config.search, seed=int(seed) % (2 ** 31)))
    supervisor = TacticalSupervisor(SupervisorConfig(), config.vehicle.length_m) if supervised else None
    if name in PLANNER_NAMES:
        return PlannerPolicy(name, make_planner(name, config), supervisor=supervisor)
    if name == IDM_MOBIL:
        return PlannerPolicy(name, _make_idm_mobil(), supervisor=supervisor)
    if name == SUMO_DRIVER:
        return SumoDriverPolicy()
    if name in SCRIPTED_RULES:
        return ScriptedPolicy(name, SCRIPTED_RULES[name])
    raise ConfigError(f"planner: unknown policy {name!r} (known: {', '.join(POLICY_NAMES)})")
