"""The planners an evaluation compares, by name, in any world.

- our core planners (``cor_mp``, ``cor_mcts``, ``cor_mcts_no_pruning``: :func:`make_planner`);
- ``idm_mobil``: the IDM + MOBIL reference driver
  (:mod:`cormcts_ros.worlds.sim.idm_mobil_planner`);
- the scripted test policies (:data:`cormcts_ros.worlds.policies.SCRIPTED_RULES`);
- ``sumo_driver`` (SUMO only): no planner, SUMO's own Krauss + LC2013 model drives the ego
  on the mission's route (the "human" reference).

With a supervisor configuration the planners of :data:`SUPERVISABLE` come behind the
tactical supervisor (:func:`~cormcts_ros.planner.supervised.make_decision_pipeline`), in
every world, as in the planner node.
"""

from __future__ import annotations

from cormcts_ros.planner.config import ConfigError, PlannerConfig
from cormcts_ros.planner.registry import PLANNER_NAMES, Planner, make_planner
from cormcts_ros.planner.supervised import make_decision_pipeline
from cormcts_ros.planner.supervisor import SupervisorConfig
from cormcts_ros.worlds.policies import SCRIPTED_RULES, ScriptedPolicy
from cormcts_ros.worlds.sim.idm_mobil_planner import NAME as IDM_MOBIL
from cormcts_ros.worlds.sim.idm_mobil_planner import IdmMobilConfig, IdmMobilPlanner

SUMO_DRIVER = "sumo_driver"
EVAL_PLANNER_NAMES: tuple[str, ...] = (
    PLANNER_NAMES + (IDM_MOBIL, SUMO_DRIVER) + tuple(SCRIPTED_RULES)
)
SUPERVISABLE: frozenset[str] = frozenset(
    PLANNER_NAMES + (IDM_MOBIL,)
)  # --supervisor applies to these


def make_eval_planner(
    name: str, config: PlannerConfig | None = None, supervisor: SupervisorConfig | None = None
) -> Planner | None:
    """The planner called ``name`` (None for ``sumo_driver``: the world drives).

    ``config`` configures the core planners; the rule-based driver uses its own defaults
    (its ego footprint taken from ``config.vehicle``). ``supervisor``: the rules the
    :data:`SUPERVISABLE` planners' decisions go through (None: none).
    """
    config = config or PlannerConfig()
    planner = _planner(name, config)
    if planner is None or name not in SUPERVISABLE:
        return planner
    return make_decision_pipeline(planner, supervisor, config)


def _planner(name: str, config: PlannerConfig) -> Planner | None:
    if name in PLANNER_NAMES:
        return make_planner(name, config)
    if name == IDM_MOBIL:
        return IdmMobilPlanner(
            IdmMobilConfig(
                ego_length_m=config.vehicle.length_m, ego_width_m=config.vehicle.width_m
            )
        )
    if name in SCRIPTED_RULES:
        return ScriptedPolicy(SCRIPTED_RULES[name], name)
    if name == SUMO_DRIVER:
        return None
    raise ConfigError(
        f"planner: unknown planner {name!r} (known: {', '.join(EVAL_PLANNER_NAMES)})"
    )
