"""Run one closed-loop episode in the own world: a world and a planner, replanning at a fixed rate.

The loop is :func:`cormcts_ros.worlds.episode.drive` (the same in every world): every
``1 / replan_rate_hz`` seconds of world time the planner gets the scene built from the
world (``World.scene``: the core's ``Scene.build``) and its decision goes to the ego's
controller; a supervised planner (:mod:`cormcts_ros.planner.supervised`) brings its
supervisor. This module adds the own world's configuration and its trace of the ego at
every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.protocol import Planner
from cormcts_ros.planner.supervised import is_supervised
from cormcts_ros.worlds.episode import PlanRecord, drive
from cormcts_ros.worlds.outcome import EpisodeOutcome
from cormcts_ros.worlds.scenario import ScenarioInstance
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.world import World


@dataclass(frozen=True)
class EpisodeConfig:
    """How an episode is run (the world itself is configured by :class:`WorldConfig`)."""

    replan_rate_hz: float = 5.0  # [Hz] planner calls per second of world time
    # [s] passed to plan(); None: the planner's configured budget
    time_budget_s: float | None = None

    def __post_init__(self) -> None:
        if not (
            isinstance(self.replan_rate_hz, (int, float))
            and math.isfinite(self.replan_rate_hz)
            and 0.1 <= self.replan_rate_hz <= 100.0
        ):
            raise ConfigError(
                f"episode.replan_rate_hz: must be in [0.1, 100] Hz, got {self.replan_rate_hz!r}"
            )
        if self.time_budget_s is not None and not (
            math.isfinite(self.time_budget_s) and 0.0 < self.time_budget_s <= 1.0
        ):
            raise ConfigError(
                f"episode.time_budget_s: must be in (0, 1] s, got {self.time_budget_s!r}"
            )

    def replan_every_steps(self, dt_s: float) -> int:
        """World steps between planner calls; the rate must be a whole number of steps."""
        steps = 1.0 / (self.replan_rate_hz * dt_s)
        if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6:
            raise ConfigError(
                f"episode.replan_rate_hz: {self.replan_rate_hz} Hz is not a whole number of "
                f"world steps of {dt_s} s"
            )
        return int(round(steps))


@dataclass
class Trace:
    """The ego (and the scenario's lead) at every world step, starting at t = 0."""

    time_s: list[float] = field(default_factory=list)
    s_m: list[float] = field(default_factory=list)
    d_m: list[float] = field(default_factory=list)
    speed_mps: list[float] = field(default_factory=list)
    accel_mps2: list[float] = field(default_factory=list)
    lane: list[int] = field(default_factory=list)  # the controller's reference lane
    maneuver: list[int] = field(default_factory=list)  # the decision being executed
    aeb: list[bool] = field(default_factory=list)
    ttc_s: list[float] = field(default_factory=list)
    lead_s_m: list[float] = field(default_factory=list)  # nan when there is no lead (any more)
    lead_d_m: list[float] = field(default_factory=list)

    def record(self, world: World) -> None:
        e = world.ego
        self.time_s.append(world.time_s)
        self.s_m.append(e.s_m)
        self.d_m.append(e.d_m)
        self.speed_mps.append(e.speed_mps)
        self.accel_mps2.append(e.accel_mps2)
        self.lane.append(e.lane)
        self.maneuver.append(int(e.maneuver))
        self.aeb.append(e.aeb_active)
        self.ttc_s.append(world.min_ttc_s())
        lead = world.lead_position()
        self.lead_s_m.append(lead[0] if lead else math.nan)
        self.lead_d_m.append(lead[1] if lead else math.nan)

    def as_dict(self) -> dict[str, list]:
        """JSON-ready columns (nan/inf become None)."""

        def clean(values: list) -> list:
            return [None if isinstance(x, float) and not math.isfinite(x) else x for x in values]

        return {name: clean(getattr(self, name)) for name in self.__dataclass_fields__}


@dataclass
class EpisodeRun:
    """Everything an episode produced."""

    instance: ScenarioInstance
    planner: str
    outcome: EpisodeOutcome
    trace: Trace
    plans: list[PlanRecord]
    lane_changes: int
    aeb_interventions: int
    aeb_time_s: float
    traffic_collisions: int
    duration_s: float  # world time when the episode ended
    lane_change_aborts: int = 0  # running lane changes the controller reversed
    supervised: bool = False  # the planner was a supervised planner
    # a collision's kind and whether the ego was at fault (cormcts_ros.worlds.fault)
    collision_kind: str | None = None
    at_fault: bool | None = None
    # non-reactive traffic: kinds of the collisions the ego was not at fault for (they go on)
    contacts_not_at_fault: tuple[str, ...] = ()


def run_episode(
    instance: ScenarioInstance,
    planner: Planner,
    episode: EpisodeConfig | None = None,
    world_config: WorldConfig | None = None,
    rng: np.random.Generator | None = None,
    observer: Callable[[World], None] | None = None,
) -> EpisodeRun:
    """Run ``planner`` closed loop on ``instance`` until an ending rule fires (``observer``:
    :func:`drive_world`)."""
    return drive_world(World(instance, world_config, rng), instance, planner, episode, observer)


def drive_world(
    world: World,
    instance: ScenarioInstance,
    planner: Planner,
    episode: EpisodeConfig | None,
    observer: Callable[[World], None] | None = None,
) -> EpisodeRun:
    """Drive ``planner`` in ``world`` (the own world or one built on it) until an ending rule
    fires; the run as every world built on the own world reports it. ``observer`` sees the
    world before every step (after the step's decision), e.g. to print a trace."""
    episode = episode or EpisodeConfig()
    every = episode.replan_every_steps(world.config.dt_s)
    trace = Trace()

    def before_step(w: World) -> None:
        trace.record(w)
        if observer is not None:
            observer(w)

    outcome, plans = drive(world, planner, every, episode.time_budget_s, before_step)
    trace.record(world)
    e = world.ego
    kind, at_fault = world.collision_fault() or (None, None)
    return EpisodeRun(
        instance,
        getattr(planner, "name", type(planner).__name__),
        outcome,
        trace,
        plans,
        e.lane_changes_started,
        e.aeb_interventions,
        e.aeb_time_s,
        world.traffic.traffic_collisions,
        world.time_s,
        e.lane_change_aborts,
        is_supervised(planner),
        kind,
        at_fault,
        tuple(world.contacts_not_at_fault),
    )
