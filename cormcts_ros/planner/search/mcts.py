"""COR-MCTS: the anytime Monte Carlo tree search of the paper (section Method).

The tree, its UCB and its backups are :mod:`.tree`; this module grows and reads it.

An iteration:

1. Selection: from the root, descend by UCB through fully expanded nodes to a node that
   still has untried maneuvers. With pruning, subtrees with nothing left to expand are
   *closed* and skipped.
2. Expansion: draw one untried maneuver, uniformly, except that after a lane change
   keep-lane maneuvers get weight ``keep_lane_bias`` (the paper "slightly favours" them).
3. Simulation: predict the ego under the maneuver and the agents over one step, score
   the reached state with COR-MP: v in [0, 1] (0 for collisions, off road, failed mission).
4. Backpropagation, ``backup``: "paper" is eq. 2, U(n) <- U(n) + gamma^t v with t the
   distance from the new leaf; "horizon_return" (default) adds to each node the
   normalised discounted return of the path below it; "max_return" keeps U/m equal to the
   best path's value. m(n) <- m(n) + 1 in all three (docs/planner.md).

It stops when the tree holds ``node_budget`` nodes (root included; pruned nodes count),
when the wall-clock deadline has passed (checked before every expansion, so it overshoots
by at most one expansion), or when nothing is left to expand. The decision is the root
child with the largest U (paper, eq. 3) or, as an option, the largest U/m.

Terminal states (collision, off road, mission failed or done) are never expanded (paper).
Pruning (the paper measures with and without, without defining it; our reading): with
pruning, infeasible maneuvers are never tried, a maneuver whose step fails is cut from the
tree instead of diluting its parent's statistics (a node all of whose maneuvers fail is a
dead end and backs up 0), unsafe states (safety below ``UNSAFE_SAFETY_LEVEL``) are leaves,
and subtrees with nothing left to expand are closed. Without pruning every maneuver is
simulated from every non-terminal state, and selection may reach a terminal leaf again,
which costs an iteration and adds no node: the paper's "stuck in the tree".

With the numba backend, the tree of a fresh plan grows in one compiled call
(:mod:`..backends.compiled_tree`, the same search to the last bit) where that loop
implements the configuration (pruning, the horizon-, max- or mixed-return backup, the
normalised UCB) and the deadline is read from ``time.perf_counter``'s clock (an injected
clock is read by the Python loop). Otherwise, and when a kept tree grows (tree reuse),
the Python loop below runs, with the backend's steps.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from cormcts_ros.planner.backends import kernels_for
from cormcts_ros.planner.config import PlannerConfig
from cormcts_ros.planner.decision import DEADLINE_STOP, Decision, ManeuverValue, with_lanes
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, Maneuver
from cormcts_ros.planner.profit import weighted_utilities
from cormcts_ros.planner.scene import Mission, MissionKind, Scene
from cormcts_ros.planner.search import array_tree
from cormcts_ros.planner.search.reuse import (
    ReuseAnchor,
    ReuseVerdict,
    check_reuse,
    continuation_maneuver,
    detach_subtree,
    recompute_closed,
)
from cormcts_ros.planner.search.tree import (
    TreeNode,
    ValueBounds,
    backpropagate,
    backpropagate_horizon_return,
    backpropagate_max_return,
    backpropagate_mixed_return,
    draw_maneuver,
    is_leaf_node,
    select_child,
)
from cormcts_ros.planner.step_kernel import STANDSTILL_MPS
from cormcts_ros.planner.step_model import (
    Outcome,
    PlanMemory,
    StepModel,
    StepResult,
)

# the decision's extra key when the mission could not be reached and the planner drove on
MISSION_UNREACHABLE = "mission_unreachable"
MIN_RETRY_BUDGET_S = 1e-3  # [s] the drive-on plan after an unreachable mission gets at least this
MAX_ITERATIONS_PER_NODE = 100  # [-] iterations may not exceed this times the node budget

Clock = Callable[[], float]


@dataclass
class SearchStats:
    """What one run of the search loop did."""

    nodes: int  # nodes in the tree afterwards (pruned ones counted as evaluated)
    iterations: int
    max_depth: int
    stop_reason: str


class CorMctsPlanner:
    """The COR-MCTS planner. ``plan`` is deterministic for a given seed, scene and config.

    With ``reuse.enabled`` it is deterministic for a given sequence of (scene, time) inputs
    and executed maneuvers (see :mod:`.reuse`).
    """

    def __init__(
        self, config: PlannerConfig, clock: Clock = time.perf_counter, compiled_loop: bool = True
    ) -> None:
        self.config = config
        self.clock = clock
        self.kernels = kernels_for(config.search.backend)
        self.name = "cor_mcts" if config.search.pruning else "cor_mcts_no_pruning"
        self.uses_compiled_loop = (
            compiled_loop
            and self.kernels.search_loop is not None
            and clock is time.perf_counter
            and array_tree.implements(config)
        )
        self._memory = PlanMemory.for_config(config)  # across cycles
        self.last_root: TreeNode | None = None  # the tree of the last plan, for tree_to_dict
        self._bounds = ValueBounds()
        self._anchor: ReuseAnchor | None = None  # the kept tree (reuse enabled)
        self._rng = np.random.default_rng(config.search.seed)
        self._drop_reason = "no tree yet"
        self._last_output = (
            Maneuver.KEEP_LANE_SAME_SPEED
        )  # the maneuver of the last decision (reuse)

    def plan(
        self, scene: Scene, time_budget_s: float | None = None, now_s: float | None = None
    ) -> Decision:
        """Search within the time budget (default: config) and the node budget.

        ``now_s`` is the time of the scene on the caller's clock [s]; with tree reuse on,
        it anchors the maneuver steps (without it every plan starts a new tree). The
        decision names the ego's lane and each maneuver's target lane and end speed.
        """
        start = self.clock()
        self.last_root = None
        decision = self._plan_tree(scene, time_budget_s, now_s)
        if decision.fallback and scene.mission.kind is not MissionKind.DRIVE_ON:
            decision, scene = self._give_up_mission(decision, scene, start, time_budget_s, now_s)
        root = self.last_root
        if root is None or not scene.ego.is_finite():
            return decision
        ego = scene.ego
        end_speeds = {child.maneuver: child.state.speed_mps for child in root.children}
        return with_lanes(
            decision, scene.road, ego.s_m, root.state.lane, ego.speed_mps, end_speeds
        )

    def _give_up_mission(
        self,
        decision: Decision,
        scene: Scene,
        start: float,
        time_budget_s: float | None,
        now_s: float | None,
    ) -> tuple[Decision, Scene]:
        """Nothing reaches the mission safely: plan to drive on instead (STOP stays the answer
        only when driving on has no safe maneuver either)."""
        if not scene.ego.is_finite():
            return decision, scene
        budget_s = self.config.search.time_budget_s if time_budget_s is None else time_budget_s
        remaining_s = max(MIN_RETRY_BUDGET_S, budget_s - (self.clock() - start))
        driving_on = replace(scene, mission=Mission.drive_on())
        retry = self._plan_tree(driving_on, remaining_s, now_s)
        if retry.fallback:
            return decision, scene
        reason = f"mission unreachable ({scene.mission.kind.value}): driving on; {retry.reason}"
        extra = {**retry.extra, MISSION_UNREACHABLE: scene.mission.kind.value}
        return replace(retry, reason=reason, extra=extra), driving_on

    def _plan_tree(
        self, scene: Scene, time_budget_s: float | None, now_s: float | None
    ) -> Decision:
        """One plan: continue a kept tree or search a fresh one (the decision unlabelled)."""
        start = self.clock()
        if not scene.ego.is_finite():
            self.drop_tree("non-finite ego state")
            return non_finite_ego_decision(self.name, scene, self.config.maneuver.step_duration_s)
        sc = self.config.search
        deadline = start + (sc.time_budget_s if time_budget_s is None else time_budget_s)
        if self._anchor is not None:
            if now_s is None:
                self.drop_tree("no time stamp")
            else:
                verdict, why = check_reuse(self._anchor, scene, now_s, self.config.reuse)
                if verdict is ReuseVerdict.CONTINUE:
                    return self._continue_step(
                        start, deadline, why, now_s - self._anchor.start_time_s
                    )
                decision = (
                    self._advance_step(start, deadline)
                    if verdict is ReuseVerdict.BOUNDARY
                    else None
                )
                if decision is not None:
                    return decision
                self.drop_tree(
                    why
                    if verdict is ReuseVerdict.REBUILD
                    else "nothing to continue at the boundary"
                )
        return self._fresh_plan(scene, start, deadline, now_s)

    @property
    def kept_tree(self) -> ReuseAnchor | None:
        """The tree kept for the next cycle (None: the next plan starts from scratch)."""
        return self._anchor

    def note_executed(self, maneuver: Maneuver) -> None:
        """The maneuver the vehicle was actually commanded (e.g. after a supervisor override).

        A kept tree predicts the ego under the maneuver the planner chose; when something
        else runs, the tree is dropped.
        """
        if self._anchor is not None and maneuver != self._last_output:
            self.drop_tree(f"{maneuver.name} executed instead of {self._last_output.name}")

    def drop_tree(self, reason: str) -> None:
        """Forget the kept tree (the next plan starts from scratch)."""
        self._anchor = None
        self._drop_reason = reason

    # --- one cycle ----------------------------------------------------------------------

    def _fresh_plan(
        self, scene: Scene, start: float, deadline: float, now_s: float | None
    ) -> Decision:
        """A new tree rooted at the scene (the paper's algorithm)."""
        sc = self.config.search
        self._rng = np.random.default_rng(sc.seed)
        self._bounds = ValueBounds()
        model = StepModel(scene, self.config, self.kernels, self._memory, now_s)
        root = TreeNode(None, None, model.root_state(), 0.0, None, Outcome.RUNNING)
        root_feasible = self._feasibility(root, model)
        root.untried = [m for m in ALL_MANEUVERS if root_feasible[m] or not sc.pruning]
        stats = self._search_fresh(root, model, deadline)
        self.last_root = root
        decision = self._decide(root, root_feasible, stats, self.clock() - start)
        reuse = self.config.reuse
        if reuse.enabled:
            rebuilt_because = self._drop_reason
            self._anchor_on(decision, root, model, now_s)
            self._last_output = decision.maneuver
            decision = _with_reuse_info(decision, "rebuilt", rebuilt_because, 0)
        return decision

    def _continue_step(
        self, start: float, deadline: float, why: str, elapsed_s: float
    ) -> Decision:
        """Mid-step: keep executing the running maneuver, grow the plan beyond its end."""
        anchor = self._anchor
        assert anchor is not None
        command = continuation_maneuver(
            anchor.model, anchor.start_state, anchor.maneuver, elapsed_s
        )
        carried = anchor.tree_nodes
        stats = self._grow_pending(anchor, deadline)
        root = anchor.pending_root
        self.last_root = root
        sequence = (anchor.maneuver,) + tuple(n.maneuver for n in self._best_path(root))
        step_s = self.config.maneuver.step_duration_s
        decision = dataclasses.replace(
            anchor.decision,
            maneuver=command,
            nodes=stats.nodes,
            depth=stats.max_depth + 1,
            iterations=stats.iterations,
            elapsed_s=self.clock() - start,
            best_sequence=sequence,
            stop_reason=stats.stop_reason,
            horizon_s=step_s * len(sequence),
            reason=f"{anchor.maneuver.name}: {why}, planning the next step ({stats.nodes} nodes)",
            extra={},
        )
        self._last_output = command
        return _with_reuse_info(decision, "continued", why, carried)

    def _advance_step(self, start: float, deadline: float) -> Decision | None:
        """At the boundary: the pending root is now; choose its best child from the kept tree.

        None when the kept tree cannot decide (the pending state is a leaf, or nothing
        feasible is left): the caller rebuilds.
        """
        anchor = self._anchor
        assert anchor is not None
        root = anchor.pending_root
        if self._is_leaf_state(root) or root.outcome.terminal:
            return None
        carried = anchor.tree_nodes
        root_feasible = self._feasibility(root, anchor.model)
        stats = self._grow_pending(anchor, deadline)
        decision = self._decide(root, root_feasible, stats, self.clock() - start)
        if decision.fallback:
            return None
        self.last_root = root
        step_s = self.config.maneuver.step_duration_s
        self._anchor_on(decision, root, anchor.model, anchor.start_time_s + step_s)
        self._last_output = decision.maneuver
        return _with_reuse_info(decision, "advanced", "at the step boundary", carried)

    def _grow_pending(self, anchor: ReuseAnchor, deadline: float) -> SearchStats:
        """Run the search loop on the kept tree: up to ``node_budget - 1`` new nodes."""
        sc = self.config.search
        limit = min(anchor.tree_nodes + sc.node_budget - 1, self.config.reuse.max_tree_nodes)
        stats = self._search(
            anchor.pending_root,
            anchor.model,
            deadline,
            anchor.tree_nodes,
            max(limit, anchor.tree_nodes),
        )
        anchor.tree_nodes = stats.nodes
        anchor.max_depth = max(anchor.max_depth, stats.max_depth)
        return dataclasses.replace(stats, max_depth=anchor.max_depth)

    def _anchor_on(
        self, decision: Decision, root: TreeNode, model: StepModel, now_s: float | None
    ) -> None:
        """Keep the subtree under the chosen maneuver for the next cycles (reuse enabled)."""
        chosen = next((c for c in root.children if c.maneuver is decision.maneuver), None)
        if now_s is None or decision.fallback or chosen is None:
            self.drop_tree("no time stamp" if now_s is None else "nothing to keep")
            return
        if chosen.outcome.terminal or self._is_leaf_state(chosen):
            self.drop_tree("the chosen step ends in a leaf")
            return
        if chosen.state.speed_mps < self.config.reuse.min_commit_speed_mps:
            self.drop_tree("the chosen step ends standing: waiting is re-decided every cycle")
            return
        share = chosen.visits / max(sum(c.visits for c in root.children), 1)
        if share < self.config.reuse.min_commit_visit_share:
            self.drop_tree(f"choice not clear enough to commit to ({share:.0%} of the visits)")
            return
        nodes = detach_subtree(chosen, self._expandable_after_reroot)
        if self.config.search.pruning:
            recompute_closed(nodes)
        self._bounds = ValueBounds()
        for node in nodes:
            if node is not chosen:
                self._bounds.include(node.mean)
        self._anchor = ReuseAnchor(
            model,
            root.state,
            decision.maneuver,
            now_s,
            chosen,
            decision,
            len(nodes),
            max(node.depth for node in nodes),
        )

    def _expandable_after_reroot(self, node: TreeNode) -> bool:
        """Whether a leaf could be expanded at its (new, smaller) depth."""
        if self.config.search.pruning:
            return not self._is_leaf_state(node)
        return not node.outcome.terminal and node.depth < self.config.search.max_depth

    def _feasibility(self, root: TreeNode, model: StepModel) -> dict[Maneuver, bool]:
        feasible = model.feasible_maneuvers(root.state, self.config.maneuver.samples_per_step)
        return {m: m in feasible for m in ALL_MANEUVERS}

    def _search_fresh(self, root: TreeNode, model: StepModel, deadline: float) -> SearchStats:
        """:meth:`_search` from a new root: one compiled call when :attr:`uses_compiled_loop`
        (the same search to the last bit), else in Python."""
        sc = self.config.search
        if not self.uses_compiled_loop:
            return self._search(root, model, deadline, 1, sc.node_budget)
        nodes, iterations, max_depth, stop_reason, self._bounds.low, self._bounds.high = (
            array_tree.run_search(
                self.kernels.search_loop,
                root,
                model,
                deadline,
                sc.node_budget,
                self._rng,
                MAX_ITERATIONS_PER_NODE * sc.node_budget,
            )
        )
        return SearchStats(nodes, iterations, max_depth, stop_reason)

    def _search(
        self, root: TreeNode, model: StepModel, deadline: float, nodes: int, node_limit: int
    ) -> SearchStats:
        """Iterate select / expand / simulate / backpropagate until a budget is used up."""
        sc = self.config.search
        samples = self.config.maneuver.samples_per_step
        iterations, max_depth = 0, 0
        stop_reason = "exhausted"
        while True:
            if nodes >= node_limit:
                stop_reason = "node_budget"
                break
            if self.clock() >= deadline:
                stop_reason = DEADLINE_STOP
                break
            if iterations >= MAX_ITERATIONS_PER_NODE * sc.node_budget:
                stop_reason = "iteration_cap"
                break
            leaf = self._select(root, model, samples)
            if leaf is None:
                break
            iterations += 1
            if not leaf.untried:  # without pruning: a terminal leaf was selected; nothing to add
                self._backup(leaf, dead_end=False)
                continue
            child = self._expand(leaf, model, samples, self._rng)
            nodes += 1
            if sc.pruning and child.outcome.failure:
                self._prune(leaf, child, root)
                continue
            self._backup(child, dead_end=False)
            max_depth = max(max_depth, child.depth)
            if child.closed:
                self._close_upward(leaf)
        return SearchStats(nodes, iterations, max_depth, stop_reason)

    # --- the four steps -----------------------------------------------------------------

    def _select(self, root: TreeNode, model: StepModel, samples: int) -> TreeNode | None:
        """Descend by UCB to a node with untried maneuvers; None when the tree is exhausted."""
        c = self.config.search.exploration_c
        node = root
        while True:
            if node.untried is None:
                node.untried = self._maneuvers_to_try(node, model, samples)
            if node.untried or (not node.children and not self.config.search.pruning):
                return node
            best = select_child(
                node, c, self._bounds if self.config.search.normalize_ucb else None
            )
            if best is None:
                node.closed = True
                if node.parent is None:
                    return None
                self._close_upward(node.parent)
                node = root
                if root.closed:
                    return None
                continue
            node = best

    def _maneuvers_to_try(self, node: TreeNode, model: StepModel, samples: int) -> list[Maneuver]:
        sc = self.config.search
        if node.depth >= sc.max_depth or node.outcome.terminal:
            return []  # the paper: terminal states are never expanded
        if not sc.pruning:
            return list(ALL_MANEUVERS)
        if self._is_leaf_state(node):
            return []
        return model.feasible_maneuvers(node.state, samples)

    def _is_leaf_state(self, node: TreeNode) -> bool:
        """With pruning: terminal, unsafe and maximum-depth states are not expanded."""
        return is_leaf_node(node, self.config.search.max_depth)

    def _expand(
        self, leaf: TreeNode, model: StepModel, samples: int, rng: np.random.Generator
    ) -> TreeNode:
        sc = self.config.search
        assert leaf.untried
        after_lane_change = leaf.maneuver is not None and leaf.maneuver.is_lane_change
        maneuver = draw_maneuver(leaf.untried, after_lane_change, sc.keep_lane_bias, rng)
        result: StepResult = model.step(leaf.state, maneuver, samples)
        child = TreeNode(maneuver, leaf, result.state, result.value, result.levels, result.outcome)
        leaf.children.append(child)
        if sc.pruning and self._is_leaf_state(child):
            child.untried = []
            child.closed = True
        return child

    def _backup(self, node: TreeNode, dead_end: bool) -> None:
        """Backpropagate the new leaf's value, or 0 for a dead end (all continuations fail)."""
        sc = self.config.search
        if sc.backup == "paper":
            backpropagate(node, 0.0 if dead_end else node.value, sc.discount)
        elif sc.backup == "horizon_return":
            backpropagate_horizon_return(node, sc.discount, sc.max_depth, dead_end)
        elif sc.backup == "mixed_return":
            backpropagate_mixed_return(
                node, sc.discount, sc.max_depth, sc.mixed_max_weight, dead_end
            )
        else:
            backpropagate_max_return(node, sc.discount, sc.max_depth, dead_end)
        self._bounds.update_path(node)

    def _prune(self, leaf: TreeNode, child: TreeNode, root: TreeNode) -> None:
        """With pruning, a maneuver whose step fails is cut from the tree (it costs one node).

        Failed children do not dilute their parent's statistics (the parent remembers the
        maneuver in ``failed``); a node all of whose maneuvers fail is a dead end: it backs
        up 0 and is closed.
        """
        leaf.children.remove(child)
        leaf.failed.append(child.maneuver)
        if leaf.untried:
            return
        if not leaf.children and leaf is not root:
            self._backup(leaf, dead_end=True)
            leaf.closed = True
            self._close_upward(leaf.parent)
        else:
            self._close_upward(leaf)

    @staticmethod
    def _close_upward(node: TreeNode | None) -> None:
        """Mark nodes closed while they have nothing untried and only closed children."""
        while (
            node is not None
            and node.untried is not None
            and not node.untried
            and all(child.closed for child in node.children)
        ):
            node.closed = True
            node = node.parent

    # --- decision -----------------------------------------------------------------------

    def _score(self, node: TreeNode) -> float:
        """Decision score: U (paper, eq. 3) or U/m.

        A closed child (terminal, e.g. the exit reached, or fully explored) cannot gain
        visits any more, so under argmax U it is scored as if it had as many visits as its
        most visited sibling: its value is known exactly, and a mission completed now must
        not lose to a sibling that merely kept being explored.
        """
        if self.config.search.decision_rule == "max_mean":
            return node.mean
        if node.closed and node.parent is not None:
            return node.mean * max(sibling.visits for sibling in node.parent.children)
        return node.accumulated

    def _best_child(
        self, node: TreeNode, allowed: Callable[[TreeNode], bool] | None = None
    ) -> TreeNode | None:
        best: TreeNode | None = None
        for child in node.children:  # ties go to the first maneuver in Maneuver order
            if allowed is not None and not allowed(child):
                continue
            if (
                best is None
                or self._score(child) > self._score(best)
                or (self._score(child) == self._score(best) and child.maneuver < best.maneuver)
            ):
                best = child
        return best

    def _decide(
        self,
        root: TreeNode,
        root_feasible: dict[Maneuver, bool],
        stats: SearchStats,
        elapsed_s: float,
    ) -> Decision:
        nodes, depth, iterations, stop_reason = (
            stats.nodes,
            stats.max_depth,
            stats.iterations,
            stats.stop_reason,
        )
        by_maneuver = {child.maneuver: child for child in root.children}
        values = tuple(
            ManeuverValue(m, False, 0.0, 0.0, 0.0, 0, True)
            if m in root.failed
            else self._maneuver_value(m, by_maneuver.get(m), root_feasible[m])
            for m in ALL_MANEUVERS
        )
        # Without pruning the search also tries infeasible maneuvers; the decision never
        # picks one, nor a maneuver whose first step fails.
        best = self._best_child(
            root, lambda c: root_feasible[c.maneuver] and not c.outcome.failure
        )
        step_s = self.config.maneuver.step_duration_s
        if best is None:
            chosen = fallback_maneuver(root.state.speed_mps)
            return Decision(
                chosen,
                values,
                self.name,
                nodes,
                depth,
                iterations,
                elapsed_s,
                (chosen,),
                stop_reason,
                step_s,
                fallback=True,
                reason="no feasible maneuver: fallback",
            )
        sequence = [best] + self._best_path(best)
        return Decision(
            best.maneuver,
            values,
            self.name,
            nodes,
            depth,
            iterations,
            elapsed_s,
            tuple(n.maneuver for n in sequence),
            stop_reason,
            step_s * len(sequence),
            reason=self._explain(root, best),
        )

    @staticmethod
    def _maneuver_value(
        maneuver: Maneuver, child: TreeNode | None, feasible: bool
    ) -> ManeuverValue:
        if child is None:
            return ManeuverValue(maneuver, feasible, 0.0, 0.0, 0.0, 0)
        return ManeuverValue(
            maneuver,
            feasible,
            child.value,
            child.mean,
            child.accumulated,
            child.visits,
            child.outcome.terminal,
        )

    def _best_path(self, root: TreeNode) -> list[TreeNode]:
        """The most promising path below ``root`` (``root`` excluded)."""
        path: list[TreeNode] = []
        node = self._best_child(root)
        while node is not None:
            path.append(node)
            node = self._best_child(node)
        return path

    def _explain(self, root: TreeNode, best: TreeNode) -> str:
        """Which resource separates the choice from the runner-up, along their best paths."""
        others = [c for c in root.children if c is not best]
        if not others:
            return f"{best.maneuver.name}: only candidate"
        runner_up = max(others, key=self._score)
        chosen_u = _path_utilities(best, self)
        other_u = _path_utilities(runner_up, self)
        if chosen_u is None or other_u is None:
            return (
                f"{best.maneuver.name} over {runner_up.maneuver.name}: {runner_up.maneuver.name} "
                f"fails"
            )
        name = max(chosen_u, key=lambda k: chosen_u[k] - other_u[k])
        return (
            f"{best.maneuver.name} over {runner_up.maneuver.name}: {name} "
            f"(+{chosen_u[name] - other_u[name]:.3f} weighted utility along the best path)"
        )


def _with_reuse_info(decision: Decision, mode: str, reason: str, carried_nodes: int) -> Decision:
    """The decision with what tree reuse did this cycle in ``extra`` (reuse enabled only)."""
    extra = dict(decision.extra)
    extra.update({"tree_reuse": mode, "tree_reuse_reason": reason, "reused_nodes": carried_nodes})
    return dataclasses.replace(decision, extra=extra)


def _path_utilities(node: TreeNode, planner: CorMctsPlanner) -> dict[str, float] | None:
    """Mean weighted utility per resource along the best path below ``node`` (None on failure)."""
    path = [node]
    while (nxt := planner._best_child(path[-1])) is not None:
        path.append(nxt)
    if any(n.outcome.failure or n.levels is None for n in path):
        return None
    totals: dict[str, float] = {}
    for n in path:
        assert n.levels is not None
        for key, value in weighted_utilities(n.levels, planner.config.profit).items():
            totals[key] = totals.get(key, 0.0) + value / len(path)
    return totals


def non_finite_ego_decision(planner: str, scene: Scene, horizon_s: float) -> Decision:
    """The fallback decision for an ego state with NaN or inf: nothing can be planned."""
    speed = (
        scene.ego.speed_mps if math.isfinite(scene.ego.speed_mps) else 1.0
    )  # unknown: assume moving
    chosen = fallback_maneuver(speed)
    values = tuple(ManeuverValue(m, False, 0.0, 0.0, 0.0, 0) for m in ALL_MANEUVERS)
    return Decision(
        chosen,
        values,
        planner,
        0,
        0,
        0,
        0.0,
        (chosen,),
        "invalid_input",
        horizon_s,
        fallback=True,
        reason="non-finite ego state: fallback",
    )


def fallback_maneuver(speed_mps: float) -> Maneuver:
    """The safe default when nothing is feasible: brake to a stop, or stand still."""
    return Maneuver.STOP if speed_mps >= STANDSTILL_MPS else Maneuver.KEEP_LANE_SAME_SPEED
