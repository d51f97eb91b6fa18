"""The sumo_eval command: options, parallel workers, results.json rows and results.md."""

from __future__ import annotations

import json

import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

from cormcts_ros.planner import Agent, EgoState, Lane, Maneuver, Road, Scene  # noqa: E402
from cormcts_ros.planner.decision import Decision, ManeuverValue  # noqa: E402
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS  # noqa: E402
from cormcts_ros.planner.supervisor import TacticalSupervisor  # noqa: E402
from cormcts_ros.tools.evaluate import sumo_world as sumo_eval  # noqa: E402
from cormcts_ros.worlds.sumo.policies import PlannerPolicy, make_policy  # noqa: E402

ROW_KEYS = {"scenario", "planner", "nominal", "episodes", "success_rate", "collisions", "stuck", "missed",
            "teleports", "mean_speed_mps", "plan_time_median_ms"}


def _rows(out) -> dict[tuple[str, str], dict]:
    rows = json.loads((out / "results.json").read_text())
    return {(r["scenario"], r["planner"]): r for r in rows}


def test_family_sweep_in_two_worker_processes(tmp_path) -> None:
    out = tmp_path / "sweep"
    code = sumo_eval.main(["--scenarios", "lane_end,exit", "--planners", "scripted_keep_lane,scripted_always_left",
                           "--episodes", "2", "--seed", "40", "--out", str(out), "--jobs", "2", "--quiet"])
    assert code == 0
    rows = _rows(out)
    assert set(rows) == {(s, p) for s in ("lane_end", "exit") for p in ("scripted_keep_lane", "scripted_always_left")}
    for row in rows.values():
        assert ROW_KEYS <= set(row) and row["episodes"] == 2 and row["nominal"] is False and row["errors"] == 0
    assert rows[("lane_end", "scripted_keep_lane")]["success_rate"] == 1.0
    assert rows[("exit", "scripted_keep_lane")]["success_rate"] == 1.0
    assert rows[("exit", "scripted_always_left")]["missed"] == 2
    episodes = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted(e["seed"] for e in episodes if e["scenario"] == "exit" and e["planner"] == "scripted_keep_lane") \
        == [40, 41]
    md = (out / "results.md").read_text()
    assert "| lane_end | scripted_keep_lane | 2 | 100.0 % |" in md and "--episodes 2" in md


def test_nominal_runs_one_deterministic_episode(tmp_path) -> None:
    out = tmp_path / "nominal"
    assert sumo_eval.main(["--scenarios", "lane_end", "--planners", "scripted_always_left", "--episodes", "5",
                           "--nominal", "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    row = _rows(out)[("lane_end", "scripted_always_left")]
    assert row["nominal"] is True and row["episodes"] == 1 and row["stuck"] == 1 and row["success_rate"] == 0.0


def test_unknown_names_are_rejected(tmp_path, capsys) -> None:
    assert sumo_eval.main(["--planners", "banana", "--out", str(tmp_path), "--quiet"]) == 2
    assert "unknown 'banana'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        sumo_eval.main(["--episodes", "0"])


def test_planner_options_reach_every_episode(tmp_path) -> None:
    config = tmp_path / "planner.yaml"
    config.write_text("search: {exploration_c: 0.5}\n")
    args = sumo_eval.parse_args(["--scenarios", "exit", "--planners", "cor_mcts", "--episodes", "2",
                                 "--planner-config", str(config), "--node-budget", "123", "--tree-reuse"])
    tasks = sumo_eval.make_tasks(args, ["exit"], ["cor_mcts"])
    assert len(tasks) == 2
    for task in tasks:
        assert task.planner_config["search"]["node_budget"] == 123
        assert task.planner_config["search"]["exploration_c"] == 0.5
        assert task.planner_config["reuse"]["enabled"] is True


def test_invalid_planner_options_are_rejected(tmp_path, capsys) -> None:
    assert sumo_eval.main(["--planners", "cor_mcts", "--node-budget", "1", "--out", str(tmp_path), "--quiet"]) == 2
    assert "search.node_budget" in capsys.readouterr().err


def test_supervisor_option_reaches_every_episode() -> None:
    on = sumo_eval.make_tasks(sumo_eval.parse_args(["--episodes", "2", "--supervisor"]), ["exit"], ["cor_mcts"])
    off = sumo_eval.make_tasks(sumo_eval.parse_args(["--episodes", "2"]), ["exit"], ["cor_mcts"])
    assert [t.supervisor for t in on] == [True, True] and [t.supervisor for t in off] == [False, False]


class AlwaysLeft:
    """A planner that always asks for the left lane, whatever is there."""

    def plan(self, scene, now_s=None):
        values = tuple(ManeuverValue(m, True, 0.5, 0.9 if m is Maneuver.CHANGE_LANE_LEFT else 0.5, 4.5, 5)
                       for m in ALL_MANEUVERS)
        return Decision(Maneuver.CHANGE_LANE_LEFT, values, "always_left", 7, 1, 6, 0.001,
                        (Maneuver.CHANGE_LANE_LEFT,), "node_budget", 5.0)


def test_supervised_policy_refuses_a_lane_change_into_a_vehicle_alongside() -> None:
    """A vehicle 6 m behind in the left lane, 4 m/s faster: the supervisor's RSS gate turns
    the planner's CHANGE_LANE_LEFT into a keep-lane maneuver; without it the change is sent."""
    road = Road((Lane(), Lane()))
    scene = Scene.build(EgoState(0.0, 0.0, 8.0), [Agent(3, -6.0, road.lane_center_d_m(1), 12.0)], road)
    plain = PlannerPolicy("always_left", AlwaysLeft())
    supervised = PlannerPolicy("always_left", AlwaysLeft(), supervisor=TacticalSupervisor())
    assert plain.decide(scene, 0.0)[0] is Maneuver.CHANGE_LANE_LEFT
    assert supervised.decide(scene, 0.0)[0] is not Maneuver.CHANGE_LANE_LEFT
    assert make_policy("cor_mcts", 1, supervised=True).supervisor is not None
    assert make_policy("cor_mcts", 1).supervisor is None
