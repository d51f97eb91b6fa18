"""``python -m cormcts_ros.maps.benchmark``: the cost of a road window from a Lanelet2 map.

A 2 km, two-lane S-curved road (the ``open_road_curved`` scenario stretched) is written as
a Lanelet2 map and loaded; the ego drives along it. Printed (medians over REPEATS cycles,
wall clock, no assertion): one window rebuild (100 m behind, 300 m ahead), and a rebuild
plus the projection of AGENTS agents (position and velocity) onto it, the per-cycle work
of a node in map mode; the rebuild when the ego crosses a WINDOW_QUANTUM_M every cycle
(a new window line each time). Also the one-off cost of loading the map and building the
route's geometry.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import lanelet2
import numpy as np
from lanelet2.io import Origin
from lanelet2.projection import UtmProjector

from cormcts_ros.maps.lanelet2_road import WINDOW_QUANTUM_M, RoadWindowBuilder
from cormcts_ros.maps.scenario_to_lanelet2 import DEFAULT_ORIGIN_LAT_LON_DEG, scenario_map
from cormcts_ros.worlds.scenario import build_instance, load_scenario

ROAD_LENGTH_M = 2000.0  # [m]
BEHIND_M = 100.0  # [m] window: 400 m in all
AHEAD_M = 300.0  # [m]
AGENTS = 50  # [-] agents projected per cycle
REPEATS = 50  # [-] cycles timed
EGO_STEP_M = 2.0  # [m] the ego moves this far between cycles (20 m/s at 10 Hz)
EGO_START_S_M = 200.0  # [m]


def long_curved_map(path: Path) -> tuple[int, ...]:
    """Write the 2 km S-curved two-lane map; returns its route."""
    data = copy.deepcopy(dict(load_scenario("open_road_curved").data))
    data["geometry"] = dict(data["geometry"], length_m=ROAD_LENGTH_M + 100.0)
    data["geometry"]["arc_length_m"] = 400.0
    converted = scenario_map(build_instance("long_curved", data, seed=None))
    lanelet2.io.write(
        str(path), converted.lanelet_map, UtmProjector(Origin(*DEFAULT_ORIGIN_LAT_LON_DEG))
    )
    return converted.route_ids


def _median_ms(cycle: Callable[[int], object], repeats: int) -> float:
    cycle(0)  # warm-up
    times = []
    for k in range(1, repeats + 1):
        start = time.perf_counter()
        cycle(k)
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def measure(repeats: int = REPEATS, seed: int = 0) -> dict[str, float]:
    """The figures of the module docstring [ms]."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long_curved.osm"
        route = long_curved_map(path)
        start = time.perf_counter()
        builder = RoadWindowBuilder(path, route)
        setup_ms = (time.perf_counter() - start) * 1e3
    frame = builder.leg(0).line
    rng = np.random.default_rng(seed)
    offsets_s = rng.uniform(-BEHIND_M, AHEAD_M, AGENTS)
    offsets_d = rng.uniform(-2.0, 5.5, AGENTS)
    speeds = rng.uniform(5.0, 15.0, AGENTS)

    def ego_xy(k: int) -> tuple[float, float]:
        x, y, _, _ = frame.evaluate_scalar(EGO_START_S_M + EGO_STEP_M * k)
        return x, y

    def rebuild(k: int) -> object:
        return builder.window(*ego_xy(k), BEHIND_M, AHEAD_M)

    def rebuild_new_line(k: int) -> object:  # the ego a whole quantum further each cycle
        x, y, _, _ = frame.evaluate_scalar(EGO_START_S_M + WINDOW_QUANTUM_M * k)
        return builder.window(x, y, BEHIND_M, AHEAD_M)

    def rebuild_and_project(k: int) -> object:
        window = builder.window(*ego_xy(k), BEHIND_M, AHEAD_M)
        s = EGO_START_S_M + EGO_STEP_M * k + offsets_s
        x, y, heading, _ = frame.evaluate(s)
        x, y = x - offsets_d * np.sin(heading), y + offsets_d * np.cos(heading)
        s_m, _ = window.frame.to_road_array(x, y)
        return window.frame.velocity_to_road_array(
            s_m, speeds * np.cos(heading), speeds * np.sin(heading)
        )

    return {
        "setup_ms": setup_ms,
        "window_new_line_ms": _median_ms(rebuild_new_line, repeats),
        "window_ms": _median_ms(rebuild, repeats),
        "window_and_projection_ms": _median_ms(rebuild_and_project, repeats),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cormcts_ros.maps.benchmark")
    parser.add_argument("--repeats", type=int, default=REPEATS)
    args = parser.parse_args(argv)
    r = measure(args.repeats)
    print(
        f"Lanelet2 road window, {ROAD_LENGTH_M:.0f} m curved two-lane map, "
        f"{BEHIND_M + AHEAD_M:.0f} m window (median of {args.repeats}): "
        f"rebuild {r['window_ms']:.3f} ms (ego {EGO_STEP_M:g} m per cycle; "
        f"{r['window_new_line_ms']:.3f} ms when every cycle needs a new line); rebuild + "
        f"projection of {AGENTS} agents {r['window_and_projection_ms']:.3f} ms; "
        f"map load + route geometry once {r['setup_ms']:.0f} ms"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
