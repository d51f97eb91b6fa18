"""Aggregating SUMO episodes into table rows, and writing results.md / results.json.

One row per (scenario, planner, nominal). Keys shared with the closed-loop evaluation:
``scenario, planner, nominal, episodes, success_rate, collisions, stuck, mean_speed_mps,
plan_time_median_ms``; plus ``missed`` (exits / turns missed), ``teleports`` (ego
teleported by SUMO), ``timeouts``, ``errors`` (episodes that raised), a Wilson 95 %
interval of the success rate, planning-time p95 / max, background-traffic sanity counts
(collisions and teleports among SUMO's own vehicles, vehicles SUMO could not insert) and
the wall time per episode.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from cormcts_ros.worlds.sumo.harness import EpisodeResult, Outcome

ERROR_OUTCOME = "error"
WILSON_Z = 1.96  # [-] 95 % two-sided


def wilson_interval(successes: int, n: int) -> tuple[float, float]:
    """Wilson score interval of a success rate (95 %)."""
    if n == 0:
        return 0.0, 0.0
    z = WILSON_Z
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _count(results: list[EpisodeResult], outcome: str) -> int:
    return sum(1 for r in results if r.outcome == outcome)


def _percentile(values: list[float], q: float) -> float | None:
    return round(float(np.percentile(values, q)), 3) if values else None


def aggregate(results: Iterable[EpisodeResult]) -> list[dict[str, Any]]:
    """Table rows, one per (scenario, planner, nominal), in first-seen order."""
    groups: dict[tuple[str, str, bool], list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault((r.scenario, r.planner, r.nominal), []).append(r)
    return [_row(key, sorted(group, key=lambda r: r.seed)) for key, group in groups.items()]


def _row(key: tuple[str, str, bool], group: list[EpisodeResult]) -> dict[str, Any]:
    scenario, planner, nominal = key
    n = len(group)
    ok = [r for r in group if r.outcome != ERROR_OUTCOME]
    successes = _count(group, Outcome.SUCCESS.value)
    low, high = wilson_interval(successes, n)
    plan_times = [t for r in ok for t in r.plan_times_ms]
    done = [r for r in ok if r.outcome == Outcome.SUCCESS.value]
    return {
        "scenario": scenario, "planner": planner, "nominal": nominal, "episodes": n,
        "success_rate": round(successes / n, 4) if n else 0.0,
        "success_ci95": [round(low, 4), round(high, 4)],
        "collisions": _count(group, Outcome.COLLISION.value),
        "stuck": _count(group, Outcome.STUCK.value),
        "missed": _count(group, Outcome.MISSED.value),
        "teleports": _count(group, Outcome.TELEPORT.value),
        "timeouts": _count(group, Outcome.TIMEOUT.value),
        "errors": _count(group, ERROR_OUTCOME),
        "mean_speed_mps": round(float(np.mean([r.mean_speed_mps for r in ok])), 3) if ok else None,
        "mean_time_to_success_s": round(float(np.mean([r.sim_time_s for r in done])), 2) if done else None,
        "lane_changes_per_episode": round(float(np.mean([r.lane_changes for r in ok])), 2) if ok else None,
        "lane_change_requests_per_episode": round(float(np.mean([r.lane_change_requests for r in ok])), 2)
        if ok else None,
        "min_accel_mps2": round(min(r.min_accel_mps2 for r in ok), 2) if ok else None,
        "plan_time_median_ms": _percentile(plan_times, 50),
        "plan_time_p95_ms": _percentile(plan_times, 95),
        "plan_time_max_ms": round(max(plan_times), 3) if plan_times else None,
        "decisions": sum(r.decisions for r in ok),
        "background_collisions": sum(r.background_collisions for r in ok),
        "background_teleports": sum(r.background_teleports for r in ok),
        "insertion_failures": sum(r.insertion_failures for r in ok),
        "wall_time_per_episode_s": round(float(np.mean([r.wall_time_s for r in group])), 3) if group else None,
    }


MD_COLUMNS = (
    ("scenario", "scenario"), ("planner", "planner"), ("episodes", "n"), ("success_rate", "success"),
    ("success_ci95", "95% CI"), ("collisions", "collisions"), ("stuck", "stuck"), ("missed", "missed"),
    ("teleports", "teleports"), ("timeouts", "timeouts"), ("errors", "errors"), ("mean_speed_mps", "mean speed [m/s]"),
    ("lane_changes_per_episode", "lane changes"), ("min_accel_mps2", "min accel [m/s²]"),
    ("plan_time_median_ms", "plan median [ms]"), ("plan_time_p95_ms", "plan p95 [ms]"),
    ("background_collisions", "bg collisions"), ("wall_time_per_episode_s", "wall/episode [s]"),
)


def _cell(key: str, value: Any) -> str:
    if value is None:
        return "–"
    if key == "success_rate":
        return f"{100.0 * value:.1f} %"
    if key == "success_ci95":
        return f"{100.0 * value[0]:.0f}–{100.0 * value[1]:.0f} %"
    return str(value)


def markdown(rows: list[dict[str, Any]], command: str, failures: list[EpisodeResult], sumo_version: str) -> str:
    """results.md: the command, one table per nominal/family, then sample failure details."""
    lines = ["# SUMO closed-loop evaluation", "", f"Command: `{command}`", "",
             f"SUMO {sumo_version} (libsumo, in-process); outcomes judged from SUMO's state (docs/sumo.md).", ""]
    for nominal in (True, False):
        part = [r for r in rows if r["nominal"] is nominal]
        if not part:
            continue
        lines += [f"## {'Nominal (paper) cases' if nominal else 'Randomised families'}", "",
                  "| " + " | ".join(title for _, title in MD_COLUMNS) + " |",
                  "|" + "|".join("---" for _ in MD_COLUMNS) + "|"]
        lines += ["| " + " | ".join(_cell(k, r.get(k)) for k, _ in MD_COLUMNS) + " |" for r in part]
        lines.append("")
    if failures:
        lines += ["## Failures (first per scenario × planner × outcome)", ""]
        seen: set[tuple[str, str, str, bool]] = set()
        for f in failures:
            key = (f.scenario, f.planner, f.outcome, f.nominal)
            if key in seen:
                continue
            seen.add(key)
            lines.append(f"- {f.scenario} / {f.planner} / seed {f.seed}: **{f.outcome}**: {f.detail}")
        lines.append("")
    return "\n".join(lines)


def write_results(out_dir: Path, results: list[EpisodeResult], command: str, sumo_version: str) -> list[dict]:
    """Write results.json (rows), results.md and episodes.jsonl (one line per episode)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = aggregate(results)
    (out_dir / "results.json").write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    failures = [r for r in sorted(results, key=lambda r: (r.scenario, r.planner, r.seed)) if not r.success]
    (out_dir / "results.md").write_text(markdown(rows, command, failures, sumo_version), encoding="utf-8")
    with open(out_dir / "episodes.jsonl", "w", encoding="utf-8") as stream:
        for r in results:
            record = asdict(r)
            record.pop("plan_times_ms")
            stream.write(json.dumps(record) + "\n")
    return rows
