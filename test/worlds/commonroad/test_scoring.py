"""Scoring: our overlap test against the drivability checker, solution files, goals."""

from __future__ import annotations

import math

import commonroad_dc.pycrcc as pycrcc
import numpy as np
import pytest
from commonroad.common.solution import CommonRoadSolutionReader

from cormcts_ros.planner import make_planner
from cormcts_ros.worlds.commonroad.boxes import boxes_overlap
from cormcts_ros.worlds.commonroad.convert import write_scenario_files
from cormcts_ros.worlds.commonroad.episode import run_commonroad_episode
from cormcts_ros.worlds.commonroad.episode_setup import problem_episode
from cormcts_ros.worlds.commonroad.scoring import ego_trajectory, goal_reached
from cormcts_ros.worlds.commonroad.traffic import TrafficMode

MARGIN_M = 0.01  # [m] pairs this close to touching are left out (touching is a matter of taste)


def _dc(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    x, y, yaw, length, width = a
    first = pycrcc.RectOBB(0.5 * length, 0.5 * width, yaw, x, y)
    x, y, yaw, length, width = b
    return bool(first.collide(pycrcc.RectOBB(0.5 * length, 0.5 * width, yaw, x, y)))


def _ours(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    x, y, yaw, length, width = b
    return bool(
        boxes_overlap(
            *a,
            np.array([x]),
            np.array([y]),
            np.array([yaw]),
            np.array([length]),
            np.array([width]),
        )[0]
    )


CRAFTED = [  # (ego box, other box, collide?)
    ((0.0, 0.0, 0.0, 4.5, 1.8), (4.4, 0.0, 0.0, 4.5, 1.8), True),  # rear end, 10 cm deep
    ((0.0, 0.0, 0.0, 4.5, 1.8), (4.6, 0.0, 0.0, 4.5, 1.8), False),  # 10 cm apart
    ((0.0, 0.0, 0.0, 4.5, 1.8), (0.0, 1.7, 0.0, 4.5, 1.8), True),  # side by side, overlapping
    ((0.0, 0.0, 0.0, 4.5, 1.8), (0.0, 1.9, 0.0, 4.5, 1.8), False),  # side by side, apart
    ((0.0, 0.0, 0.0, 4.5, 1.8), (3.0, 1.6, 0.3, 4.5, 1.8), True),  # a cut-in at 17 degrees
    ((0.0, 0.0, 0.0, 4.5, 1.8), (3.4, 2.6, 0.3, 4.5, 1.8), False),  # the same, 1 m further left
    ((0.0, 0.0, 0.0, 4.5, 1.8), (3.1, 0.0, 0.5 * math.pi, 4.5, 1.8), True),  # T-bone, 5 cm in
    ((0.0, 0.0, 0.0, 4.5, 1.8), (3.2, 0.0, 0.5 * math.pi, 4.5, 1.8), False),  # T-bone, 5 cm off
    ((0.0, 0.0, 0.8, 4.5, 1.8), (1.6, 1.6, -0.8, 4.5, 1.8), True),  # crossing at the front
    ((10.0, -3.0, 2.0, 12.0, 2.5), (5.0, 1.0, 2.0, 4.5, 1.8), False),  # a truck, parallel
]


@pytest.mark.parametrize("ego,other,expected", CRAFTED)
def test_drivability_checker_agrees_on_crafted_collisions(ego, other, expected):
    assert _dc(ego, other) is expected
    assert _ours(ego, other) is expected


def test_drivability_checker_agrees_on_random_pairs():
    rng = np.random.default_rng(15)
    compared = 0
    for _ in range(2000):
        a = (0.0, 0.0, rng.uniform(-math.pi, math.pi), rng.uniform(3, 12), rng.uniform(1.5, 2.6))
        b = (
            rng.uniform(-8, 8),
            rng.uniform(-5, 5),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(3, 12),
            rng.uniform(1.5, 2.6),
        )
        grown = b[:3] + (b[3] + 2 * MARGIN_M, b[4] + 2 * MARGIN_M)
        shrunk = b[:3] + (b[3] - 2 * MARGIN_M, b[4] - 2 * MARGIN_M)
        if _ours(a, grown) != _ours(a, shrunk):
            continue  # within a centimetre of touching
        compared += 1
        assert _ours(a, b) == _dc(a, b), (a, b)
    assert compared > 1900


@pytest.fixture(scope="module")
def exit_file(tmp_path_factory):
    return write_scenario_files("exit", tmp_path_factory.mktemp("exit"))[0]


def test_solution_is_written_and_reads_back(exit_file, tmp_path):
    episode = problem_episode(exit_file)
    run = run_commonroad_episode(
        episode, make_planner("cor_mcts"), TrafficMode.REPLAY, solutions_dir=str(tmp_path)
    )
    solution = CommonRoadSolutionReader.open(run.scores["solution_file"])
    [pps] = solution.planning_problem_solutions
    assert pps.planning_problem_id == episode.planning_problem_id
    states = pps.trajectory.state_list
    assert len(states) == len(run.log.ego)
    assert states[-1].position == pytest.approx(
        [run.log.ego[-1].x_m, run.log.ego[-1].y_m], abs=1e-3
    )
    assert str(solution.scenario_id) == episode.scenario_id


def test_goal_reached_follows_the_planning_problem(exit_file):
    episode = problem_episode(exit_file)
    run = run_commonroad_episode(episode, make_planner("cor_mcts"), TrafficMode.REPLAY)
    assert run.scores["cr_goal_reached"] is True
    first_second = [p for p in run.log.ego if p.time_step <= 10]  # still far from the exit
    assert goal_reached(episode.planning_problem, first_second) is False
    assert ego_trajectory(first_second).final_state.time_step == 10
