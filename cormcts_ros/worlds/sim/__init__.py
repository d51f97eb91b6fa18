"""Closed-loop evaluation world for the planner core (pure Python + numpy, no rclpy).

The world is not the planner's prediction model: traffic follows IDM with its own
parameters and set speeds, reacts to the ego (the ego is a leader like any vehicle) and
changes lanes with MOBIL; the ego executes decisions through a jerk-limited controller
with an AEB-like emergency brake. See docs/evaluation.md.

Typical use::

    from cormcts_ros.worlds.scenario import load_scenario
    from cormcts_ros.planner import make_planner
    from cormcts_ros.worlds.sim import run_episode
    run = run_episode(load_scenario("lane_end").nominal(), make_planner("cor_mcts"))
    print(run.outcome)
"""

from cormcts_ros.worlds.episode import PlanRecord
from cormcts_ros.worlds.outcome import EpisodeOutcome
from cormcts_ros.worlds.policies import ScriptedPolicy, constant_policy, rule_decision
from cormcts_ros.worlds.sim.config import ControllerConfig, IdmParams, MobilParams, WorldConfig
from cormcts_ros.worlds.sim.controller import EgoController, PathObstacle
from cormcts_ros.worlds.sim.episode import EpisodeConfig, EpisodeRun, Trace, run_episode
from cormcts_ros.worlds.sim.idm_mobil_planner import IdmMobilConfig, IdmMobilPlanner
from cormcts_ros.worlds.sim.metrics import (
    aggregate,
    count_reversals,
    decision_changes,
    episode_record,
)
from cormcts_ros.worlds.sim.traffic import Body, Traffic
from cormcts_ros.worlds.sim.world import World

__all__ = [
    "Body",
    "ControllerConfig",
    "EgoController",
    "EpisodeConfig",
    "EpisodeOutcome",
    "EpisodeRun",
    "IdmMobilConfig",
    "IdmMobilPlanner",
    "IdmParams",
    "MobilParams",
    "PathObstacle",
    "PlanRecord",
    "ScriptedPolicy",
    "Trace",
    "Traffic",
    "World",
    "WorldConfig",
    "aggregate",
    "constant_policy",
    "count_reversals",
    "decision_changes",
    "episode_record",
    "rule_decision",
    "run_episode",
]
