"""The straight scenarios on the curved runs' episodes: the same family draw, the same seeds.

An episode of ``<name>_curved`` with seed k draws what ``<name>`` draws with seed k (and
the planner's search gets the same seed), so running the straight scenario on the
curved run's seeds gives a paired comparison: what the bend alone changes.

    python docs/results/sumo_curved/paired_straight.py OUT.json [planner options...]
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor

CURVED = "lane_end_curved,exit_curved,intersection_left_turn_curved"
EPISODES = 200
JOBS = 2


def run(task_fields: dict) -> dict:
    """One episode of the straight twin of a curved task."""
    from cormcts_ros.tools.evaluate import world_sumo
    from cormcts_ros.tools.evaluate.tasks import EpisodeTask

    task = EpisodeTask(**task_fields)
    straight = dataclasses.replace(task, scenario=task.scenario.removesuffix("_curved"))
    record, _ = world_sumo.run(straight)
    return {k: record[k] for k in ("scenario", "seed", "outcome", "success")}


def main(out: str, options: list[str]) -> None:
    from cormcts_ros.tools.evaluate.cli import plan_tasks

    argv = ["--scenarios", CURVED, "--planners", "cor_mcts", "--episodes", str(EPISODES)]
    tasks = [t for t in plan_tasks(argv + ["--seed", "0", *options], "sumo") if not t.nominal]
    context = multiprocessing.get_context("spawn")  # libsumo is never forked
    with ProcessPoolExecutor(JOBS, mp_context=context) as pool:
        records = list(pool.map(run, [dataclasses.asdict(t) for t in tasks], chunksize=4))
    with open(out, "w", encoding="utf-8") as stream:
        json.dump(records, stream, indent=0)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
