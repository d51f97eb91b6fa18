"""The paper's nominal scenarios as single decisions (DESIGN.md §5).

COR-MP, looking one maneuver 5 s ahead, overtakes the slow vehicle; COR-MCTS, looking
several maneuvers ahead, sees the lane end / exit / turn lane and keeps its lane; with
nothing ending within reach it does overtake. Checked over ten seeds so that no single
lucky draw of the expansion order carries the result.
"""

import dataclasses

import pytest

from cormcts_ros.planner import Maneuver, PlannerConfig, make_planner
from support.scenes import nominal_scene

SEEDS = range(10)


def mcts_decisions(name, **search):
    sc = nominal_scene(name)
    cfg = PlannerConfig()
    out = []
    for seed in SEEDS:
        search_cfg = dataclasses.replace(cfg.search, seed=seed, **search)
        out.append(
            make_planner("cor_mcts", dataclasses.replace(cfg, search=search_cfg)).plan(sc).maneuver
        )
    return out


@pytest.mark.parametrize(
    "name, overtake",
    [
        ("lane_end", Maneuver.CHANGE_LANE_LEFT),
        ("exit", Maneuver.CHANGE_LANE_LEFT),
        ("intersection_left_turn", Maneuver.CHANGE_LANE_RIGHT),
    ],
)
def test_cor_mp_overtakes_but_cor_mcts_keeps_its_lane(name, overtake):
    assert make_planner("cor_mp").plan(nominal_scene(name)).maneuver is overtake
    decisions = mcts_decisions(name)
    assert not any(m.is_lane_change for m in decisions), decisions


@pytest.mark.parametrize("node_budget", [50, 1000])
def test_cor_mcts_overtakes_on_the_open_road(node_budget):
    assert (
        make_planner("cor_mp").plan(nominal_scene("open_road")).maneuver
        is Maneuver.CHANGE_LANE_LEFT
    )
    decisions = mcts_decisions("open_road", node_budget=node_budget)
    assert all(m is Maneuver.CHANGE_LANE_LEFT for m in decisions), decisions


def test_deeper_search_still_keeps_the_lane_on_the_lane_end():
    decisions = mcts_decisions("lane_end", node_budget=1000)
    assert not any(m.is_lane_change for m in decisions), decisions
