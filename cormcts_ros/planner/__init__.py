"""Pure planner core of cormcts_ros: road, maneuvers, prediction, COR-MP, COR-MCTS.

Imports no rclpy and no ROS message package (test/test_core_imports.py enforces it).
Typical use::

    from cormcts_ros.planner import PlannerConfig, make_planner, Scene
    decision = make_planner("cor_mcts", PlannerConfig()).plan(scene)
"""

from .api import PLANNER_NAMES, Planner, make_planner, note_executed
from .baseline import CorMpPlanner
from .config import (
    ConfigError,
    ManeuverConfig,
    PlannerConfig,
    PredictionConfig,
    ProfitConfig,
    ResourceReferences,
    ResourceWeights,
    ReuseConfig,
    RulesConfig,
    SearchConfig,
    VehicleConfig,
    config_from_dict,
    config_to_dict,
)
from .decision import Decision, ManeuverValue
from .evaluation import EgoNodeState, Outcome, StepEvaluator, StepResult
from .maneuvers import ALL_MANEUVERS, Maneuver
from .mcts import CorMctsPlanner, fallback_maneuver
from .profit import RESOURCE_NAMES, ResourceLevels
from .road import ExitRamp, Intersection, Lane, Road, RoadFrame, StraightRoadFrame
from .scene import Agent, AgentArrays, EgoState, Mission, MissionKind, Scene

__all__ = [
    "ALL_MANEUVERS", "Agent", "AgentArrays", "ConfigError", "CorMctsPlanner", "CorMpPlanner", "Decision",
    "EgoNodeState", "EgoState", "ExitRamp", "Intersection", "Lane", "Maneuver", "ManeuverConfig",
    "ManeuverValue", "Mission", "MissionKind", "Outcome", "PLANNER_NAMES", "Planner", "PlannerConfig",
    "PredictionConfig", "ProfitConfig", "RESOURCE_NAMES", "ResourceLevels", "ResourceReferences",
    "ResourceWeights", "ReuseConfig", "Road", "RulesConfig", "RoadFrame", "Scene", "SearchConfig", "StepEvaluator", "StepResult",
    "StraightRoadFrame", "VehicleConfig", "config_from_dict", "config_to_dict", "fallback_maneuver",
    "make_planner", "note_executed",
]
