"""Markdown rendering of evaluation results (results.md): nominal and family tables, runtime."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np


def _fmt(value: Any, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _table(header: Sequence[str], lines: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(line) + " |" for line in lines]
    return out


def nominal_table(rows: Sequence[dict[str, Any]], records: Sequence[dict[str, Any]]) -> list[str]:
    """One line per nominal episode: outcome, time, speed, lane changes, comfort, planning time."""
    outcome = {(r["scenario"], r["planner"]): r for r in records if r["nominal"]}
    lines = []
    for row in rows:
        if not row["nominal"]:
            continue
        rec = outcome[(row["scenario"], row["planner"])]
        lines.append([row["scenario"], row["planner"], rec["outcome"], _fmt(rec["duration_s"], 1),
                      _fmt(row["mean_speed_mps"]), str(rec["lane_changes"]), str(rec["final_lane"]),
                      _fmt(row["max_abs_accel_mps2"]), _fmt(row["max_abs_jerk_mps3"], 1), _fmt(row["min_ttc_s"]),
                      str(row["aeb_interventions"]), _fmt(row["plan_time_median_ms"]),
                      _fmt(row["plan_time_p95_ms"]), _fmt(row["plan_time_max_ms"])])
    return _table(["scenario", "planner", "outcome", "t [s]", "mean v [m/s]", "lane changes", "final lane",
                   "max abs a [m/s2]", "max abs jerk [m/s3]", "min TTC [s]", "AEB", "plan med [ms]",
                   "plan p95 [ms]", "plan max [ms]"], lines)


def family_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """One line per scenario x planner over the randomised family."""
    lines = []
    for r in rows:
        if r["nominal"]:
            continue
        lines.append([r["scenario"], r["planner"], str(r["episodes"]), f"{100.0 * r['success_rate']:.1f}",
                      str(r["collisions"]), str(r["stuck"]), str(r["missed"]), str(r["off_road"]),
                      str(r["timeouts"]), _fmt(r["mean_speed_mps"]), _fmt(r["time_to_complete_s"], 1),
                      _fmt(r["lane_changes_per_km"], 1), _fmt(r["max_abs_accel_mps2"]),
                      _fmt(r["max_abs_jerk_mps3"], 1), _fmt(r["min_ttc_s"]), _fmt(r["plan_time_median_ms"]),
                      _fmt(r["plan_time_p95_ms"]), _fmt(r["plan_time_max_ms"]),
                      _fmt(r["decision_changes_per_min"], 1), str(r["reversals"]), str(r["aeb_interventions"])])
    return _table(["scenario", "planner", "episodes", "success [%]", "collisions", "stuck", "missed", "off road",
                   "timeouts", "mean v [m/s]", "time to complete [s]", "lane changes/km", "max abs a [m/s2]",
                   "max abs jerk [m/s3]", "min TTC [s]", "plan med [ms]", "plan p95 [ms]", "plan max [ms]",
                   "decision changes/min", "reversals", "AEB"], lines)


def stability_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Decision stability per row: executed decision changes, reversals, aborts, supervisor rules."""
    lines = []
    for r in rows:
        rules = r.get("supervisor_rules") or {}
        lines.append([r["scenario"], r["planner"], "nominal" if r["nominal"] else f"family ({r['episodes']})",
                      _fmt(bool(r.get("supervisor", False))), _fmt(r["decision_changes_per_min"], 1),
                      str(r["reversals"]), str(r.get("lane_change_aborts", 0))]
                     + [str(rules.get(name, 0)) for name in ("gate", "abort", "hold", "hysteresis", "recovery")]
                     + [_fmt(r.get("plan_nodes_median"), 0), _share(r.get("tree_reuse_share"))])
    return _table(["scenario", "planner", "episodes", "supervisor", "decision changes/min", "reversals",
                   "aborts", "gate", "abort cycles", "hold", "hysteresis", "recovery", "tree nodes med",
                   "tree kept [%]"], lines)


def _share(value: float | None) -> str:
    return "-" if value is None else f"{100.0 * value:.1f}"


def pooled_plan_times_ms(records: Sequence[dict[str, Any]], planners: Sequence[str]) -> dict[str, np.ndarray]:
    """All planning times per planner, over every episode of the run."""
    pooled = {}
    for planner in planners:
        chunks = [np.asarray(r["plan_times_ms"], dtype=float) for r in records if r["planner"] == planner]
        pooled[planner] = np.concatenate(chunks) if chunks else np.zeros(0)
    return pooled


def runtime_table(records: Sequence[dict[str, Any]], planners: Sequence[str]) -> list[str]:
    """Median / p95 / max planning time per planner and the ratio of medians to COR-MP's."""
    pooled = pooled_plan_times_ms(records, planners)
    base = pooled.get("cor_mp")
    base_median = float(np.median(base)) if base is not None and base.size else None
    lines = []
    for planner, times in pooled.items():
        if not times.size:
            continue
        median = float(np.median(times))
        ratio = f"{median / base_median:.2f}" if base_median else "-"
        lines.append([planner, str(times.size), _fmt(median), _fmt(float(np.percentile(times, 95))),
                      _fmt(float(times.max())), ratio])
    return _table(["planner", "plans", "median [ms]", "p95 [ms]", "max [ms]", "median / cor_mp median"], lines)


def results_markdown(rows: Sequence[dict[str, Any]], records: Sequence[dict[str, Any]], planners: Sequence[str],
                     plots: Sequence[str], command: str, wall_s: float) -> str:
    """The whole results.md."""
    parts = ["# Closed-loop evaluation results", "", f"Command: `{command}`", "",
             f"{len(records)} episodes, {wall_s:.1f} s wall-clock "
             f"({wall_s / max(1, len(records)):.2f} s per episode).", "",
             "## Nominal scenarios (the paper's cases)", ""]
    parts += nominal_table(rows, records)
    family = family_table(rows)
    if len(family) > 2:
        parts += ["", "## Randomised families", ""] + family
    parts += ["", "## Decision stability (executed decisions)", ""] + stability_table(rows)
    parts += ["", "## Planning time (all episodes of this run)", ""] + runtime_table(records, planners)
    if plots:
        parts += ["", "## Plots", ""] + [f"![{name}](plots/{name})" for name in plots]
    return "\n".join(parts) + "\n"
