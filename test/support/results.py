"""What every row of an evaluation results table must carry (docs/evaluation.md)."""

from __future__ import annotations

RESULT_ROW_KEYS: tuple[str, ...] = (
    "scenario",
    "planner",
    "nominal",
    "episodes",
    "success_rate",
    "success_ci95",
    "collisions",
    "stuck",
    "missed",
    "mean_speed_mps",
    "time_to_complete_s",
    "lane_changes_per_km",
    "max_abs_accel_mps2",
    "max_abs_jerk_mps3",
    "min_ttc_s",
    "plan_time_median_ms",
    "plan_time_p95_ms",
    "plan_time_max_ms",
    "decision_changes_per_min",
    "reversals",
)
