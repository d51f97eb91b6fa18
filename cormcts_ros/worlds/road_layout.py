"""Road layouts of the generated scenario families: lane count, limit, lane drop, exit side.

A scenario file may give a ``layout`` section instead of ``road`` and ``mission``; its
fields can then be drawn by the file's ``family`` section like any other
(``layout.lanes: [2, 4, 1]``, ``layout.exit.side: {choice: [right, left]}``), and
:meth:`RoadLayout.road_dict` / :meth:`RoadLayout.mission_dict` expand it into the
``road`` and ``mission`` mappings that :func:`cormcts_ros.worlds.scenario.build_instance`
reads. The same layout generates the SUMO network of the instance
(:func:`cormcts_ros.worlds.sumo.family_episodes.network_params`), so both worlds drive
the same road.

Conventions (as everywhere: lane 0 is the rightmost): a lane drop ends the *leftmost*
lane at ``lane_drop_s_m`` (vehicles in it merge right, into the *continuing* lane); an
exit leaves the rightmost (``side: right``) or the leftmost lane (``side: left``), its
diverge window ``[diverge_start_s_m, diverge_start_s_m + length_m]``. Lanes can be named
where a lane index is expected (:func:`resolve_lane`), since the lane count is drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from cormcts_ros.planner.config import ConfigError

KPH_PER_MPS = 3.6  # [km/h per m/s]
MIN_LANES = 1  # [-]
MAX_LANES = 6  # [-]
MIN_SPEED_LIMIT_KPH = 10.0  # [km/h]
MAX_SPEED_LIMIT_KPH = 140.0  # [km/h] (SUMO networks accept up to 40 m/s)
DEFAULT_LANE_WIDTH_M = 3.5  # [m] as in the paper's scenario files
DEFAULT_EXIT_LENGTH_M = 60.0  # [m] the diverge window (= SUMO's EXIT_WINDOW_M)
EXIT_SIDES: tuple[str, ...] = ("right", "left")
STATION_STEP_M = 10.0  # [m] stations given as a time at the limit are rounded to this
# named lanes (resolve_lane): ``random`` needs the instance's generator
LANE_NAMES: tuple[str, ...] = ("rightmost", "leftmost", "ending", "continuing", "exit", "random")


@dataclass(frozen=True)
class ExitLayout:
    """An exit ramp off the rightmost or the leftmost lane."""

    side: str = "right"
    diverge_start_s_m: float = 200.0  # [m]
    length_m: float = DEFAULT_EXIT_LENGTH_M  # [m] of the diverge window

    def __post_init__(self) -> None:
        if self.side not in EXIT_SIDES:
            raise ConfigError(f"layout.exit.side: must be one of {EXIT_SIDES}, got {self.side!r}")
        if not (math.isfinite(self.diverge_start_s_m) and self.diverge_start_s_m > 0.0):
            raise ConfigError(
                f"layout.exit.diverge_start_s_m: must be > 0 m, got {self.diverge_start_s_m!r}"
            )
        if not (math.isfinite(self.length_m) and self.length_m > 0.0):
            raise ConfigError(f"layout.exit.length_m: must be > 0 m, got {self.length_m!r}")


@dataclass(frozen=True)
class RoadLayout:
    """A straight multi-lane road with one limit, an optional lane drop and an optional exit."""

    lanes: int = 2
    speed_limit_kph: float = 50.0  # [km/h] every lane
    lane_width_m: float = DEFAULT_LANE_WIDTH_M  # [m]
    lane_drop_s_m: float | None = None  # [m] the leftmost lane ends here (None: no drop)
    exit: ExitLayout | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.lanes, int) and MIN_LANES <= self.lanes <= MAX_LANES):
            raise ConfigError(
                f"layout.lanes: must be an integer in [{MIN_LANES}, {MAX_LANES}], got "
                f"{self.lanes!r}"
            )
        if not (
            math.isfinite(self.speed_limit_kph)
            and MIN_SPEED_LIMIT_KPH <= self.speed_limit_kph <= MAX_SPEED_LIMIT_KPH
        ):
            raise ConfigError(
                f"layout.speed_limit_kph: must be in [{MIN_SPEED_LIMIT_KPH:g}, "
                f"{MAX_SPEED_LIMIT_KPH:g}], got {self.speed_limit_kph!r}"
            )
        if not (math.isfinite(self.lane_width_m) and 2.5 <= self.lane_width_m <= 5.0):
            raise ConfigError(
                f"layout.lane_width_m: must be in [2.5, 5] m, got {self.lane_width_m!r}"
            )
        if self.lane_drop_s_m is not None:
            if self.lanes < 2:
                raise ConfigError("layout.lane_drop_s_m: a lane drop needs at least 2 lanes")
            if not (math.isfinite(self.lane_drop_s_m) and self.lane_drop_s_m > 0.0):
                raise ConfigError(
                    f"layout.lane_drop_s_m: must be > 0 m, got {self.lane_drop_s_m!r}"
                )
        if self.lane_drop_s_m is not None and self.exit is not None:
            raise ConfigError("layout: a lane drop and an exit in one layout are not supported")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RoadLayout":
        """From a ``layout`` mapping. A station may be given as the time to reach it at the
        limit (``lane_drop_time_s``, ``exit.diverge_start_time_s``; rounded to
        ``STATION_STEP_M``), so features keep their distance in seconds at every limit."""
        known = {
            "lanes",
            "speed_limit_kph",
            "lane_width_m",
            "lane_drop_s_m",
            "lane_drop_time_s",
            "exit",
        }
        check_known_keys(data, known, "layout")
        limit_kph = float(data.get("speed_limit_kph", 50.0))
        exit_data = data.get("exit")
        exit_layout = None
        if exit_data is not None:
            check_known_keys(
                exit_data,
                {"side", "diverge_start_s_m", "diverge_start_time_s", "length_m"},
                "layout.exit",
            )
            exit_layout = ExitLayout(
                str(exit_data.get("side", "right")),
                _station(exit_data, "diverge_start", limit_kph, 200.0, "layout.exit"),
                float(exit_data.get("length_m", DEFAULT_EXIT_LENGTH_M)),
            )
        drop = (
            _station(data, "lane_drop", limit_kph, 0.0, "layout")
            if "lane_drop_s_m" in data or "lane_drop_time_s" in data
            else None
        )
        lanes = data.get("lanes", 2)
        if isinstance(lanes, float) and lanes.is_integer():
            lanes = int(lanes)
        return cls(
            lanes,
            limit_kph,
            float(data.get("lane_width_m", DEFAULT_LANE_WIDTH_M)),
            drop,
            exit_layout,
        )

    @property
    def ending_lane(self) -> int | None:
        """The lane that ends (the leftmost), None without a lane drop."""
        return self.lanes - 1 if self.lane_drop_s_m is not None else None

    @property
    def exit_lane(self) -> int | None:
        """The lane the exit leaves from, None without an exit."""
        if self.exit is None:
            return None
        return 0 if self.exit.side == "right" else self.lanes - 1

    @property
    def junction_stations_m(self) -> tuple[float, ...]:
        """Where the road has a junction (the lane drop, the exit's split): [m]."""
        if self.lane_drop_s_m is not None:
            return (self.lane_drop_s_m,)
        if self.exit is not None:
            return (self.exit.diverge_start_s_m + self.exit.length_m,)
        return ()

    def road_dict(self) -> dict[str, Any]:
        """The ``road`` mapping of a scenario file."""
        lanes: list[dict[str, Any]] = [
            {"width_m": self.lane_width_m, "speed_limit_kph": self.speed_limit_kph}
            for _ in range(self.lanes)
        ]
        if self.lane_drop_s_m is not None:
            lanes[-1]["end_s_m"] = self.lane_drop_s_m
        road: dict[str, Any] = {"lanes": lanes}
        if self.exit is not None:
            road["exits"] = [
                {
                    "from_lane": self.exit_lane,
                    "diverge_start_s_m": self.exit.diverge_start_s_m,
                    "length_m": self.exit.length_m,
                    "name": f"exit_{self.exit.side}",
                }
            ]
        return road

    def mission_dict(self) -> dict[str, Any]:
        """The ``mission`` mapping: take the exit when there is one, else drive on."""
        if self.exit is not None:
            return {"kind": "take_exit", "exit": 0}
        return {"kind": "drive_on"}


def _station(
    data: Mapping[str, Any], name: str, limit_kph: float, default_m: float, where: str
) -> float:
    """``<name>_s_m``, or ``<name>_time_s`` x the limit rounded to STATION_STEP_M."""
    if f"{name}_s_m" in data and f"{name}_time_s" in data:
        raise ConfigError(f"{where}: give {name}_s_m or {name}_time_s, not both")
    if f"{name}_time_s" in data:
        distance_m = float(data[f"{name}_time_s"]) * limit_kph / KPH_PER_MPS
        return STATION_STEP_M * round(distance_m / STATION_STEP_M)
    return float(data.get(f"{name}_s_m", default_m))


def resolve_lane(
    value: Any, layout: RoadLayout | None, lane_count: int, rng: np.random.Generator | None
) -> int:
    """A lane index from an index or a name of :data:`LANE_NAMES`.

    ``ending``: the lane that ends; ``continuing``: the lane its vehicles merge into;
    ``exit``: the exit's lane; ``random``: uniform over all lanes (needs ``rng``).
    """
    if not isinstance(value, str):
        lane = int(value)
    elif value == "rightmost":
        lane = 0
    elif value == "leftmost":
        lane = lane_count - 1
    elif value in ("ending", "continuing"):
        ending = layout.ending_lane if layout is not None else None
        if ending is None:
            raise ConfigError(f"lane {value!r}: the layout has no lane drop")
        lane = ending if value == "ending" else ending - 1
    elif value == "exit":
        exit_lane = layout.exit_lane if layout is not None else None
        if exit_lane is None:
            raise ConfigError("lane 'exit': the layout has no exit")
        lane = exit_lane
    elif value == "random":
        if rng is None:
            raise ConfigError("lane 'random': only in a family (the nominal case draws nothing)")
        lane = int(rng.integers(0, lane_count))
    else:
        raise ConfigError(f"lane: unknown lane name {value!r} (known: {', '.join(LANE_NAMES)})")
    if not 0 <= lane < lane_count:
        raise ConfigError(f"lane: lane {lane} does not exist ({lane_count} lanes)")
    return lane


def check_known_keys(data: Any, known: set[str], where: str) -> None:
    """ConfigError unless ``data`` is a mapping whose keys are all in ``known``."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: must be a mapping")
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(sorted(known))})")
