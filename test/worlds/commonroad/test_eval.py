"""The converter's files and ``eval --world commonroad`` on them."""

from __future__ import annotations

import json

import pytest

from cormcts_ros.tools.evaluate.cli import main
from cormcts_ros.tools.evaluate.tasks import episode_seed
from cormcts_ros.worlds.commonroad.convert import SourceTag
from cormcts_ros.worlds.commonroad.convert import main as convert_main
from cormcts_ros.worlds.commonroad.files import read_commonroad
from cormcts_ros.worlds.scenario import load_scenario, sample_instance


@pytest.fixture(scope="module")
def lane_end_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("lane_end")
    assert convert_main(["lane_end", str(out), "--episodes", "2", "--seed", "3"]) == 0
    return out


def test_converted_files_hold_the_instance(lane_end_dir):
    files = sorted(lane_end_dir.glob("*.xml"))
    assert [f.name for f in files] == [
        "lane_end__0000.xml",
        "lane_end__0001.xml",
        "lane_end__nominal.xml",
    ]
    scenario, problems = read_commonroad(lane_end_dir / "lane_end__0001.xml")
    seed = episode_seed(3, "lane_end", 1)
    assert SourceTag.parse(scenario.source) == SourceTag("lane_end", False, 1, seed)
    instance = sample_instance(load_scenario("lane_end"), seed)
    assert len(scenario.dynamic_obstacles) == len(instance.vehicles)
    assert len(problems.planning_problem_dict) == 1
    steps = round(instance.duration_s / scenario.dt)
    lead = scenario.dynamic_obstacles[0]
    assert lead.prediction.trajectory.final_state.time_step == steps


def _records(out):
    lines = (out / "episodes.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines]


def test_eval_runs_the_files_with_the_own_worlds_seeds(lane_end_dir, tmp_path):
    out = tmp_path / "eval"
    args = ["--world", "commonroad", "--scenarios", str(lane_end_dir), "--planners", "idm_mobil"]
    args += ["--traffic", "reactive", "--jobs", "1", "--quiet", "--out", str(out)]
    assert main(args) == 0
    records = _records(out)
    assert sorted((r["nominal"], r["episode"]) for r in records) == [
        (False, 0),
        (False, 1),
        (True, 0),
    ]
    family = next(r for r in records if not r["nominal"] and r["episode"] == 1)
    assert family["seed"] == episode_seed(3, "lane_end", 1)
    assert all(r["traffic_mode"] == "reactive" and r["outcome"] != "error" for r in records)
    assert {r["scenario"] for r in records} == {"lane_end"}
    assert len(list((out / "solutions").glob("*.xml"))) == 3
    rows = json.loads((out / "results.json").read_text())
    assert {row["world"] for row in rows} == {"commonroad"}
    assert all("dc_collisions" in row and "at_fault_collisions" in row for row in rows)
    assert "CommonRoad scores" in (out / "results.md").read_text()


def test_eval_ego_from_recorded_vehicles(lane_end_dir, tmp_path):
    out = tmp_path / "recorded"
    args = ["--world", "commonroad", "--scenarios", str(lane_end_dir / "lane_end__nominal.xml")]
    args += ["--planners", "idm_mobil", "--ego-from-recorded", "all", "--min-recorded-s", "10"]
    args += ["--jobs", "1", "--quiet", "--out", str(out)]
    assert main(args) == 0
    [record] = _records(out)  # the nominal case records one vehicle, the lead
    assert record["replaced_vehicle_id"] is not None and not record["nominal"]
    assert record["recorded_progress_m"] > 300.0
    assert record["progress_ratio"] == pytest.approx(
        record["progress_m"] / record["recorded_progress_m"], rel=1e-3
    )


@pytest.mark.parametrize(
    "args",
    [
        ["--world", "sim", "--traffic", "replay"],
        ["--world", "sumo", "--traffic", "reactive"],
        ["--world", "commonroad", "--scenarios", "x.xml", "--traffic", "non_reactive"],
        ["--world", "commonroad"],
        ["--world", "commonroad", "--scenarios", "/nonexistent/dir"],
        ["--world", "commonroad", "--scenarios", "x.xml", "--min-recorded-s", "3"],
    ],
)
def test_eval_rejects_what_the_world_cannot_run(args):
    assert main(args + ["--quiet"]) == 2
