"""The episode tracer replays exactly the episode eval runs, and prints it."""

from __future__ import annotations

import io
import re

from cormcts_ros.tools import trace_episode
from cormcts_ros.tools.evaluate import world_sim


def test_the_traced_episode_is_the_one_eval_runs() -> None:
    args = ["lane_end", "--episode", "3", "--every-s", "2.0"]
    task = trace_episode.episode_task(trace_episode.build_parser().parse_args(args))
    assert (
        not task.nominal
        and task.episode == 3
        and task.planner_config["search"]["seed"] == task.seed
    )
    record, _ = world_sim.run(task)
    out = io.StringIO()
    assert trace_episode.main(args, out) == 0
    lines = out.getvalue().splitlines()
    assert lines[-1].startswith(
        f"OUTCOME {record['outcome']} (lane_end, episode 3, seed {task.seed})"
    )
    times = [float(re.match(r"t=\s*([0-9.]+)", line).group(1)) for line in lines[:-1]]
    assert times[:3] == [0.0, 2.0, 4.0]  # one line per print period
    assert len(times) == int(record["duration_s"] // 2.0) + 1


def test_a_bad_episode_is_refused() -> None:
    assert trace_episode.main(["lane_end", "--episode", "-1"], io.StringIO()) == 2
