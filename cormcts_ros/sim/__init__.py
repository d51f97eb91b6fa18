"""Closed-loop evaluation world for the planner core (pure Python + numpy, no rclpy).

The world is not the planner's prediction model: traffic follows IDM with its own
parameters and set speeds, reacts to the ego (the ego is a leader like any vehicle) and
changes lanes with MOBIL; the ego executes decisions through a jerk-limited controller
with an AEB-like emergency brake. See docs/evaluation.md.

Typical use::

    from cormcts_ros.scenario import load_scenario
    from cormcts_ros.sim import make_eval_planner, run_episode
    run = run_episode(load_scenario("lane_end").nominal(), make_eval_planner("cor_mcts"))
    print(run.outcome)
"""

from .config import ControllerConfig, IdmParams, MobilParams, WorldConfig
from .controller import EgoController, PathObstacle
from .episode import EpisodeConfig, EpisodeRun, PlanRecord, Trace, run_episode
from .idm_mobil_planner import IdmMobilConfig, IdmMobilPlanner
from .metrics import ROW_KEYS, aggregate, count_reversals, decision_changes, episode_record
from .planners import EVAL_PLANNER_NAMES, make_eval_planner
from .policies import ScriptedPolicy, constant_policy, rule_decision
from .traffic import Body, Traffic
from .world import EpisodeOutcome, World

__all__ = [
    "Body", "ControllerConfig", "EVAL_PLANNER_NAMES", "EgoController", "EpisodeConfig", "EpisodeOutcome",
    "EpisodeRun", "IdmMobilConfig", "IdmMobilPlanner", "IdmParams", "MobilParams", "PathObstacle", "PlanRecord",
    "ROW_KEYS", "ScriptedPolicy", "Trace", "Traffic", "World", "WorldConfig", "aggregate", "constant_policy",
    "count_reversals", "decision_changes", "episode_record", "make_eval_planner", "rule_decision", "run_episode",
]
