"""Tree reuse across planning cycles, with steps anchored in time (docs/planner.md, "Tree reuse").

A tree level is one maneuver step (5 s); the planner replans every 0.1-0.2 s. Reuse
therefore keeps the step grid fixed in time: the maneuver chosen at ``t0`` runs until
``t0 + step``, and the subtree under it (the states at that boundary and the plans beyond
it) is what later cycles keep growing. Each cycle first checks that the world still is
what the tree predicted at ``now - t0``: the ego against its predicted motion under the
running maneuver, and every agent near the ego against the shared forecast, by id. A
mismatch, an agent that appeared or vanished nearby, a time jump or a missed boundary
means the tree no longer describes the world: it is dropped and rebuilt from the scene.

This module holds the pure parts: the anchor (what a reused tree is tied to), the match
check, and re-rooting a subtree. :class:`~.mcts.CorMctsPlanner` drives them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Callable

import numpy as np

from cormcts_ros.planner.config import ReuseConfig
from cormcts_ros.planner.decision import Decision
from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.scene import Scene
from cormcts_ros.planner.step_model import EgoNodeState, StepModel

if TYPE_CHECKING:  # pragma: no cover - typing only
    from cormcts_ros.planner.search.tree import TreeNode


SPEED_REACHED_MPS = 0.05  # [m/s] a predicted speed this close to its bound has reached it


class ReuseVerdict(Enum):
    """What a cycle does with the kept tree."""

    # mid-step and the world matches: keep executing, grow the next step's plan
    CONTINUE = "continue"
    # at the step boundary and the world matches: re-root and choose the next maneuver
    BOUNDARY = "boundary"
    REBUILD = "rebuild"  # the tree no longer describes the world: plan from scratch


@dataclass
class ReuseAnchor:
    """A kept tree and what it is tied to.

    ``start_state`` is where the running ``maneuver`` began, at ``start_time_s`` on the
    caller's clock; ``pending_root`` is the state at the end of that step, already
    re-rooted (depth 0), with the subtree planned beyond it. ``model`` is the
    prediction the tree was built with (its sample grid starts at the tree's first root).
    """

    model: StepModel
    start_state: EgoNodeState
    maneuver: Maneuver
    start_time_s: float
    pending_root: "TreeNode"
    decision: Decision  # the decision that started the running maneuver
    tree_nodes: int  # nodes under (and including) pending_root
    max_depth: int  # deepest level below pending_root


def predicted_ego(
    model: StepModel, start: EgoNodeState, maneuver: Maneuver, elapsed_s: float
) -> tuple[float, float, float]:
    """(s, d, speed) of the ego ``elapsed_s`` after starting ``maneuver`` at ``start``.

    The same closed-form motion as :meth:`StepModel.step`; past the step's end it
    simply continues (used a little past a step boundary).
    """
    motion = model.ego_motion(start, maneuver, np.array([max(elapsed_s, 0.0)]))
    return float(motion.s_m[0]), float(motion.d_m[0]), float(motion.speed_mps[0])


def forecast_at(model: StepModel, sample_position: float) -> tuple[np.ndarray, np.ndarray]:
    """The agents' predicted (s, v) at a fractional sample index (linear interpolation)."""
    first = int(math.floor(sample_position))
    fraction = sample_position - first
    s, v = model.forecast.window(first, first + 1)
    return s[0] + fraction * (s[1] - s[0]), v[0] + fraction * (v[1] - v[0])


def agents_mismatch(
    model: StepModel, sample_position: float, scene: Scene, ego_s_m: float, config: ReuseConfig
) -> str | None:
    """Why the agents near the ego differ from the forecast, or None when they match.

    Near = within ``agent_range_behind_m`` .. ``agent_range_ahead_m`` of the ego, observed
    or predicted. Each near agent must be known to the forecast (same id) and lie within
    the position, lateral and speed tolerances of its prediction.
    """
    predicted = model.agents
    pred_s, pred_v = (
        forecast_at(model, sample_position) if len(predicted) else (np.zeros(0), np.zeros(0))
    )
    observed = scene.agents
    low, high = ego_s_m - config.agent_range_behind_m, ego_s_m + config.agent_range_ahead_m
    near_observed = np.flatnonzero((observed.s_m >= low) & (observed.s_m <= high))
    order = np.argsort(predicted.ids, kind="stable")
    sorted_ids = predicted.ids[order]
    for index in near_observed:  # at most the agents near the ego, once per cycle
        agent_id = observed.ids[index]
        k = int(np.searchsorted(sorted_ids, agent_id))
        if k >= sorted_ids.size or sorted_ids[k] != agent_id:
            return f"agent {int(agent_id)} appeared"
        column = order[k]
        if not (
            abs(observed.s_m[index] - pred_s[column]) <= config.agent_position_tolerance_m
            and abs(observed.d_m[index] - predicted.d_m[column])
            <= config.agent_lateral_tolerance_m
            and abs(observed.speed_mps[index] - pred_v[column]) <= config.agent_speed_tolerance_mps
        ):
            return f"agent {int(agent_id)} left its forecast"
    near_predicted = predicted.ids[(pred_s >= low) & (pred_s <= high)]
    missing = np.setdiff1d(near_predicted, observed.ids)
    if missing.size:
        return f"agent {int(missing[0])} vanished"
    return None


def check_reuse(
    anchor: ReuseAnchor, scene: Scene, now_s: float, config: ReuseConfig
) -> tuple[ReuseVerdict, str]:
    """Whether the kept tree still describes ``scene`` at ``now_s``, and why not."""
    model = anchor.model
    step_s = model.config.maneuver.step_duration_s
    elapsed_s = now_s - anchor.start_time_s
    if not math.isfinite(elapsed_s) or elapsed_s < 0.0:
        return ReuseVerdict.REBUILD, "time went backwards"
    if elapsed_s > step_s + config.boundary_late_s:
        return ReuseVerdict.REBUILD, "step boundary missed"
    if scene.road != model.road or scene.mission != model.scene.mission:
        return ReuseVerdict.REBUILD, "road or mission changed"
    s_m, d_m, speed_mps = predicted_ego(model, anchor.start_state, anchor.maneuver, elapsed_s)
    ego = scene.ego
    if not (
        abs(ego.s_m - s_m) <= config.ego_position_tolerance_m
        and abs(ego.d_m - d_m) <= config.ego_lateral_tolerance_m
        and abs(ego.speed_mps - speed_mps) <= config.ego_speed_tolerance_mps
    ):
        return ReuseVerdict.REBUILD, "ego left its predicted motion"
    sample_position = anchor.start_state.sample + elapsed_s / model.dt_s
    reason = agents_mismatch(model, sample_position, scene, ego.s_m, config)
    if reason is not None:
        return ReuseVerdict.REBUILD, reason
    if elapsed_s >= step_s - config.boundary_early_s:
        return ReuseVerdict.BOUNDARY, "at the step boundary"
    return ReuseVerdict.CONTINUE, f"step running ({elapsed_s:.1f} of {step_s:g} s)"


def continuation_maneuver(
    model: StepModel, start: EgoNodeState, maneuver: Maneuver, elapsed_s: float
) -> Maneuver:
    """What to command ``elapsed_s`` into a running step of ``maneuver`` begun at ``start``.

    A lane change moves laterally for ``lane_change_duration_s`` and then holds the new
    lane for the rest of the step while its speed adaptation goes on; commanding the lane
    change again after that would start a second one. The keep-lane maneuver that goes on
    the same way continues the step instead: accelerate or decelerate while the predicted
    speed has not reached the lane change's speed bound, else keep the speed.
    """
    if not maneuver.is_lane_change or elapsed_s < model.config.maneuver.lane_change_duration_s:
        return maneuver
    motion = model.ego_motion(start, maneuver, np.array([elapsed_s]))
    accel, bound, speed_mps = motion.accel_mps2, motion.bound_mps, float(motion.speed_mps[0])
    if accel > 0.0 and speed_mps < bound - SPEED_REACHED_MPS:
        return Maneuver.KEEP_LANE_ACCELERATE
    if accel < 0.0 and speed_mps > bound + SPEED_REACHED_MPS:
        return Maneuver.KEEP_LANE_DECELERATE
    return Maneuver.KEEP_LANE_SAME_SPEED


def subtree_nodes(root: "TreeNode") -> list["TreeNode"]:
    """Every node under ``root`` (included), parents before children."""
    out, stack = [], [root]
    while stack:
        node = stack.pop()
        out.append(node)
        stack.extend(node.children)
    return out


def detach_subtree(node: "TreeNode", expandable: Callable[["TreeNode"], bool]) -> list["TreeNode"]:
    """Make ``node`` a root (depth 0): the horizon rolls on by one step.

    Depths shift up by ``node.depth``. A childless node with nothing left to try that is
    ``expandable`` at its new depth (it was a leaf only because it sat at the maximum
    depth) is reopened: its maneuvers are recomputed when it is next selected. Closed
    flags are the caller's to recompute. Returns the subtree's nodes, parents first.
    """
    shift = node.depth
    node.parent = None
    nodes = subtree_nodes(node)
    for n in nodes:
        n.depth -= shift
    for n in nodes:
        dead_end = bool(n.failed)  # every maneuver from it failed: nothing to reopen
        if (
            n.untried is not None
            and not n.untried
            and not n.children
            and not dead_end
            and expandable(n)
        ):
            n.untried = None
            n.closed = False
    return nodes


def recompute_closed(nodes: "list[TreeNode]") -> None:
    """Closed = nothing left to try and every child closed (``nodes`` parents first)."""
    for n in reversed(nodes):
        n.closed = (
            n.untried is not None and not n.untried and all(child.closed for child in n.children)
        )
