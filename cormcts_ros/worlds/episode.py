"""The closed loop of an episode, the same for every world: plan, command, step.

Every ``decision_every_steps`` world steps the planner gets the world's scene and plans;
a supervised planner (:mod:`cormcts_ros.planner.supervised`, the node's decision pipeline)
returns the supervised maneuver, which is what the world's executor gets and what the plan
record holds, beside the planner's own choice and the rule that decided. Planning takes
no world time (the world waits for the planner; its wall-clock time is recorded). Between
decisions the executor keeps executing the last one.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Callable, Sequence

from cormcts_ros.planner.protocol import Planner
from cormcts_ros.planner.supervised import supervision_of
from cormcts_ros.worlds.outcome import EpisodeOutcome
from cormcts_ros.worlds.protocol import World


@dataclass(frozen=True)
class PlanRecord:
    """One planner call (``maneuver``: the one executed, after the supervisor if any)."""

    time_s: float
    maneuver: int
    elapsed_ms: float
    nodes: int
    depth: int
    fallback: bool
    lane_change_started: bool
    planner_maneuver: int = -1  # the planner's own choice (= maneuver without a supervisor)
    rule: str = "planner"  # the supervisor rule that decided (SupervisedDecision.rule)
    tree_reuse: str = ""  # COR-MCTS with tree reuse: "rebuilt", "continued" or "advanced"


def decision_digest(plans: Sequence[PlanRecord]) -> str:
    """A fingerprint of an episode's decisions (time, executed and planner's maneuver, rule):
    equal digests mean the same decisions at the same times (timings aside)."""
    rows = [[round(p.time_s, 3), p.maneuver, p.planner_maneuver, p.rule] for p in plans]
    return hashlib.sha256(json.dumps(rows).encode()).hexdigest()[:16]


def plan_once(world: World, planner: Planner, time_budget_s: float | None = None) -> PlanRecord:
    """Plan on the world's scene now, command the (supervised) decision; the record of it."""
    now_s = world.time_s
    decision = planner.plan(world.scene(), time_budget_s, now_s=now_s)
    supervised = supervision_of(decision)
    planner_maneuver = decision.maneuver if supervised is None else supervised.decision.maneuver
    started = world.command(decision.maneuver)
    return PlanRecord(
        now_s,
        int(decision.maneuver),
        1000.0 * decision.elapsed_s,
        decision.nodes,
        decision.depth,
        decision.fallback,
        started,
        int(planner_maneuver),
        "planner" if supervised is None else supervised.rule,
        str(decision.extra.get("tree_reuse", "")),
    )


def drive(
    world: World,
    planner: Planner | None,
    decision_every_steps: int,
    time_budget_s: float | None = None,
    before_step: Callable[[World], None] | None = None,
) -> tuple[EpisodeOutcome, list[PlanRecord]]:
    """Run the episode until the world reports an outcome; returns it and the plan records.

    ``planner`` None: the world's own driver drives (no decisions). ``before_step`` is
    called with the world before every step (a trace recorder).
    """
    plans: list[PlanRecord] = []
    step = 0
    while True:
        if planner is not None and step % decision_every_steps == 0 and world.accepts_decisions:
            plans.append(plan_once(world, planner, time_budget_s))
        if before_step is not None:
            before_step(world)
        outcome = world.step()
        step += 1
        if outcome.terminal:
            return outcome, plans
