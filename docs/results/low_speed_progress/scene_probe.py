"""The horizon effect on one scene family: which maneuver the vehicle profile picks when it
crawls toward slow traffic far ahead, for several discounts and depths.

One-lane road, limit 25 m/s, the ego at 0.5 m/s, one vehicle 40-140 m ahead at 0-3 m/s.
Run from the repository root: ``python docs/results/low_speed_progress/scene_probe.py``.
"""

from __future__ import annotations

import collections
import dataclasses

from cormcts_ros.planner import Agent, EgoState, Lane, Road, Scene, make_planner
from cormcts_ros.planner.profiles import vehicle_config

GAPS_M = (40.0, 60.0, 80.0, 100.0, 120.0, 140.0)
LEADER_SPEEDS_MPS = (0.0, 1.0, 2.0, 3.0)


def variants():
    base = vehicle_config()
    for discount, depth in ((0.9, 12), (0.8, 12), (0.7, 12), (0.9, 6)):
        search = dataclasses.replace(  # node-bound: repeatable under load
            base.search, discount=discount, max_depth=depth, time_budget_s=1.0
        )
        yield f"discount {discount}, max_depth {depth}", dataclasses.replace(base, search=search)


def main() -> None:
    road = Road((Lane(speed_limit_mps=25.0),))
    print("| variant | ACCELERATE | SAME_SPEED | other |")
    print("|---|---|---|---|")
    for name, config in variants():
        counts: collections.Counter[str] = collections.Counter()
        for gap_m in GAPS_M:
            for speed in LEADER_SPEEDS_MPS:
                ego = EgoState(0.0, 0.0, 0.5)
                scene = Scene.build(ego, [Agent(1, gap_m, 0.0, speed)], road, None)
                maneuver = make_planner("cor_mcts", config).plan(scene).maneuver.name
                key = maneuver.removeprefix("KEEP_LANE_")
                counts[key if key in ("ACCELERATE", "SAME_SPEED") else "other"] += 1
        print(f"| {name} | {counts['ACCELERATE']} | {counts['SAME_SPEED']} | {counts['other']} |")


if __name__ == "__main__":
    main()
