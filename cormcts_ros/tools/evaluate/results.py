"""Episode records -> result rows -> files: one writer for every world.

An episode record is a flat, JSON-ready dict; every world gives the common keys
(``world, scenario, planner, nominal, episode, seed, outcome, success, detail,
duration_s, distance_m, mean_speed_mps, lane_changes, lane_changes_per_km,
time_to_complete_s, plans, plan_times_ms, decision_digest, supervisor, wall_time_s``,
and the lane-change / speed-command metrics of :mod:`cormcts_ros.worlds.maneuver_metrics`)
plus its own (the own world's comfort and stability metrics, SUMO's background-traffic
counts). One row aggregates the records of one world x scenario x planner x
nominal/family: the success rate with its Wilson 95 % interval, outcome counts, speeds
and planning times for all worlds, the world's own aggregates beside them.

Written to the output directory: ``results.json`` (rows), ``results.md`` (tables, with the
command), ``episodes.jsonl`` and ``episodes.parquet`` (one record per episode; the
Parquet file carries the command and the world in its metadata).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from cormcts_ros.worlds.maneuver_metrics import aggregate_maneuver_metrics

WILSON_Z = 1.96  # [-] 95 % two-sided
ERROR_OUTCOME = "error"  # an episode that raised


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


def _mean(values: Iterable[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def common_row(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The keys every world's row has."""
    first = records[0]
    n = len(records)
    ok = [r for r in records if r["outcome"] != ERROR_OUTCOME]
    outcomes = [r["outcome"] for r in records]
    successes = sum(1 for r in records if r["success"])
    low, high = wilson_interval(successes, n)
    plan_ms = np.asarray([t for r in ok for t in r.get("plan_times_ms", [])], dtype=float)
    distance_km = sum(r["distance_m"] for r in ok) / 1000.0
    return {
        "world": first["world"],
        "scenario": first["scenario"],
        "planner": first["planner"],
        "nominal": first["nominal"],
        "episodes": n,
        "success_rate": successes / n,
        "success_ci95": [round(low, 4), round(high, 4)],
        "collisions": outcomes.count("collision"),
        "stuck": outcomes.count("stuck"),
        "missed": outcomes.count("missed_exit") + outcomes.count("missed_turn"),
        "off_road": outcomes.count("off_road"),
        "timeouts": outcomes.count("timeout"),
        "teleports": outcomes.count("teleport"),
        "errors": outcomes.count(ERROR_OUTCOME),
        "mean_speed_mps": _mean(r["mean_speed_mps"] for r in ok),
        "time_to_complete_s": _mean(r["time_to_complete_s"] for r in ok),
        "lane_changes_per_km": sum(r["lane_changes"] for r in ok) / distance_km
        if distance_km > 0
        else 0.0,
        "plan_time_median_ms": float(np.median(plan_ms)) if plan_ms.size else None,
        "plan_time_p95_ms": float(np.percentile(plan_ms, 95)) if plan_ms.size else None,
        "plan_time_max_ms": float(np.max(plan_ms)) if plan_ms.size else None,
        "plans": int(plan_ms.size),
        "supervisor": bool(first.get("supervisor", False)),
        "wall_time_per_episode_s": _mean(r.get("wall_time_s") for r in records),
        **aggregate_maneuver_metrics(ok),
    }


def sim_extras(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The own world's aggregates: comfort, time to collision, decision stability, AEB."""
    from cormcts_ros.worlds.sim.metrics import aggregate

    return aggregate(records)


def sumo_extras(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """SUMO's aggregates: lane-change requests, hardest braking, background-traffic sanity."""
    ok = [r for r in records if r["outcome"] != ERROR_OUTCOME]
    if not ok:
        return {}
    return {
        "lane_changes_per_episode": round(float(np.mean([r["lane_changes"] for r in ok])), 2),
        "lane_change_requests_per_episode": round(
            float(np.mean([r["lane_change_requests"] for r in ok])), 2
        ),
        "min_accel_mps2": round(min(r["min_accel_mps2"] for r in ok), 2),
        "background_collisions": sum(r["background_collisions"] for r in ok),
        "background_teleports": sum(r["background_teleports"] for r in ok),
        "insertion_failures": sum(r["insertion_failures"] for r in ok),
    }


def commonroad_extras(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The CommonRoad world's aggregates (:mod:`.world_commonroad`)."""
    from cormcts_ros.tools.evaluate.world_commonroad import commonroad_extras as extras

    return extras(records)


WORLD_EXTRAS = {"sim": sim_extras, "sumo": sumo_extras, "commonroad": commonroad_extras}


def aggregate(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per world x scenario x planner x nominal/family, in first-seen order."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["world"], r["scenario"], r["planner"], r["nominal"]), []).append(r)
    rows = []
    for (world, *_), group in groups.items():
        row = common_row(group)
        row.update(WORLD_EXTRAS[world](group))
        rows.append(row)
    return rows


def sort_records(
    records: list[dict[str, Any]], scenarios: Sequence[str], planners: Sequence[str]
) -> None:
    """Command-line order: scenario, then nominal before the family, planner, episode."""
    records.sort(
        key=lambda r: (
            scenarios.index(r["scenario"]) if r["scenario"] in scenarios else len(scenarios),
            not r["nominal"],
            planners.index(r["planner"]),
            r["episode"],
        )
    )


def _parquet_column(values: list[Any]):
    import pyarrow as pa

    if any(isinstance(v, dict) for v in values):
        return pa.array(
            [None if v is None else json.dumps(v, sort_keys=True) for v in values],
            type=pa.string(),
        )
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else json.dumps(v) for v in values], type=pa.string())


def write_parquet(path: Path, records: Sequence[dict[str, Any]], metadata: dict[str, str]) -> None:
    """One row per episode; nested mappings (rule counts, maneuver counts) as JSON strings."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    keys: list[str] = []
    for record in records:
        keys += [k for k in record if k not in keys]
    table = pa.table({key: _parquet_column([r.get(key) for r in records]) for key in keys})
    table = table.replace_schema_metadata({k.encode(): v.encode() for k, v in metadata.items()})
    pq.write_table(table, path)


def read_episodes(path: Path) -> list[dict[str, Any]]:
    """The records of an ``episodes.parquet`` file (JSON-string columns stay strings)."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_results(
    out: Path,
    records: list[dict[str, Any]],
    rows: list[dict[str, Any]],
    markdown: str,
    metadata: dict[str, str],
) -> None:
    """results.json, results.md, episodes.jsonl and episodes.parquet in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(
        json.dumps([{k: _json_safe(v) for k, v in row.items()} for row in rows], indent=1) + "\n",
        encoding="utf-8",
    )
    (out / "results.md").write_text(markdown, encoding="utf-8")
    with open(out / "episodes.jsonl", "w", encoding="utf-8") as stream:
        for record in records:
            stream.write(json.dumps({k: _json_safe(v) for k, v in record.items()}) + "\n")
    write_parquet(out / "episodes.parquet", records, metadata)
