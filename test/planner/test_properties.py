"""Property-based tests (hypothesis) of the planner core and the TacticalSupervisor.

For any ego / agent values -- finite or not, far off the road, overlapping the ego,
standing or driving backwards -- and for empty or huge (1,000) agent lists:

- ``plan`` never raises and always returns a well-formed :class:`Decision`;
- a lane change is only chosen when the target lane exists at the ego's station;
- the search stops within its deadline plus one expansion, on an injected clock that
  advances a fixed tick per call (so time is counted in clock reads, not wall time);
- the supervisor, stepped on the planner's decision, never raises and never commands a
  lane change into a lane that does not exist either.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cormcts_ros.planner import (
    Agent,
    Decision,
    EgoState,
    Lane,
    Maneuver,
    PlannerConfig,
    Road,
    Scene,
    make_planner,
)
from cormcts_ros.planner.step_model import reference_lane
from cormcts_ros.planner.supervisor import TacticalSupervisor
from support.strategies import ANY_FLOAT, scenes

TICK_S = 1e-3  # [s] the fake clock advances this much per read
DEADLINE_S = 0.02  # [s] time budget of every plan (20 ticks)
PLANNERS = ("cor_mcts", "cor_mcts_no_pruning", "cor_mp")
SETTINGS = settings(
    max_examples=100,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    database=None,
)
HUGE_AGENTS = 1000


class TickClock:
    """A clock that advances ``TICK_S`` on every read: a plan's elapsed time = its clock reads."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        now = self.now_s
        self.now_s += TICK_S
        return now


def planner_config(seed: int) -> PlannerConfig:
    base = PlannerConfig()
    search = dataclasses.replace(
        base.search, node_budget=10_000, time_budget_s=DEADLINE_S, seed=seed
    )
    return dataclasses.replace(base, search=search)


def lane_change_target_exists(scene: Scene, maneuver: Maneuver) -> bool:
    """True unless ``maneuver`` changes into a lane that does not exist at the ego's station.

    Lane changes are relative to the ego's reference lane (the lane being entered while it
    moves laterally, see evaluation.reference_lane)."""
    if not maneuver.is_lane_change:
        return True
    road = scene.road
    target = reference_lane(road, scene.ego.d_m, scene.ego.heading_rad) + maneuver.lane_offset
    return road.lane_exists(target, scene.ego.s_m)


def describe(scene: Scene) -> str:
    return (
        f"ego={scene.ego} agents={scene.agents.to_agents()[:5]}... ({len(scene.agents)}) "
        f"lanes={scene.road.lanes}"
    )


def check_plan(planner_name: str, scene: Scene, seed: int) -> Decision:
    clock = TickClock()
    decision = make_planner(planner_name, planner_config(seed), clock=clock).plan(scene)
    assert isinstance(decision, Decision), describe(scene)
    assert isinstance(decision.maneuver, Maneuver)
    assert [v.maneuver for v in decision.values] == list(Maneuver), describe(scene)
    assert lane_change_target_exists(scene, decision.maneuver), (
        decision.maneuver,
        decision.reason,
        describe(scene),
    )
    # the deadline check reads the clock once per expansion; the end of the plan reads it once more
    assert decision.elapsed_s <= DEADLINE_S + 2 * TICK_S + 1e-12, (
        decision.elapsed_s,
        decision.stop_reason,
    )
    return decision


@pytest.mark.parametrize("planner_name", PLANNERS)
@SETTINGS
@given(scene=scenes(), seed=st.integers(0, 2**31 - 1))
def test_any_scene_gives_a_valid_decision_within_the_deadline(
    planner_name: str, scene: Scene, seed: int
) -> None:
    check_plan(planner_name, scene, seed)


@settings(
    max_examples=8,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    database=None,
)
@given(
    scene=scenes(max_agents=0), agent_seed=st.integers(0, 2**31 - 1), with_bad_values=st.booleans()
)
def test_a_thousand_agents_give_a_valid_decision_within_the_deadline(
    scene: Scene, agent_seed: int, with_bad_values: bool
) -> None:
    rng = np.random.default_rng(
        agent_seed
    )  # 1,000 agents drawn by hypothesis would be too much data
    lanes = np.array([scene.road.lane_center_d_m(i) for i in range(scene.road.lane_count)])
    s = rng.uniform(-150.0, 300.0, HUGE_AGENTS)
    d = lanes[rng.integers(0, lanes.size, HUGE_AGENTS)] + rng.normal(0.0, 0.5, HUGE_AGENTS)
    v = rng.uniform(-5.0, 20.0, HUGE_AGENTS)
    if with_bad_values:  # a sprinkling of non-finite values
        for column in (s, d, v):
            column[rng.integers(0, HUGE_AGENTS, 20)] = rng.choice([np.nan, np.inf, -np.inf], 20)
    agents = [Agent(k, float(s[k]), float(d[k]), float(v[k])) for k in range(HUGE_AGENTS)]
    crowded = Scene.build(scene.ego, agents, scene.road, scene.mission)
    for name in ("cor_mcts", "cor_mp"):
        check_plan(name, crowded, 0)


@SETTINGS
@given(
    first=scenes(),
    second=scenes(),
    seed=st.integers(0, 1000),
    now_s=st.one_of(st.floats(0.0, 1e6), ANY_FLOAT),
)
def test_supervisor_never_raises_and_never_commands_a_missing_lane(
    first: Scene, second: Scene, seed: int, now_s: float
) -> None:
    supervisor = TacticalSupervisor()
    planner = make_planner("cor_mcts", planner_config(seed), clock=TickClock())
    for k, scene in enumerate((first, first, second)):  # a repeat exercises commitment and hold
        out = supervisor.step(scene, planner.plan(scene), now_s + 0.2 * k)
        assert isinstance(out.maneuver, Maneuver), describe(scene)
        if k < 2 or out.rule not in (
            "commit",
            "abort",
        ):  # those continue a change begun in another scene
            assert lane_change_target_exists(scene, out.maneuver), (
                out.rule,
                out.reason,
                describe(scene),
            )


def test_no_pruning_never_changes_into_an_ended_lane() -> None:
    """Regression: without pruning every keep-lane node failed here and the decision picked
    CHANGE_LANE_LEFT into the lane that had ended; the decision is now limited to maneuvers
    feasible at the root whose first step does not fail."""
    road = Road((Lane(3.5, 50.0 / 3.6), Lane(3.5, 50.0 / 3.6, end_s_m=110.0)))
    crash = Scene.build(EgoState(111.0, 0.0, 0.0), [Agent(0, 111.0, 0.0, 0.0, 0.0, 0.0)], road)
    check_plan("cor_mcts_no_pruning", crash, 0)
