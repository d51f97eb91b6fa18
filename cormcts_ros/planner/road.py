"""Road model in road (Frenet) coordinates.

Frame: ``s`` [m] along the road, ``d`` [m] lateral, positive to the left. Lanes are
numbered from the right: lane 0 is the rightmost; lane ``i`` has its centre at
``d = lane_center_d_m(i)`` (lane 0 centre at d = 0). A lane exists between its
``start_s_m`` and ``end_s_m``; past its end it is not drivable.

The mapping between this frame and a world frame (map/odom) is behind the
:class:`RoadFrame` protocol: :class:`StraightRoadFrame` here, a curved reference line in
:class:`cormcts_ros.planner.reference_line.ReferenceLineFrame` (docs/road_model.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from cormcts_ros.planner.config import ConfigError

INF_M = math.inf  # [m] "no end" for lanes that continue past the planning horizon


@dataclass(frozen=True)
class Lane:
    """One lane: its width, where it is drivable, and its speed limit."""

    width_m: float = 3.5  # [m]
    speed_limit_mps: float = 50.0 / 3.6  # [m/s]
    start_s_m: float = -INF_M  # [m] first drivable s
    end_s_m: float = INF_M  # [m] last drivable s (a lane drop, or the stop line of a turn lane)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.width_m) and self.width_m > 0.5):
            raise ConfigError(f"lane.width_m: must be > 0.5 m, got {self.width_m!r}")
        if not (math.isfinite(self.speed_limit_mps) and self.speed_limit_mps > 0.0):
            raise ConfigError(f"lane.speed_limit_mps: must be > 0, got {self.speed_limit_mps!r}")
        if (
            math.isnan(self.start_s_m)
            or math.isnan(self.end_s_m)
            or self.end_s_m <= self.start_s_m
        ):
            raise ConfigError(
                f"lane: end_s_m ({self.end_s_m}) must be after start_s_m ({self.start_s_m})"
            )


@dataclass(frozen=True)
class ExitRamp:
    """An exit ramp branching off to the right of ``from_lane`` between two stations."""

    from_lane: int  # lane the ramp leaves from (normally 0, the rightmost)
    diverge_start_s_m: float  # [m] first s at which the ramp can be entered
    diverge_end_s_m: float  # [m] last s at which the ramp can be entered
    name: str = "exit"

    def __post_init__(self) -> None:
        if not (self.diverge_end_s_m > self.diverge_start_s_m):
            raise ConfigError("exit: diverge_end_s_m must be after diverge_start_s_m")


@dataclass(frozen=True)
class Intersection:
    """An intersection whose stop line is at ``stop_line_s_m``; ``left_turn_lane`` turns left."""

    stop_line_s_m: float  # [m]
    left_turn_lane: int  # index of the lane from which the left turn is made
    name: str = "intersection"


@dataclass(frozen=True)
class Road:
    """A straight multi-lane road with optional lane ends, exit ramps and an intersection."""

    lanes: tuple[Lane, ...]
    exits: tuple[ExitRamp, ...] = ()
    intersection: Intersection | None = None
    _centers_m: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.lanes:
            raise ConfigError("road.lanes: at least one lane is required")
        centers = [0.0]
        for left, right in zip(self.lanes[1:], self.lanes[:-1]):
            centers.append(centers[-1] + 0.5 * (left.width_m + right.width_m))
        object.__setattr__(self, "_centers_m", tuple(centers))
        for ramp in self.exits:
            if not 0 <= ramp.from_lane < len(self.lanes):
                raise ConfigError(f"exit {ramp.name}: from_lane {ramp.from_lane} does not exist")
        if self.intersection is not None and not 0 <= self.intersection.left_turn_lane < len(
            self.lanes
        ):
            raise ConfigError(
                f"intersection: left_turn_lane {self.intersection.left_turn_lane} does not exist"
            )

    @property
    def lane_count(self) -> int:
        """Number of lanes (existing or not at a given s)."""
        return len(self.lanes)

    def lane_center_d_m(self, lane: int) -> float:
        """Lateral position of a lane's centre line [m]."""
        return self._centers_m[lane]

    def lane_centers_d_m(self) -> np.ndarray:
        """Centre lines of all lanes [m], as an array indexed by lane."""
        return np.asarray(self._centers_m, dtype=float)

    def lane_exists(self, lane: int, s_m: float) -> bool:
        """True when ``lane`` is a lane of this road and drivable at station ``s_m``."""
        if not 0 <= lane < len(self.lanes):
            return False
        spec = self.lanes[lane]
        return spec.start_s_m <= s_m <= spec.end_s_m

    def lane_at_d(self, d_m: float) -> int:
        """Index of the lane whose centre is nearest to ``d_m`` (clamped to the road)."""
        centers = self._centers_m
        best = min(range(len(centers)), key=lambda i: abs(centers[i] - d_m))
        return best

    def lane_index_array(self, d_m: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`lane_at_d`."""
        centers = self.lane_centers_d_m()
        return np.abs(np.asarray(d_m, dtype=float)[..., None] - centers).argmin(axis=-1)

    @property
    def narrowest_lane_width_m(self) -> float:
        """[m] the width of the road's narrowest lane."""
        return min(lane.width_m for lane in self.lanes)

    @property
    def edges_d_m(self) -> tuple[float, float]:
        """(right, left) lateral positions of the road's outer lane edges [m]."""
        return -0.5 * self.lanes[0].width_m, self._centers_m[-1] + 0.5 * self.lanes[-1].width_m

    def outside_m(self, d_m: float) -> float:
        """How far [m] a lateral position lies outside the outer edges (0: on the road; inf:
        not a position)."""
        if math.isnan(d_m):
            return math.inf
        right_m, left_m = self.edges_d_m
        return max(0.0, right_m - d_m, d_m - left_m)

    def on_road(self, d_m: float) -> bool:
        """True when the lateral position lies within the outer edges of the road."""
        right_m, left_m = self.edges_d_m
        return right_m <= d_m <= left_m

    def speed_limit_mps(self, lane: int) -> float:
        """Speed limit of a lane [m/s] (the last lane's when out of range)."""
        return self.lanes[min(max(lane, 0), len(self.lanes) - 1)].speed_limit_mps

    def lane_end_s_m(self, lane: int) -> float:
        """Last drivable station of a lane [m] (inf when it does not end)."""
        return self.lanes[lane].end_s_m

    def continuing_lane_toward(self, lane: int, s_m: float) -> int | None:
        """Nearest lane, other than ``lane``, that exists at ``s_m`` and ends after the lane
        does."""
        end = self.lanes[lane].end_s_m
        candidates = [
            i
            for i in range(len(self.lanes))
            if i != lane and self.lane_exists(i, s_m) and self.lanes[i].end_s_m > end
        ]
        if not candidates:
            return None
        return min(candidates, key=lambda i: (abs(i - lane), i))


class RoadFrame(Protocol):
    """Mapping between a world frame (x, y, yaw) and road coordinates (s, d).

    Scalar methods for one point, ``*_array`` methods for numpy arrays (broadcast).
    """

    frame_id: str

    def to_road(self, x_m: float, y_m: float) -> tuple[float, float]:
        """World position -> (s, d)."""

    def to_world(self, s_m: float, d_m: float) -> tuple[float, float, float]:
        """(s, d) -> world (x, y, yaw of the road there)."""

    def road_heading_rad(self, s_m: float) -> float:
        """World yaw of the road direction at station s."""

    def velocity_to_road(self, s_m: float, vx_mps: float, vy_mps: float) -> tuple[float, float]:
        """World velocity at station s -> (speed along the road, lateral speed d-dot)."""

    def to_road_array(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions -> (s, d)."""

    def to_world_array(
        self, s_m: np.ndarray, d_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, d) -> world (x, y, yaw of the road there)."""

    def heading_array(self, s_m: np.ndarray) -> np.ndarray:
        """World yaw of the road direction at stations s."""

    def curvature_array(self, s_m: np.ndarray) -> np.ndarray:
        """Curvature at stations s [1/m], positive to the left."""

    def velocity_to_road_array(
        self, s_m: np.ndarray, vx_mps: np.ndarray, vy_mps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """World velocities at stations s -> (speed along the road, lateral speed d-dot)."""

    def placed(
        self, origin_x_m: float, origin_y_m: float, heading_rad: float, frame_id: str
    ) -> RoadFrame:
        """This frame moved rigidly (rotate by ``heading_rad``, shift to the origin) into
        ``frame_id``."""


@dataclass(frozen=True)
class StraightRoadFrame:
    """A straight reference line through ``(origin_x_m, origin_y_m)`` with yaw ``heading_rad``.

    s = 0, d = 0 is the origin (centre of lane 0); s grows along ``heading_rad``.
    """

    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    heading_rad: float = 0.0
    frame_id: str = "map"

    def to_road(self, x_m: float, y_m: float) -> tuple[float, float]:
        dx, dy = x_m - self.origin_x_m, y_m - self.origin_y_m
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return dx * c + dy * s, -dx * s + dy * c

    def to_world(self, s_m: float, d_m: float) -> tuple[float, float, float]:
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return (
            self.origin_x_m + s_m * c - d_m * s,
            self.origin_y_m + s_m * s + d_m * c,
            self.heading_rad,
        )

    def road_heading_rad(self, s_m: float) -> float:
        return self.heading_rad

    def curvature_per_m(self, s_m: float) -> float:
        """Curvature at station s [1/m]: 0."""
        return 0.0

    def velocity_to_road(self, s_m: float, vx_mps: float, vy_mps: float) -> tuple[float, float]:
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return vx_mps * c + vy_mps * s, -vx_mps * s + vy_mps * c

    # the vectorised methods compute exactly what the scalar ones do, element by element

    def to_road_array(self, x_m: Any, y_m: Any) -> tuple[np.ndarray, np.ndarray]:
        dx = np.asarray(x_m, dtype=float) - self.origin_x_m
        dy = np.asarray(y_m, dtype=float) - self.origin_y_m
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return dx * c + dy * s, -dx * s + dy * c

    def to_world_array(self, s_m: Any, d_m: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s_arr, d_arr = np.broadcast_arrays(
            np.asarray(s_m, dtype=float), np.asarray(d_m, dtype=float)
        )
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return (
            self.origin_x_m + s_arr * c - d_arr * s,
            self.origin_y_m + s_arr * s + d_arr * c,
            np.full(s_arr.shape, self.heading_rad),
        )

    def heading_array(self, s_m: Any) -> np.ndarray:
        return np.full(np.shape(s_m), self.heading_rad)

    def curvature_array(self, s_m: Any) -> np.ndarray:
        return np.zeros(np.shape(s_m))

    def velocity_to_road_array(
        self, s_m: Any, vx_mps: Any, vy_mps: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        vx, vy = np.asarray(vx_mps, dtype=float), np.asarray(vy_mps, dtype=float)
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return vx * c + vy * s, -vx * s + vy * c

    def placed(
        self, origin_x_m: float, origin_y_m: float, heading_rad: float, frame_id: str
    ) -> StraightRoadFrame:
        """This frame moved rigidly (rotate by ``heading_rad``, shift to the origin) into
        ``frame_id``."""
        c, s = math.cos(heading_rad), math.sin(heading_rad)
        return StraightRoadFrame(
            origin_x_m + c * self.origin_x_m - s * self.origin_y_m,
            origin_y_m + s * self.origin_x_m + c * self.origin_y_m,
            heading_rad + self.heading_rad,
            frame_id,
        )
