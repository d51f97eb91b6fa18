"""The round trip's table: the own world and the CommonRoad world on the same episodes.

    python docs/results/commonroad/round_trip.py OWN_OUT_DIR COMMONROAD_OUT_DIR

Both directories are ``eval --out`` folders (their ``episodes.jsonl``, or the
``episodes.parquet`` kept in docs/results); episodes are paired
by scenario, case (nominal / family) and episode index. Prints a markdown table: per
scenario the nominal outcomes, both success rates, their difference and how many
episodes ended the same way.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path


def episodes(out_dir: str) -> dict[tuple[str, bool, int], dict]:
    jsonl = Path(out_dir) / "episodes.jsonl"
    if jsonl.exists():
        records = [json.loads(line) for line in jsonl.read_text().splitlines()]
    else:
        import pyarrow.parquet as pq

        records = pq.read_table(Path(out_dir) / "episodes.parquet").to_pylist()
    return {(r["scenario"], bool(r["nominal"]), int(r["episode"])): r for r in records}


def main(own_dir: str, commonroad_dir: str) -> None:
    own, cr = episodes(own_dir), episodes(commonroad_dir)
    by_scenario: dict[str, list[tuple[dict, dict]]] = defaultdict(list)
    nominal: dict[str, tuple[str, str]] = {}
    for key in sorted(own.keys() & cr.keys()):
        scenario, is_nominal, _ = key
        if is_nominal:
            nominal[scenario] = (own[key]["outcome"], cr[key]["outcome"])
        else:
            by_scenario[scenario].append((own[key], cr[key]))
    print(
        "| scenario | nominal: own / CommonRoad | family n | own success [%] "
        "| CommonRoad success [%] | difference [points] | same outcome "
        "| CR collisions (ours / drivability checker) | at fault |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    total_own = total_cr = total_n = 0
    for scenario, pairs in sorted(by_scenario.items()):
        n = len(pairs)
        own_ok = sum(o["success"] for o, _ in pairs)
        cr_ok = sum(c["success"] for _, c in pairs)
        same = sum(o["outcome"] == c["outcome"] for o, c in pairs)
        ours = sum(c["outcome"] == "collision" for _, c in pairs)
        checker = sum(bool(c.get("dc_collision")) for _, c in pairs)
        at_fault = sum(bool(c.get("at_fault")) for _, c in pairs)
        own_outcome, cr_outcome = nominal.get(scenario, ("-", "-"))
        print(
            f"| {scenario} | {own_outcome} / {cr_outcome} | {n} | {100.0 * own_ok / n:.1f} "
            f"| {100.0 * cr_ok / n:.1f} | {100.0 * (cr_ok - own_ok) / n:+.1f} | {same}/{n} "
            f"| {ours} / {checker} | {at_fault} |"
        )
        total_own, total_cr, total_n = total_own + own_ok, total_cr + cr_ok, total_n + n
    if total_n:
        print(
            f"\nall families: own {100.0 * total_own / total_n:.1f} %, CommonRoad "
            f"{100.0 * total_cr / total_n:.1f} % "
            f"({100.0 * (total_cr - total_own) / total_n:+.1f} points), n = {total_n}"
        )


if __name__ == "__main__":
    main(*sys.argv[1:3])
