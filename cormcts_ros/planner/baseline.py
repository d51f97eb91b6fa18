"""The COR-MP baseline: the same profit model, one maneuver, a fixed horizon (paper: 5 s).

Each feasible maneuver is simulated once over ``baseline_horizon_s`` and scored with
COR-MP; the maneuver with the largest v is chosen. This is the fixed-horizon planner the
paper compares COR-MCTS against.
"""

from __future__ import annotations

import time

from cormcts_ros.planner.backends import kernels_for
from cormcts_ros.planner.config import PlannerConfig
from cormcts_ros.planner.decision import Decision, ManeuverValue, with_lanes
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS
from cormcts_ros.planner.profit import weighted_utilities
from cormcts_ros.planner.scene import Scene
from cormcts_ros.planner.search.mcts import Clock, fallback_maneuver, non_finite_ego_decision
from cormcts_ros.planner.step_model import PlanMemory, StepModel


class CorMpPlanner:
    """Single-maneuver, fixed-horizon COR-MP planner (deterministic, no search)."""

    name = "cor_mp"

    def __init__(self, config: PlannerConfig, clock: Clock = time.perf_counter) -> None:
        self.config = config
        self.clock = clock
        self.kernels = kernels_for(config.search.backend)
        self._memory = PlanMemory.for_config(config)  # across cycles

    def plan(
        self, scene: Scene, time_budget_s: float | None = None, now_s: float | None = None
    ) -> Decision:
        """Score every feasible maneuver over the fixed horizon; ``time_budget_s`` is unused."""
        start = self.clock()
        m = self.config.maneuver
        if not scene.ego.is_finite():
            return non_finite_ego_decision(self.name, scene, m.baseline_horizon_s)
        samples = max(1, int(round(m.baseline_horizon_s / m.sample_dt_s)))
        model = StepModel(scene, self.config, self.kernels, self._memory, now_s)
        root = model.root_state()
        values: list[ManeuverValue] = []
        results = {}
        feasible = model.feasible_maneuvers(root, samples)
        for maneuver in ALL_MANEUVERS:
            if maneuver not in feasible:
                values.append(ManeuverValue(maneuver, False, 0.0, 0.0, 0.0, 0))
                continue
            result = model.step(root, maneuver, samples)
            results[maneuver] = result
            values.append(
                ManeuverValue(
                    maneuver,
                    True,
                    result.value,
                    result.value,
                    result.value,
                    1,
                    result.outcome.terminal,
                )
            )
        elapsed = self.clock() - start
        ego = scene.ego
        end_speeds = {k: r.state.speed_mps for k, r in results.items()}

        def named(decision: Decision) -> Decision:
            return with_lanes(decision, scene.road, ego.s_m, root.lane, ego.speed_mps, end_speeds)

        if not results:
            chosen = fallback_maneuver(root.speed_mps)
            return named(
                Decision(
                    chosen,
                    tuple(values),
                    self.name,
                    1,
                    0,
                    0,
                    elapsed,
                    (chosen,),
                    "single_step",
                    m.baseline_horizon_s,
                    fallback=True,
                    reason="no feasible maneuver: fallback",
                )
            )
        best = max(results, key=lambda k: (results[k].value, -int(k)))
        reason = f"{best.name}: only candidate"
        others = [k for k in results if k is not best]
        if others:
            runner = max(others, key=lambda k: (results[k].value, -int(k)))
            chosen_u = weighted_utilities(results[best].levels, self.config.profit)
            other_u = weighted_utilities(results[runner].levels, self.config.profit)
            name = max(chosen_u, key=lambda k: chosen_u[k] - other_u[k])
            reason = (
                f"{best.name} over {runner.name}: {name} (+{chosen_u[name] - other_u[name]:.3f} "
                f"weighted utility)"
            )
        return named(
            Decision(
                best,
                tuple(values),
                self.name,
                1 + len(results),
                1,
                len(results),
                elapsed,
                (best,),
                "single_step",
                m.baseline_horizon_s,
                reason=reason,
            )
        )
