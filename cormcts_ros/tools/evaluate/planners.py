"""The planners the evaluation compares, by name: the three core planners and idm_mobil."""

from __future__ import annotations

from cormcts_ros.planner.config import ConfigError, PlannerConfig
from cormcts_ros.planner.registry import PLANNER_NAMES, Planner, make_planner
from cormcts_ros.worlds.sim.idm_mobil_planner import NAME as IDM_MOBIL
from cormcts_ros.worlds.sim.idm_mobil_planner import IdmMobilConfig, IdmMobilPlanner

EVAL_PLANNER_NAMES: tuple[str, ...] = ("cor_mp", "cor_mcts", "cor_mcts_no_pruning", IDM_MOBIL)


def make_eval_planner(name: str, config: PlannerConfig | None = None) -> Planner:
    """A core planner (``cor_mp``, ``cor_mcts``, ``cor_mcts_no_pruning``) or the ``idm_mobil`` driver.

    ``config`` configures the core planners; the rule-based driver uses its own defaults
    (its ego footprint taken from ``config.vehicle``).
    """
    config = config or PlannerConfig()
    if name == IDM_MOBIL:
        return IdmMobilPlanner(IdmMobilConfig(ego_length_m=config.vehicle.length_m,
                                              ego_width_m=config.vehicle.width_m))
    if name in PLANNER_NAMES:
        return make_planner(name, config)
    raise ConfigError(f"planner: unknown planner {name!r} (known: {', '.join(EVAL_PLANNER_NAMES)})")
