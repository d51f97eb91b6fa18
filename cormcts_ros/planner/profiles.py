"""The shipped planner profiles: the vehicle profile (the product) and the paper's.

The vehicle profile is what ``planner_node`` runs with no arguments and what
``config/planner.yaml`` holds: COR-MCTS at 10 Hz with a 50 ms deadline, 3000 nodes with the
mixed-return backup, cut-ins read from lateral motion, every lane change judged by the
gap model the safety gate uses, and zipper merges near lane ends (slow traffic lets the
ego in, in the forecast's future). It is the best
configuration measured (docs/results/lane_change_safety.md). The paper's profile, the core's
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
        ),
        prediction=dataclasses.replace(
            base.prediction, cut_in_lateral_speed_mps=0.4
        ),  # merge_from_ending_lanes stays off: it cost lane_end success (docs/results)
        gap=dataclasses.replace(base.gap, in_search=True, zipper_distance_m=ZIPPER_DISTANCE_M),
    )
