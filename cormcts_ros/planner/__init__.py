"""Pure planner core of cormcts_ros: road, maneuvers, prediction, COR-MP, COR-MCTS.

Imports no rclpy and no ROS message package (test/package/test_import_boundary.py enforces it).
Typical use::

    from cormcts_ros.planner import PlannerConfig, make_planner, Scene
    decision = make_planner("cor_mcts", PlannerConfig()).plan(scene)
"""

from cormcts_ros.planner.backends import BACKEND_NAMES, warm_up
from cormcts_ros.planner.baseline import CorMpPlanner
from cormcts_ros.planner.config import (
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
from cormcts_ros.planner.decision import Decision, ManeuverValue
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, Maneuver
from cormcts_ros.planner.profit import RESOURCE_NAMES, ResourceLevels
from cormcts_ros.planner.reference_line import (
    CurvatureSpeedConfig,
    ReferenceLine,
    ReferenceLineFrame,
    curvature_speed_limit_mps,
)
from cormcts_ros.planner.registry import PLANNER_NAMES, Planner, make_planner, note_executed
from cormcts_ros.planner.road import (
    ExitRamp,
    Intersection,
    Lane,
    Road,
    RoadFrame,
    StraightRoadFrame,
)
from cormcts_ros.planner.scene import Agent, AgentArrays, EgoState, Mission, MissionKind, Scene
from cormcts_ros.planner.search.mcts import CorMctsPlanner, fallback_maneuver
from cormcts_ros.planner.step_model import EgoNodeState, Outcome, StepModel, StepResult
from cormcts_ros.planner.supervised import (
    SupervisedPlanner,
    make_decision_pipeline,
    supervision_of,
)
from cormcts_ros.planner.supervisor import SupervisedDecision, SupervisorConfig

__all__ = [
    "ALL_MANEUVERS",
    "BACKEND_NAMES",
    "Agent",
    "AgentArrays",
    "ConfigError",
    "CurvatureSpeedConfig",
    "CorMctsPlanner",
    "CorMpPlanner",
    "Decision",
    "EgoNodeState",
    "EgoState",
    "ExitRamp",
    "Intersection",
    "Lane",
    "Maneuver",
    "ManeuverConfig",
    "ManeuverValue",
    "Mission",
    "MissionKind",
    "Outcome",
    "PLANNER_NAMES",
    "Planner",
    "PlannerConfig",
    "PredictionConfig",
    "ProfitConfig",
    "RESOURCE_NAMES",
    "ResourceLevels",
    "ResourceReferences",
    "ResourceWeights",
    "ReuseConfig",
    "ReferenceLine",
    "ReferenceLineFrame",
    "Road",
    "RulesConfig",
    "RoadFrame",
    "Scene",
    "SearchConfig",
    "StepModel",
    "StepResult",
    "StraightRoadFrame",
    "SupervisedDecision",
    "SupervisedPlanner",
    "SupervisorConfig",
    "VehicleConfig",
    "config_from_dict",
    "config_to_dict",
    "curvature_speed_limit_mps",
    "fallback_maneuver",
    "make_decision_pipeline",
    "make_planner",
    "note_executed",
    "supervision_of",
    "warm_up",
]
