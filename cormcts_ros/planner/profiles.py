"""The shipped planner profiles: the vehicle profile (the product) and the paper's.

The vehicle profile is what ``planner_node`` runs with no arguments and what
``config/planner.yaml`` holds: COR-MCTS at 10 Hz with a 50 ms deadline, 3000 nodes with the
mixed-return backup and a 0.8 discount, cut-ins read from lateral motion, every lane change
judged by the gap model the safety gate uses, a rear guard (new followers are not counted
on to react until 3 s after the ego's lane change), zipper merges near lane ends (slow
traffic lets the ego in, in the forecast's future), progress toward slow traffic far ahead, and
lane changes from a standstill. It is the best
configuration measured (docs/results/low_speed_progress/). The paper's profile, the core's
own defaults (``PlannerConfig()``), reproduces the paper's figures
(``config/planner_paper.yaml``, ``python -m cormcts_ros.eval`` without ``--planner-config``).
"""

from __future__ import annotations

import dataclasses

from cormcts_ros.planner.config import PlannerConfig

PAPER_RATE_HZ = 0.9  # [Hz] fastest rate whose period (1.11 s) exceeds the paper's 1 s deadline
VEHICLE_RATE_HZ = 10.0  # [Hz] decisions follow the traffic closely
VEHICLE_STALE_TIMEOUT_S = 0.3  # [s] three missed cycles at 10 Hz make an input stale
PAPER_STALE_TIMEOUT_S = 0.5  # [s]
# [m] the vehicle profile counts on slow traffic letting it in this close to a lane end
# (gap.zipper_distance_m; docs/planner.md, "Lane-change gaps")
ZIPPER_DISTANCE_M = 50.0
# [s] the vehicle profile counts a slower leader's free gap as progress closed over this
# time (profit.speed_closing_time_s; docs/profit_model.md, "Speed")
SPEED_CLOSING_TIME_S = 10.0
# [-] the vehicle profile's discount: a return dominated by the next few steps, so a path
# that defers the work of driving on past the horizon does not look as good as doing it
# (search.discount; docs/planner.md, "Discount")
SEARCH_DISCOUNT = 0.8
# [m] the vehicle profile's standstill gap in the gap model: below traffic's own jam gap
# (IDM s0 = 2 m), so a driver who stops to let the ego in leaves a gap it accepts; at speed
# the time gap dominates (gap.min_gap_m; docs/planner.md, "Lane-change gaps")
GAP_MIN_GAP_M = 1.0
# [s] the vehicle profile's rear guard: until this long after the end of its lane change the
# ego does not count on the new followers reacting to it - the window in which a follower
# that hits it was cut off (gap.rear_guard_s; worlds/fault.py; docs/planner.md,
# "Lane-change gaps")
REAR_GUARD_S = 3.0


def paper_config() -> PlannerConfig:
    """The paper's planner: the core's defaults (50 nodes, 1 s, horizon return, no extras)."""
    return PlannerConfig()


def vehicle_config() -> PlannerConfig:
    """The product: the paper's planner with the changes that measured better in closed loop."""
    base = PlannerConfig()
    return dataclasses.replace(
        base,
        search=dataclasses.replace(
            base.search,
            node_budget=3000,
            time_budget_s=0.05,
            backup="mixed_return",
            discount=SEARCH_DISCOUNT,
        ),
        prediction=dataclasses.replace(
            base.prediction, cut_in_lateral_speed_mps=0.4
        ),  # merge_from_ending_lanes stays off: it cost lane_end success (docs/results)
        gap=dataclasses.replace(
            base.gap,
            in_search=True,
            zipper_distance_m=ZIPPER_DISTANCE_M,
            min_gap_m=GAP_MIN_GAP_M,
            rear_guard_s=REAR_GUARD_S,
        ),
        profit=dataclasses.replace(base.profit, speed_closing_time_s=SPEED_CLOSING_TIME_S),
        rules=dataclasses.replace(base.rules, min_lane_change_start_speed_mps=0.0),
    )
