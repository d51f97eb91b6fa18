"""results.md of an evaluation run: the command, then the tables every world shares and its own."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from cormcts_ros.planner.supervisor import OVERRIDE_RULES

# the supervisor rules of the stability table ("commit" cycles are not overrides of a choice)
STABILITY_RULES = tuple(name for name in OVERRIDE_RULES if name != "commit")
RULE_HEADERS = {"abort": "abort cycles"}  # column headers that are not the rule's name

WORLD_TITLES = {
    "sim": "own closed-loop world",
    "sumo": "SUMO (libsumo, in-process; outcomes judged from SUMO's state, docs/sumo.md)",
    "commonroad": "CommonRoad scenario files (the own world's rules on their roads and traffic, "
    "docs/commonroad.md)",
}


def fmt(value: Any, digits: int = 2) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def table(header: Sequence[str], lines: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(line) + " |" for line in lines]
    return out


def success_cell(row: dict[str, Any]) -> str:
    low, high = row["success_ci95"]
    return f"{100.0 * row['success_rate']:.1f} ({100.0 * low:.0f}–{100.0 * high:.0f})"


def collisions_cell(row: dict[str, Any]) -> str:
    """Collisions, with how many the ego was at fault in where the world judges it."""
    at_fault = row.get("at_fault_collisions")
    if at_fault is None or not row["collisions"]:
        return str(row["collisions"])
    return f"{row['collisions']} ({at_fault} at fault)"


def outcome_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Success (Wilson 95 % interval), outcome counts, speed, lane changes, planning time."""
    lines = [
        [
            r["scenario"],
            r["planner"],
            str(r["episodes"]),
            success_cell(r),
            collisions_cell(r),
            str(r["stuck"]),
            str(r["missed"]),
            str(r["off_road"]),
            str(r["teleports"]),
            str(r["timeouts"]),
            str(r["errors"]),
            fmt(r["mean_speed_mps"]),
            fmt(r["time_to_complete_s"], 1),
            fmt(r["lane_changes_per_km"], 1),
            fmt(r["plan_time_median_ms"]),
            fmt(r["plan_time_p95_ms"]),
            fmt(r["plan_time_max_ms"]),
        ]
        for r in rows
    ]
    return table(
        [
            "scenario",
            "planner",
            "n",
            "success [%] (95 % CI)",
            "collisions",
            "stuck",
            "missed",
            "off road",
            "teleports",
            "timeouts",
            "errors",
            "mean v [m/s]",
            "time to complete [s]",
            "lane changes/km",
            "plan med [ms]",
            "plan p95 [ms]",
            "plan max [ms]",
        ],
        lines,
    )


def sim_tables(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Comfort and decision stability of the executed decisions (own world)."""
    lines = []
    for r in rows:
        rules = r.get("supervisor_rules") or {}
        lines.append(
            [
                r["scenario"],
                r["planner"],
                "nominal" if r["nominal"] else f"family ({r['episodes']})",
                fmt(r["max_abs_accel_mps2"]),
                fmt(r["min_ttc_s"]),
                str(r["aeb_interventions"]),
                fmt(r["supervisor"]),
                fmt(r["decision_changes_per_min"], 1),
                str(r["reversals"]),
            ]
            + [str(rules.get(name, 0)) for name in STABILITY_RULES]
            + [fmt(r.get("plan_nodes_median"), 0), share(r.get("tree_reuse_share"))]
        )
    return ["## Comfort and decision stability (executed decisions)", ""] + table(
        [
            "scenario",
            "planner",
            "episodes",
            "max abs a [m/s2]",
            "min TTC [s]",
            "AEB",
            "supervisor",
            "decision changes/min",
            "reversals",
        ]
        + [RULE_HEADERS.get(name, name.replace("_", " ")) for name in STABILITY_RULES]
        + [
            "tree nodes med",
            "tree kept [%]",
        ],
        lines,
    )


def maneuver_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Lane-change starts, aborts, reversals, speed-command changes, jerk (every world)."""
    lines = [
        [
            r["scenario"],
            r["planner"],
            "nominal" if r["nominal"] else f"family ({r['episodes']})",
            fmt(r.get("lane_change_starts_per_episode")),
            str(r.get("lane_change_aborts", "–")),
            str(r.get("lane_change_reversals", "–")),
            fmt(r.get("lane_change_reversals_per_100_episodes"), 1),
            fmt(r.get("speed_command_changes_per_min"), 1),
            fmt(r.get("max_abs_jerk_mps3"), 1),
        ]
        for r in rows
    ]
    return [
        '## Lane changes and speed commands (executed, docs/evaluation.md "Metrics")',
        "",
    ] + table(
        [
            "scenario",
            "planner",
            "episodes",
            "lane-change starts/episode",
            "aborts",
            "reversals (<= 10 s)",
            "reversals/100 episodes",
            "speed-command changes/min",
            "max abs jerk [m/s3]",
        ],
        lines,
    )


def sumo_tables(rows: Sequence[dict[str, Any]], records: Sequence[dict[str, Any]]) -> list[str]:
    """Lane-change requests, hardest braking, background sanity, then the first failures."""
    lines = [
        [
            r["scenario"],
            r["planner"],
            "nominal" if r["nominal"] else f"family ({r['episodes']})",
            fmt(r.get("lane_changes_per_episode")),
            fmt(r.get("lane_change_requests_per_episode")),
            fmt(r.get("min_accel_mps2")),
            str(r.get("background_collisions", "–")),
            str(r.get("background_teleports", "–")),
            str(r.get("insertion_failures", "–")),
            fmt(r["wall_time_per_episode_s"], 3),
        ]
        for r in rows
    ]
    out = ["## SUMO details", ""] + table(
        [
            "scenario",
            "planner",
            "episodes",
            "lane changes",
            "lane-change requests",
            "min accel [m/s2]",
            "bg collisions",
            "bg teleports",
            "insertion failures",
            "wall/episode [s]",
        ],
        lines,
    )
    failures, seen = [], set()
    for r in records:
        key = (r["scenario"], r["planner"], r["outcome"], r["nominal"])
        if r["success"] or key in seen:
            continue
        seen.add(key)
        failures.append(
            f"- {r['scenario']} / {r['planner']} / seed {r['seed']}: **{r['outcome']}**: "
            f"{r['detail']}"
        )
    if failures:
        out += ["", "## Failures (first per scenario × planner × outcome)", ""] + failures
    return out


def share(value: float | None) -> str:
    return "–" if value is None else f"{100.0 * value:.1f}"


def pooled_plan_times_ms(
    records: Sequence[dict[str, Any]], planners: Sequence[str]
) -> dict[str, np.ndarray]:
    """All planning times per planner, over every episode of the run."""
    pooled = {}
    for planner in planners:
        chunks = [
            np.asarray(r.get("plan_times_ms", []), dtype=float)
            for r in records
            if r["planner"] == planner
        ]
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
        ratio = f"{median / base_median:.2f}" if base_median else "–"
        lines.append(
            [
                planner,
                str(times.size),
                fmt(median),
                fmt(float(np.percentile(times, 95))),
                fmt(float(times.max())),
                ratio,
            ]
        )
    return ["## Planning time (all episodes of this run)", ""] + table(
        ["planner", "plans", "median [ms]", "p95 [ms]", "max [ms]", "median / cor_mp median"],
        lines,
    )


def commonroad_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The CommonRoad scores: traffic mode, drivability-checker collisions, the planning
    problems' goals, at-fault collisions, progress against replaced drivers."""
    lines = [
        [
            r["scenario"],
            r["planner"],
            "nominal" if r["nominal"] else "family",
            str(r.get("traffic_mode")),
            str(r.get("dc_collisions")),
            fmt(r.get("cr_goal_reached_rate")),
            str(r.get("at_fault_collisions")),
            str(r.get("not_at_fault_collisions")),
            fmt(r.get("progress_ratio_mean")),
        ]
        for r in rows
    ]
    header = ["scenario", "planner", "case", "traffic", "collisions (drivability checker)"]
    header += ["goal reached (planning problem)", "at fault", "not at fault"]
    header += ["progress / replaced driver"]
    return ["## CommonRoad scores", ""] + table(header, lines)


def results_markdown(
    world: str,
    rows: Sequence[dict[str, Any]],
    records: Sequence[dict[str, Any]],
    planners: Sequence[str],
    plots: Sequence[str],
    command: str,
    wall_s: float,
    environment: str,
) -> str:
    """The whole results.md."""
    parts = [
        f"# Closed-loop evaluation: {WORLD_TITLES.get(world, world)}",
        "",
        f"Command: `{command}`",
        "",
        f"{len(records)} episodes, {wall_s:.1f} s wall-clock "
        f"({wall_s / max(1, len(records)):.3f} s per episode); {environment}.",
        "",
        "Success rates with their Wilson 95 % interval.",
        "",
    ]
    for nominal, title in ((True, "Nominal cases (the paper's)"), (False, "Randomised families")):
        part = [r for r in rows if r["nominal"] is nominal]
        if part:
            parts += [f"## {title}", ""] + outcome_table(part) + [""]
    parts += maneuver_table(rows) + [""]
    if world == "sim":
        parts += sim_tables(rows) + [""]
    elif world == "sumo":
        parts += sumo_tables(rows, records) + [""]
    elif world == "commonroad":
        parts += sim_tables(rows) + [""] + commonroad_table(rows) + [""]
    parts += runtime_table(records, planners)
    if plots:
        parts += ["", "## Plots", ""] + [f"![{name}](plots/{name})" for name in plots]
    return "\n".join(parts) + "\n"
