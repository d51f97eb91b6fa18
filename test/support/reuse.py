"""Helpers of the tree-reuse tests: a reusing planner and the scene its kept tree predicts."""

from __future__ import annotations

import dataclasses

from cormcts_ros.planner import Agent, EgoState, ManeuverConfig, PlannerConfig, Scene, make_planner
from cormcts_ros.planner.search.mcts import CorMctsPlanner
from cormcts_ros.planner.search.reuse import forecast_at, predicted_ego

STEP_S = ManeuverConfig().step_duration_s
CYCLE_S = 0.2  # [s] replanning period of these tests


def reuse_config(commit_share: float = 0.0) -> PlannerConfig:
    """Reuse on; it commits to any choice (also steps ending slowly), so that the mechanics are
    exercised."""
    config = PlannerConfig()
    return dataclasses.replace(
        config,
        reuse=dataclasses.replace(
            config.reuse,
            enabled=True,
            min_commit_visit_share=commit_share,
            min_commit_speed_mps=0.0,
        ),
    )


def planner(commit_share: float = 0.0) -> CorMctsPlanner:
    p = make_planner("cor_mcts", reuse_config(commit_share))
    assert isinstance(p, CorMctsPlanner)
    return p


def scene_as_predicted(
    p: CorMctsPlanner,
    base: Scene,
    now_s: float,
    ego_shift_m: float = 0.0,
    drop_agent: int | None = None,
    extra_agent: Agent | None = None,
) -> Scene:
    """The scene at ``now_s`` exactly as the kept tree predicted it (optionally disturbed)."""
    anchor = p.kept_tree
    assert anchor is not None
    elapsed = now_s - anchor.start_time_s
    s_m, d_m, speed = predicted_ego(anchor.model, anchor.start_state, anchor.maneuver, elapsed)
    predicted = anchor.model.agents
    agents = []
    if len(predicted):
        pred_s, pred_v = forecast_at(
            anchor.model, anchor.start_state.sample + elapsed / anchor.model.dt_s
        )
        for k in range(len(predicted)):
            if int(predicted.ids[k]) != drop_agent:
                agents.append(
                    Agent(
                        int(predicted.ids[k]),
                        float(pred_s[k]),
                        float(predicted.d_m[k]),
                        float(pred_v[k]),
                        float(predicted.length_m[k]),
                        float(predicted.width_m[k]),
                    )
                )
    if extra_agent is not None:
        agents.append(extra_agent)
    return Scene.build(EgoState(s_m + ego_shift_m, d_m, speed), agents, base.road, base.mission)
