"""How an episode ends, in every world (own sim, SUMO, the fake world)."""

from __future__ import annotations

import enum

from cormcts_ros.planner.scene import MissionKind


class EpisodeOutcome(str, enum.Enum):
    """How an episode ended (``running`` while it has not)."""

    RUNNING = "running"
    GOAL_REACHED = "goal_reached"  # drive on: passed the goal station
    EXIT_TAKEN = "exit_taken"
    TURN_MADE = "turn_made"
    COLLISION = "collision"
    OFF_ROAD = "off_road"  # drove past a lane end or off the road
    STUCK = "stuck"  # made (almost) no progress for the stuck window
    MISSED_EXIT = "missed_exit"
    MISSED_TURN = "missed_turn"
    TELEPORT = "teleport"  # SUMO removed the ego (jammed too long, or it left without an outcome)
    TIMEOUT = "timeout"

    @property
    def success(self) -> bool:
        return self in (
            EpisodeOutcome.GOAL_REACHED,
            EpisodeOutcome.EXIT_TAKEN,
            EpisodeOutcome.TURN_MADE,
        )

    @property
    def terminal(self) -> bool:
        return self is not EpisodeOutcome.RUNNING

    @property
    def missed(self) -> bool:
        return self in (EpisodeOutcome.MISSED_EXIT, EpisodeOutcome.MISSED_TURN)

    @staticmethod
    def mission_done(kind: MissionKind) -> "EpisodeOutcome":
        """The success outcome of a mission of this kind."""
        return {
            MissionKind.TAKE_EXIT: EpisodeOutcome.EXIT_TAKEN,
            MissionKind.TURN_LEFT: EpisodeOutcome.TURN_MADE,
        }.get(kind, EpisodeOutcome.GOAL_REACHED)

    @staticmethod
    def mission_missed(kind: MissionKind) -> "EpisodeOutcome":
        """The failure outcome of a mission of this kind that was not accomplished in time."""
        return (
            EpisodeOutcome.MISSED_TURN
            if kind is MissionKind.TURN_LEFT
            else EpisodeOutcome.MISSED_EXIT
        )
