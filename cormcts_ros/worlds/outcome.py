"""How an episode ends, in every world (own sim, SUMO, the fake world)."""

from __future__ import annotations

import collections
import enum
from dataclasses import dataclass, field

from cormcts_ros.planner.scene import MissionKind

TIME_EPS_S = 1e-9  # [s] tolerance of the window's time comparisons
STUCK_WINDOW_S = 10.0  # [s] the stuck test's window, in every closed-loop world
STUCK_SPEED_MPS = 0.5  # [m/s] mean speed over the window below which the ego is stuck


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


@dataclass
class ProgressWindow:
    """The stuck test every closed-loop world uses: less than ``speed_mps * window_s`` of
    progress along the road in the last ``window_s`` (off when ``window_s`` <= 0).

    A progress window rather than a speed threshold, so a policy that alternates between
    creeping and stopping does not reset the clock, while waiting a few seconds (for a gap at
    a lane end, in a queue that moves) is not stuck.
    """

    window_s: float  # [s]
    speed_mps: float  # [m/s] mean speed over the window below which the ego is stuck
    history: collections.deque = field(default_factory=collections.deque)  # (time, s)

    def update(self, now_s: float, s_m: float) -> float | None:
        """Record the ego at ``s_m``; the progress over the full window if it is stuck, else
        None."""
        if self.window_s <= 0.0:
            return None
        history = self.history
        history.append((now_s, s_m))
        while len(history) > 1 and now_s - history[1][0] >= self.window_s - TIME_EPS_S:
            history.popleft()
        t_old, s_old = history[0]
        progress_m = s_m - s_old
        if (
            now_s - t_old < self.window_s - TIME_EPS_S
            or progress_m >= self.speed_mps * self.window_s
        ):
            return None
        return progress_m
