"""Episodes to run: one :class:`EpisodeTask` per (scenario, planner, nominal/family case).

The seed scheme is the same in every world: family episode ``k`` of a scenario gets
:func:`episode_seed` (base seed, scenario, k), whatever the planner, so all planners meet
the same instances; the nominal case gets the base seed. The episode seed draws the
world's instance (traffic, positions) and seeds the planner's search (``search.seed``).
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from cormcts_ros.planner.config import PlannerConfig, config_to_dict

SEED_MASK = 0x7FFF_FFFF  # episode seeds fit a signed 32-bit integer (SUMO's --seed)


def episode_seed(base_seed: int, scenario: str, episode: int) -> int:
    """Deterministic per-episode seed, independent of the planner and of the world."""
    state = np.random.SeedSequence(
        [base_seed, zlib.crc32(scenario.encode("utf-8")), episode]
    ).generate_state(1)
    return int(state[0]) & SEED_MASK


@dataclass(frozen=True)
class EpisodeTask:
    """One episode to run (picklable: sent to worker processes and Ray actors)."""

    world: str  # "sim" or "sumo"
    scenario: str  # a scenario name (or, in the own world, a scenario file path)
    planner: str
    nominal: bool
    episode: int  # index in the family (0 for the nominal case)
    seed: int  # episode seed (see the module docstring)
    planner_config: dict[str, Any]  # PlannerConfig as config_to_dict, search.seed = seed
    decision_rate_hz: float  # planner calls per second of world time
    supervisor: bool = False  # the planner's decisions go through the TacticalSupervisor
    keep_trace: bool = False  # return the episode's trace (the own world's path plots)
    world_options: dict[str, Any] = field(default_factory=dict)  # world-specific settings

    def record_header(self, world_name: str) -> dict[str, Any]:
        """The fields that identify this episode in every world's record."""
        return {
            "world": world_name,
            "scenario": self.scenario,
            "planner": self.planner,
            "nominal": self.nominal,
            "episode": self.episode,
            "seed": self.seed,
            "supervisor": self.supervisor,
        }


def build_tasks(
    world: str,
    scenarios: Sequence[str],
    planners: Sequence[str],
    episodes: int,
    nominal_only: bool,
    base_seed: int,
    planner_config: PlannerConfig,
    decision_rate_hz: float,
    supervisor: bool,
    world_options: dict[str, Any],
    keep_nominal_traces: bool,
) -> list[EpisodeTask]:
    """The nominal case of every scenario and planner, then (unless ``nominal_only``)
    ``episodes`` family episodes each."""
    tasks: list[EpisodeTask] = []
    for scenario in scenarios:
        cases = [(True, 0, base_seed)]
        if not nominal_only:
            cases += [(False, k, episode_seed(base_seed, scenario, k)) for k in range(episodes)]
        for planner in planners:
            for nominal, k, seed in cases:
                config = config_to_dict(
                    dataclasses.replace(
                        planner_config,
                        search=dataclasses.replace(planner_config.search, seed=seed),
                    )
                )
                tasks.append(
                    EpisodeTask(
                        world,
                        scenario,
                        planner,
                        nominal,
                        k,
                        seed,
                        config,
                        decision_rate_hz,
                        supervisor,
                        keep_nominal_traces and nominal,
                        dict(world_options),
                    )
                )
    return tasks
