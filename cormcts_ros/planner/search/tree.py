"""The search tree: nodes, UCB selection, the backups, the expansion draw.

Node n = <v, m, U, UCB>: immediate profit v of the state (COR-MP), visits m, accumulated
profit U, and UCB(n) = U/m + c sqrt(ln M / m), c = sqrt(2), M the parent's visits (with
``normalize_ucb``, U/m is first rescaled to [0, 1] over the tree's value range).

The scalar rules of the tree (the UCB score, the path returns, the expansion draw, which
states are leaves) are shared math (:func:`jitable`): the compiled tree of the numba
backend (:mod:`..backends.compiled_tree`) applies the same functions to its arrays.
"""

from __future__ import annotations

import math

import numpy as np

from cormcts_ros.planner.backends.shared import jitable
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, KEEP_LANE_MANEUVERS, Maneuver
from cormcts_ros.planner.profit import ResourceLevels
from cormcts_ros.planner.step_kernel import is_failure
from cormcts_ros.planner.step_model import EgoNodeState, Outcome

UNSAFE_SAFETY_LEVEL = 0.25  # [-] with pruning, states below this safety level are not expanded
SPAN_EPSILON = 1e-12  # a smaller range of U/m over the tree counts as none (normalised UCB)
KEEP_LANE_MASK = sum(
    1 << int(m) for m in KEEP_LANE_MANEUVERS
)  # maneuvers favoured after a lane change


# --- shared scalar rules -------------------------------------------------------------------


@jitable
def normalized_mean(mean: float, low: float, span: float) -> float:
    """U/m rescaled to [0, 1] by the tree's smallest U/m and its range (0.5 without a range)."""
    return (mean - low) / span if span > SPAN_EPSILON else 0.5


@jitable
def ucb_score(
    exploit: float, exploration_c: float, log_parent_visits: float, visits: int
) -> float:
    """exploit + c sqrt(ln M / m)."""
    return exploit + exploration_c * math.sqrt(log_parent_visits / visits)


@jitable
def leaf_return_value(value: float, no_tail: bool, discount: float, tail_weight: float) -> float:
    """The raw return of a path ending at a leaf of value v: v + gamma v W, where W weighs
    the steps to the horizon (no tail after a failure or at a dead end)."""
    tail_value = 0.0 if no_tail else value
    return value + discount * tail_value * tail_weight


@jitable
def mixed_accumulated(
    return_sum: float, visits: int, best_return: float, weight: float, max_weight: float
) -> float:
    """U of the mixed backup: U/m = (1 - w) mean normalised return + w best return / W."""
    return (1.0 - max_weight) * return_sum + max_weight * visits * best_return / weight


@jitable
def draw_from_mask(
    untried_mask: int, after_lane_change: bool, keep_lane_bias: float, uniform: float
) -> int:
    """The maneuver drawn from the untried ones (bit mask): uniform, keep-lane favoured after
    a lane change. ``uniform`` is the generator's draw in [0, 1)."""
    total = 0.0
    for m in range(len(ALL_MANEUVERS)):
        if untried_mask >> m & 1:
            total += keep_lane_bias if after_lane_change and (KEEP_LANE_MASK >> m & 1) else 1.0
    threshold = uniform * total
    acc = 0.0
    last = -1
    for m in range(len(ALL_MANEUVERS)):
        if not untried_mask >> m & 1:
            continue
        last = m
        acc += keep_lane_bias if after_lane_change and (KEEP_LANE_MASK >> m & 1) else 1.0
        if threshold < acc:
            return m
    return last


@jitable
def is_leaf_state(
    outcome_code: int,
    depth: int,
    max_depth: int,
    has_levels: bool,
    safety: float,
    unsafe_safety_level: float,
) -> bool:
    """With pruning: terminal, unsafe and maximum-depth states are not expanded."""
    return outcome_code != 0 or depth >= max_depth or (has_levels and safety < unsafe_safety_level)


def discounted_weight(steps: int, discount: float) -> float:
    """sum_{j=0}^{steps-1} gamma^j (the weight of ``steps`` discounted steps).

    Python only (CPython's ``**``); the compiled tree reads it tabulated.
    """
    if steps <= 0:
        return 0.0
    if discount == 1.0:
        return float(steps)
    return (1.0 - discount**steps) / (1.0 - discount)


OUTCOME_CODES = {
    outcome: code
    for code, outcome in enumerate(
        (
            Outcome.RUNNING,
            Outcome.MISSION_DONE,
            Outcome.OFF_ROAD,
            Outcome.MISSION_FAILED,
            Outcome.COLLISION,
        )
    )
}


# --- the node -------------------------------------------------------------------------------


class TreeNode:
    """One node of the search tree (a state reached by a maneuver)."""

    __slots__ = (
        "maneuver",
        "parent",
        "children",
        "untried",
        "depth",
        "state",
        "value",
        "visits",
        "accumulated",
        "outcome",
        "levels",
        "closed",
        "best_return",
        "return_sum",
        "failed",
    )

    def __init__(
        self,
        maneuver: Maneuver | None,
        parent: "TreeNode | None",
        state: EgoNodeState,
        value: float,
        levels: ResourceLevels | None,
        outcome: Outcome,
    ) -> None:
        self.maneuver = maneuver
        self.parent = parent
        self.children: list[TreeNode] = []
        self.untried: list[Maneuver] | None = None  # computed when first selected
        self.depth = 0 if parent is None else parent.depth + 1
        self.state = state
        self.value = value  # v
        self.visits = 0  # m
        self.accumulated = 0.0  # U
        self.outcome = outcome
        self.levels = levels
        self.closed = False
        self.best_return = 0.0  # raw discounted return of the best known path (max/mixed backups)
        self.return_sum = 0.0  # sum of the normalised path returns backed up here (mixed backup)
        self.failed: list[
            Maneuver
        ] = []  # maneuvers whose step failed from here (pruned from the tree)

    @property
    def mean(self) -> float:
        """U / m (0 before the first visit)."""
        return self.accumulated / self.visits if self.visits else 0.0


def is_leaf_node(node: TreeNode, max_depth: int) -> bool:
    """:func:`is_leaf_state` of a node."""
    levels = node.levels
    return is_leaf_state(
        OUTCOME_CODES[node.outcome],
        node.depth,
        max_depth,
        levels is not None,
        levels.safety if levels is not None else 0.0,
        UNSAFE_SAFETY_LEVEL,
    )


def ucb(
    child: TreeNode, parent_visits: int, exploration_c: float, exploit: float | None = None
) -> float:
    """UCB(n) = U(n)/m(n) + c sqrt(ln M / m(n)); unvisited children come first.

    ``exploit`` replaces U/m (the normalised value, see :func:`select_child`).
    """
    if child.visits == 0:
        return math.inf
    value = child.accumulated / child.visits if exploit is None else exploit
    return ucb_score(value, exploration_c, math.log(max(parent_visits, 1)), child.visits)


class ValueBounds:
    """Smallest and largest U/m seen in the tree (for the normalised UCB, as in MuZero)."""

    __slots__ = ("low", "high")

    def __init__(self) -> None:
        self.low = math.inf
        self.high = -math.inf

    def update_path(self, leaf: TreeNode) -> None:
        node: TreeNode | None = leaf
        while node is not None and node.parent is not None:
            mean = node.accumulated / node.visits if node.visits else 0.0  # node.mean, inlined
            if mean < self.low:
                self.low = mean
            if mean > self.high:
                self.high = mean
            node = node.parent

    def include(self, mean: float) -> None:
        self.low = min(self.low, mean)
        self.high = max(self.high, mean)

    def normalize(self, mean: float) -> float:
        return normalized_mean(mean, self.low, self.high - self.low)


def select_child(
    node: TreeNode, exploration_c: float, bounds: ValueBounds | None
) -> TreeNode | None:
    """The open child with the largest UCB; None when every child is closed.

    With ``bounds`` the exploitation term U/m is rescaled to [0, 1] by the smallest and
    largest U/m in the whole tree before the bonus c sqrt(ln M / m) is added (as MuZero
    does), so that c = sqrt(2) balances exploration against the spread of values the
    tree actually sees rather than against the nominal [0, 1] range of v.
    """
    log_visits = math.log(max(node.visits, 1))  # ln M is the same for all children
    low = bounds.low if bounds is not None else 0.0
    span = bounds.high - bounds.low if bounds is not None else 0.0
    best, best_score = None, -math.inf
    for child in node.children:
        if child.closed:
            continue
        visits = child.visits
        if visits == 0:
            return child
        exploit = child.accumulated / visits
        if bounds is not None:
            exploit = normalized_mean(exploit, low, span)
        score = ucb_score(exploit, exploration_c, log_visits, visits)
        if score > best_score:
            best, best_score = child, score
    return best


# --- backups ----------------------------------------------------------------------------------


def backpropagate(leaf: TreeNode, value: float, discount: float) -> None:
    """The paper's backup (eq. 2): U(n) <- U(n) + gamma^t v and m(n) <- m(n) + 1 from
    ``leaf`` (t = 0) to the root."""
    node: TreeNode | None = leaf
    weight = 1.0
    while node is not None:
        node.accumulated += weight * value
        node.visits += 1
        weight *= discount
        node = node.parent


def leaf_return(leaf: TreeNode, discount: float, horizon_depth: int, dead_end: bool) -> float:
    """The raw return of the path ending at ``leaf``: its value, held to ``horizon_depth``
    unless the step failed or the leaf is a dead end."""
    return leaf_return_value(
        leaf.value,
        leaf.outcome.failure or dead_end,
        discount,
        discounted_weight(horizon_depth - leaf.depth, discount),
    )


def refresh_best_return(node: TreeNode, discount: float) -> None:
    """R*(n) = v_n + gamma max over the children of R*(child) (``node`` has children)."""
    node.best_return = node.value + discount * max(c.best_return for c in node.children)


def backpropagate_horizon_return(
    leaf: TreeNode, discount: float, horizon_depth: int, dead_end: bool = False
) -> None:
    """U(n) <- U(n) + normalised discounted return of the path below n.

    The return of node n at depth k along the path to the leaf at depth D is sum_{j=k..D}
    gamma^(j-k) v_j, plus the leaf's value held until ``horizon_depth`` (0 after a failure or at a
    dead end), divided by the total weight sum_{j=k..H} gamma^(j-k) so that it stays in [0, 1].
    Every path is thus valued over the same horizon, which removes the paper backup's preference
    for shallow subtrees. m(n) <- m(n) + 1 as in the paper.
    """
    raw = leaf_return(leaf, discount, horizon_depth, dead_end)
    node: TreeNode | None = leaf
    while node is not None:
        if node.parent is not None:
            node.accumulated += raw / discounted_weight(horizon_depth - node.depth + 1, discount)
        node.visits += 1
        parent = node.parent
        if parent is not None and parent.parent is not None:
            raw = parent.value + discount * raw
        node = parent


def backpropagate_max_return(
    leaf: TreeNode, discount: float, horizon_depth: int, dead_end: bool = False
) -> None:
    """The value of the best path (for deterministic predictions): the mixed backup with w = 1.

    Q*(n) = (v_n + gamma max_child R*(child)) / W_n, where a leaf's R* is its value held
    to ``horizon_depth`` (0 after a failure or at a dead end) and W_n normalises to
    [0, 1] as in :func:`backpropagate_horizon_return`. The paper's node statistics are
    kept: m(n) <- m(n) + 1 and U(n) = m(n) Q*(n), so U/m is Q* and argmax U prefers
    well-visited, high-value children.
    """
    backpropagate_mixed_return(leaf, discount, horizon_depth, 1.0, dead_end)


def backpropagate_mixed_return(
    leaf: TreeNode, discount: float, horizon_depth: int, max_weight: float, dead_end: bool = False
) -> None:
    """U/m = (1 - w) mean path return + w best path return.

    The mean (``return_sum / m``, what :func:`backpropagate_horizon_return` keeps) is
    robust where the forecast is wrong; the best path (:func:`backpropagate_max_return`)
    keeps continuations that were tried and found bad from dragging a good state down.
    ``max_weight`` = w in [0, 1]: 0 is horizon_return, 1 is max_return.
    """
    raw = leaf_return(leaf, discount, horizon_depth, dead_end)
    if dead_end or not leaf.children:
        leaf.best_return = raw
    node: TreeNode | None = leaf
    while node is not None:
        node.visits += 1
        parent = node.parent
        if parent is not None:
            weight = discounted_weight(horizon_depth - node.depth + 1, discount)
            node.return_sum += raw / weight
            if node is not leaf and node.children:
                refresh_best_return(node, discount)
            node.accumulated = mixed_accumulated(
                node.return_sum, node.visits, node.best_return, weight, max_weight
            )
            if parent.parent is not None:
                raw = parent.value + discount * raw
        node = parent


# --- expansion --------------------------------------------------------------------------------


def draw_maneuver(
    untried: list[Maneuver],
    after_lane_change: bool,
    keep_lane_bias: float,
    rng: np.random.Generator,
) -> Maneuver:
    """Draw (and remove) one untried maneuver (:func:`draw_from_mask`)."""
    mask = 0
    for maneuver in untried:
        mask |= 1 << int(maneuver)
    drawn = ALL_MANEUVERS[draw_from_mask(mask, after_lane_change, keep_lane_bias, rng.random())]
    untried.remove(drawn)
    return drawn


def tree_to_dict(node: TreeNode, max_depth: int = 100, depth: int = 0) -> dict:
    """The (sub)tree as plain data for offline inspection (JSON-serialisable); ``depth``
    counts from ``node`` (a reused tree's nodes keep depths relative to its own root)."""
    out = {
        "maneuver": node.maneuver.name if node.maneuver is not None else "ROOT",
        "depth": depth,
        "v": round(node.value, 6),
        "m": node.visits,
        "U": round(node.accumulated, 6),
        "mean": round(node.mean, 6),
        "outcome": node.outcome.value,
        "s_m": round(node.state.s_m, 3),
        "lane": node.state.lane,
        "speed_mps": round(node.state.speed_mps, 3),
    }
    if node.levels is not None:
        out["resources"] = {k: round(v, 6) for k, v in node.levels.as_dict().items()}
    if depth < max_depth and node.children:
        out["children"] = [tree_to_dict(child, max_depth, depth + 1) for child in node.children]
    return out


__all__ = [
    "KEEP_LANE_MASK",
    "OUTCOME_CODES",
    "SPAN_EPSILON",
    "TreeNode",
    "UNSAFE_SAFETY_LEVEL",
    "ValueBounds",
    "backpropagate",
    "backpropagate_horizon_return",
    "backpropagate_max_return",
    "backpropagate_mixed_return",
    "discounted_weight",
    "draw_from_mask",
    "draw_maneuver",
    "is_failure",
    "is_leaf_node",
    "is_leaf_state",
    "leaf_return",
    "leaf_return_value",
    "mixed_accumulated",
    "normalized_mean",
    "refresh_best_return",
    "select_child",
    "tree_to_dict",
    "ucb",
    "ucb_score",
]
