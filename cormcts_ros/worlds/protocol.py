"""The one interface every world offers to an episode (:func:`.episode.drive`)."""

from __future__ import annotations

from typing import Protocol

from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.scene import Scene
from cormcts_ros.worlds.outcome import EpisodeOutcome


class World(Protocol):
    """A closed-loop world a planner drives: what it sees, what it commands, time steps.

    Implemented by the own simulator (:class:`.sim.world.World`), SUMO
    (:class:`.sumo.harness.SumoEpisode`) and the fake world behind the fake perception
    node (:class:`.fake_world.FakeWorld`).
    """

    @property
    def time_s(self) -> float:
        """World time since the episode began [s]."""

    @property
    def accepts_decisions(self) -> bool:
        """Whether the ego is under the planner's control (SUMO hands the last metres to its own
        model)."""

    def scene(self) -> Scene:
        """The planner's input now, in road coordinates."""

    def command(self, maneuver: Maneuver) -> bool:
        """Hand a decision to the ego's executor; True when it started a lane change with it."""

    def step(self) -> EpisodeOutcome:
        """Advance one world step; the outcome, RUNNING until the episode ends."""
