"""What the planner is given each cycle: the ego, the other agents, the road, the mission."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.road import ExitRamp, Intersection, Road


class MissionKind(enum.Enum):
    """What the ego has to achieve on this road."""

    DRIVE_ON = "drive_on"  # no lane obligation; follow the road
    TAKE_EXIT = "take_exit"  # be in the exit's lane inside its diverge window
    TURN_LEFT = "turn_left"  # be in the left-turn lane at the stop line


@dataclass(frozen=True)
class Mission:
    """A lane the ego must be in inside a station window ``[open_s_m, close_s_m]``.

    Reaching the window in ``target_lane`` completes the mission; passing ``close_s_m``
    in another lane fails it. DRIVE_ON has no target lane.
    """

    kind: MissionKind = MissionKind.DRIVE_ON
    target_lane: int | None = None
    open_s_m: float = math.inf  # [m]
    close_s_m: float = math.inf  # [m]

    @staticmethod
    def drive_on() -> "Mission":
        return Mission()

    @staticmethod
    def take_exit(ramp: ExitRamp) -> "Mission":
        return Mission(
            MissionKind.TAKE_EXIT, ramp.from_lane, ramp.diverge_start_s_m, ramp.diverge_end_s_m
        )

    @staticmethod
    def turn_left(intersection: Intersection, window_m: float = 5.0) -> "Mission":
        """Be in the left-turn lane during the last ``window_m`` before the stop line."""
        stop = intersection.stop_line_s_m
        return Mission(MissionKind.TURN_LEFT, intersection.left_turn_lane, stop - window_m, stop)

    def validate(self, road: Road) -> None:
        """Raise ConfigError when the mission does not fit the road."""
        if self.kind is MissionKind.DRIVE_ON:
            return
        if self.target_lane is None or not 0 <= self.target_lane < road.lane_count:
            raise ConfigError(
                f"mission.target_lane: lane {self.target_lane} does not exist on the road"
            )
        if not self.close_s_m >= self.open_s_m:
            raise ConfigError("mission: close_s_m must not be before open_s_m")


@dataclass(frozen=True)
class EgoState:
    """The ego in road coordinates (frame: road, s along, d left)."""

    s_m: float
    d_m: float
    speed_mps: float
    accel_mps2: float = 0.0
    heading_rad: float = 0.0  # [rad] relative to the road direction

    def is_finite(self) -> bool:
        return all(
            math.isfinite(x)
            for x in (self.s_m, self.d_m, self.speed_mps, self.accel_mps2, self.heading_rad)
        )


@dataclass(frozen=True)
class Agent:
    """One other road user in road coordinates."""

    agent_id: int
    s_m: float
    d_m: float
    speed_mps: float
    length_m: float = 4.5
    width_m: float = 1.8
    heading_rad: float = 0.0  # [rad] relative to the road direction (positive: to the left)
    lateral_speed_mps: float = 0.0  # [m/s] d-dot in the road frame (positive: to the left)


@dataclass(frozen=True)
class AgentArrays:
    """The agents of a scene as parallel numpy arrays (the form the hot path works on).

    ``heading_rad`` and ``lateral_speed_mps`` are optional: left empty (sources that do not
    measure them) they are filled with zeros, i.e. no lateral motion.
    """

    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    s_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    d_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    speed_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    length_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    width_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    heading_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lateral_speed_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = self.s_m.shape[0]
        for name in ("heading_rad", "lateral_speed_mps"):
            if getattr(self, name).shape[0] != n:
                if getattr(self, name).shape[0] != 0:
                    raise ValueError(
                        f"AgentArrays.{name}: {getattr(self, name).shape[0]} values for {n} agents"
                    )
                object.__setattr__(self, name, np.zeros(n))

    @staticmethod
    def from_agents(agents: "list[Agent] | tuple[Agent, ...]") -> "AgentArrays":
        if not agents:
            return AgentArrays()
        return AgentArrays(
            ids=np.array([a.agent_id for a in agents], dtype=np.int64),
            s_m=np.array([a.s_m for a in agents], dtype=float),
            d_m=np.array([a.d_m for a in agents], dtype=float),
            speed_mps=np.array([a.speed_mps for a in agents], dtype=float),
            length_m=np.array([a.length_m for a in agents], dtype=float),
            width_m=np.array([a.width_m for a in agents], dtype=float),
            heading_rad=np.array([a.heading_rad for a in agents], dtype=float),
            lateral_speed_mps=np.array([a.lateral_speed_mps for a in agents], dtype=float),
        )

    def __len__(self) -> int:
        return int(self.s_m.shape[0])

    def take(self, index: np.ndarray) -> "AgentArrays":
        """The subset at ``index`` (an integer or boolean index array)."""
        return AgentArrays(
            self.ids[index],
            self.s_m[index],
            self.d_m[index],
            self.speed_mps[index],
            self.length_m[index],
            self.width_m[index],
            self.heading_rad[index],
            self.lateral_speed_mps[index],
        )

    def to_agents(self) -> list[Agent]:
        return [
            Agent(
                int(i), float(s), float(d), float(v), float(length), float(w), float(h), float(vd)
            )
            for i, s, d, v, length, w, h, vd in zip(
                self.ids,
                self.s_m,
                self.d_m,
                self.speed_mps,
                self.length_m,
                self.width_m,
                self.heading_rad,
                self.lateral_speed_mps,
            )
        ]


@dataclass(frozen=True)
class Scene:
    """One planning input: ego, agents, road and mission, all in road coordinates."""

    ego: EgoState
    agents: AgentArrays
    road: Road
    mission: Mission = field(default_factory=Mission)

    @staticmethod
    def build(
        ego: EgoState,
        agents: "list[Agent] | tuple[Agent, ...]",
        road: Road,
        mission: Mission | None = None,
    ) -> "Scene":
        """Convenience constructor from a list of :class:`Agent`."""
        return Scene(ego, AgentArrays.from_agents(list(agents)), road, mission or Mission())
