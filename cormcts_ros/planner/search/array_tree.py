"""The search tree as arrays, for the compiled tree search of the numba backend.

The compiled loop (:mod:`..backends.compiled_tree`) grows the tree of a fresh plan in a
struct of arrays: ``nodes`` (:data:`NODE` records, slot 0 = the root), ``children`` (the
child slots of each node, in insertion order) and ``failed`` (the maneuvers whose step
failed from it, pruned, in order). Afterwards the root gets the :class:`TreeNode`
children the Python loop would have built, each building its own children from the
arrays when first read (a 100 ms tree holds some 40,000 nodes, more than Python can turn
into objects in time), so the decision, its explanation, tree reuse and the debug dump
read the same tree either way. This module is the Python side of that: layout, growth,
the per-plan search parameters, and turning arrays into nodes.
"""

from __future__ import annotations

import functools
import math
from typing import Callable, NamedTuple

import numpy as np

from cormcts_ros.planner.config import PlannerConfig
from cormcts_ros.planner.decision import DEADLINE_STOP
from cormcts_ros.planner.maneuvers import ALL_MANEUVERS, Maneuver
from cormcts_ros.planner.profit import ResourceLevels
from cormcts_ros.planner.search.tree import UNSAFE_SAFETY_LEVEL, TreeNode, discounted_weight
from cormcts_ros.planner.step_model import OUTCOME_OF_CODE, EgoNodeState, StepModel

MANEUVER_COUNT = len(ALL_MANEUVERS)
INITIAL_CAPACITY_NODES = 4096  # [-] node slots allocated first; grown x GROWTH_FACTOR when full
GROWTH_FACTOR = 4  # [-] so a tree never holds more than 4x the slots it uses
UNTRIED_NOT_COMPUTED = -1  # untried mask of a node never selected (TreeNode.untried is None)

NODE = np.dtype(
    [
        ("s_m", np.float64),
        ("d_m", np.float64),
        ("speed_mps", np.float64),
        ("accel_mps2", np.float64),
        ("value", np.float64),
        ("accumulated", np.float64),
        ("safety", np.float64),
        ("speed", np.float64),
        ("objective", np.float64),
        ("comfort", np.float64),
        ("apriori_lane", np.float64),
        ("energy", np.float64),  # ResourceLevels, in field order
        ("best_return", np.float64),
        ("return_sum", np.float64),
        ("parent", np.int64),
        ("maneuver", np.int64),
        ("depth", np.int64),
        ("lane", np.int64),
        ("sample", np.int64),
        ("visits", np.int64),
        ("outcome", np.int64),
        ("untried", np.int64),
        ("children", np.int64),
        ("failed", np.int64),
        ("closed", np.bool_),
        ("has_levels", np.bool_),
    ],
    align=True,
)
LEVEL_FIELDS = ("safety", "speed", "objective", "comfort", "apriori_lane", "energy")

SEARCH = np.dtype(
    [
        ("exploration_c", np.float64),
        ("discount", np.float64),
        ("unsafe_safety_level", np.float64),
        ("keep_lane_bias", np.float64),
        ("mixed_max_weight", np.float64),
        ("deadline_s", np.float64),
        ("max_depth", np.int64),
        ("node_limit", np.int64),
        ("iteration_cap", np.int64),
        ("backup", np.int64),
    ],
    align=True,
)

# Backups the compiled loop implements (SearchConfig.backup -> SEARCH["backup"]).
BACKUP_HORIZON_RETURN, BACKUP_MAX_RETURN, BACKUP_MIXED_RETURN = 0, 1, 2
BACKUP_CODES = {
    "horizon_return": BACKUP_HORIZON_RETURN,
    "max_return": BACKUP_MAX_RETURN,
    "mixed_return": BACKUP_MIXED_RETURN,
}

# Why the loop returned.
STOP_NODE_BUDGET, STOP_DEADLINE, STOP_ITERATION_CAP, STOP_EXHAUSTED, STOP_CAPACITY = range(5)
STOP_REASONS = {
    STOP_NODE_BUDGET: "node_budget",
    STOP_DEADLINE: DEADLINE_STOP,
    STOP_ITERATION_CAP: "iteration_cap",
    STOP_EXHAUSTED: "exhausted",
}

# The loop's running counters, kept across calls when the arrays grow.
COUNT_NODES, COUNT_ITERATIONS, COUNT_MAX_DEPTH = range(3)


class TreeArrays(NamedTuple):
    """The tree of the compiled loop (see the module docstring)."""

    nodes: np.ndarray  # (capacity,) NODE
    children: np.ndarray  # (capacity, maneuvers) int64
    failed: np.ndarray  # (capacity, maneuvers) int64


def implements(config: PlannerConfig) -> bool:
    """Whether the compiled loop implements this search (else the Python loop runs): pruning
    on, the horizon-, max- or mixed-return backup, the normalised UCB. The decision rule is
    applied afterwards in Python, so either rule works."""
    sc = config.search
    return sc.pruning and sc.backup in BACKUP_CODES and sc.normalize_ucb


@functools.lru_cache(maxsize=16)
def discount_weights(discount: float, max_depth: int) -> np.ndarray:
    """:func:`.tree.discounted_weight` for k = 0 .. max_depth + 1, tabulated in Python."""
    weights = np.array([discounted_weight(k, discount) for k in range(max_depth + 2)])
    weights.flags.writeable = False
    return weights


def search_record(
    config: PlannerConfig, deadline_s: float, node_limit: int, iteration_cap: int
) -> np.ndarray:
    """The :data:`SEARCH` record of one run of the compiled loop."""
    sc = config.search
    values = {
        "exploration_c": sc.exploration_c,
        "discount": sc.discount,
        "unsafe_safety_level": UNSAFE_SAFETY_LEVEL,
        "keep_lane_bias": sc.keep_lane_bias,
        "mixed_max_weight": sc.mixed_max_weight,
        "deadline_s": deadline_s,
        "max_depth": sc.max_depth,
        "node_limit": node_limit,
        "iteration_cap": iteration_cap,
        "backup": BACKUP_CODES[sc.backup],
    }
    return np.array([tuple(values[name] for name in SEARCH.names)], dtype=SEARCH)


def root_arrays(
    root_state: EgoNodeState, root_untried: list[Maneuver], capacity: int
) -> TreeArrays:
    """Tree arrays with the root (slot 0) filled in, as ``CorMctsPlanner._fresh_plan`` builds
    it."""
    nodes = np.zeros(capacity, dtype=NODE)
    root = nodes[0]
    root["s_m"], root["d_m"] = root_state.s_m, root_state.d_m
    root["speed_mps"], root["accel_mps2"] = root_state.speed_mps, root_state.accel_mps2
    root["parent"], root["maneuver"] = -1, -1
    root["lane"], root["sample"] = root_state.lane, root_state.sample
    root["untried"] = sum(1 << int(m) for m in root_untried)
    return TreeArrays(
        nodes,
        np.zeros((capacity, MANEUVER_COUNT), dtype=np.int64),
        np.zeros((capacity, MANEUVER_COUNT), dtype=np.int64),
    )


def grown(arrays: TreeArrays, capacity: int) -> TreeArrays:
    """The tree arrays with room for ``capacity`` nodes (contents kept)."""
    out = []
    for array in arrays:
        bigger = np.zeros((capacity,) + array.shape[1:], dtype=array.dtype)
        bigger[: array.shape[0]] = array
        out.append(bigger)
    return TreeArrays(*out)


def run_search(
    search_loop: Callable[..., int],
    root: TreeNode,
    model: StepModel,
    deadline_s: float,
    node_limit: int,
    rng: np.random.Generator,
    iteration_cap: int,
) -> tuple[int, int, int, str, float, float]:
    """Run the compiled loop from the fresh ``root`` (a :class:`TreeNode` with only
    ``untried`` set) and attach the tree it grew below ``root``.

    Returns (nodes, iterations, max depth, stop reason, lowest U/m, highest U/m) like
    ``CorMctsPlanner._search`` plus the value bounds it leaves behind.
    """
    assert root.untried is not None
    config = model.config
    model.forecast.ensure(
        config.search.max_depth * config.maneuver.samples_per_step
    )  # every row, once
    weights = discount_weights(config.search.discount, config.search.max_depth)
    search = search_record(config, deadline_s, node_limit, iteration_cap)
    counters = np.array([1, 0, 0], dtype=np.int64)
    bounds = np.array([math.inf, -math.inf])
    arrays = root_arrays(root.state, root.untried, min(node_limit, INITIAL_CAPACITY_NODES))
    forecast = model.forecast
    while True:
        stop = search_loop(
            arrays,
            counters,
            bounds,
            model.tables,
            forecast.s_rows,
            forecast.v_rows,
            weights,
            search,
            rng,
        )
        if stop != STOP_CAPACITY:
            break
        arrays = grown(arrays, min(node_limit, GROWTH_FACTOR * arrays.nodes.shape[0]))
    attach_tree(root, arrays)
    return (
        int(counters[COUNT_NODES]),
        int(counters[COUNT_ITERATIONS]),
        int(counters[COUNT_MAX_DEPTH]),
        STOP_REASONS[stop],
        float(bounds[0]),
        float(bounds[1]),
    )


# --- arrays -> nodes ----------------------------------------------------------------------------


class _PendingChildren:
    """The children of a node not built yet: the tree arrays and the node's slot in them."""

    __slots__ = ("arrays", "slot")

    def __init__(self, arrays: TreeArrays, slot: int) -> None:
        self.arrays = arrays
        self.slot = slot


_LAZY_CLASSES: dict[type, type] = {}


def _lazy_class(base: type) -> type:
    """A subclass of the node class ``base`` whose ``children`` are built on first access.

    The decision reads only the root's children and a few best paths. On first access a
    node builds its children (as lazy nodes again) and turns into a plain ``base`` node,
    so later code pays nothing.
    """
    cls = _LAZY_CLASSES.get(base)
    if cls is not None:
        return cls
    slot = base.__dict__["children"]

    def get_children(node):
        children = slot.__get__(node, base)
        if type(children) is _PendingChildren:
            children = _build_children(node, children.arrays, children.slot, base)
            slot.__set__(node, children)
            node.__class__ = base
        return children

    def set_children(node, children) -> None:
        slot.__set__(node, children)

    cls = type(
        f"Lazy{base.__name__}",
        (base,),
        {
            "__slots__": (),
            "children": property(get_children, set_children),
            "__doc__": _lazy_class.__doc__,
        },
    )
    _LAZY_CLASSES[base] = cls
    return cls


def attach_tree(root: TreeNode, arrays: TreeArrays) -> None:
    """Give ``root`` its statistics and children from the tree arrays (slot 0)."""
    _fill(root, arrays.nodes[0], arrays.failed[0].tolist())
    root.children = _build_children(root, arrays, 0, type(root))


def _build_children(parent: TreeNode, arrays: TreeArrays, slot: int, base: type) -> list:
    """The ``base`` nodes (lazy until their children are read) below array node ``slot``;
    pruned nodes are not among them."""
    nodes, children, failed = arrays
    cls = _lazy_class(base)
    pending_slot = base.__dict__["children"]
    out = []
    for child_slot in children[slot, : nodes[slot]["children"]].tolist():
        record = nodes[child_slot]
        f = record.item()  # a plain tuple in NODE field order
        row = dict(zip(NODE.names, f))
        node = cls.__new__(cls)
        node.maneuver = ALL_MANEUVERS[row["maneuver"]]
        node.parent = parent
        node.depth = row["depth"]
        node.state = EgoNodeState(
            row["s_m"], row["d_m"], row["lane"], row["speed_mps"], row["accel_mps2"], row["sample"]
        )
        node.value = row["value"]
        node.outcome = OUTCOME_OF_CODE[row["outcome"]]
        node.levels = (
            ResourceLevels(*(row[name] for name in LEVEL_FIELDS)) if row["has_levels"] else None
        )
        node.best_return = row["best_return"]
        _fill_row(node, row, failed[child_slot].tolist())
        pending_slot.__set__(node, _PendingChildren(arrays, child_slot))
        out.append(node)
    return out


def _fill(node: TreeNode, record: np.void, failed_row: list) -> None:
    _fill_row(node, dict(zip(NODE.names, record.item())), failed_row)


def _fill_row(node: TreeNode, row: dict, failed_row: list) -> None:
    """The search statistics of one node from its array row."""
    node.visits = row["visits"]
    node.accumulated = row["accumulated"]
    node.return_sum = row["return_sum"]
    node.closed = bool(row["closed"])
    mask = row["untried"]
    node.untried = (
        None if mask == UNTRIED_NOT_COMPUTED else [m for m in ALL_MANEUVERS if mask >> m & 1]
    )
    node.failed = [ALL_MANEUVERS[m] for m in failed_row[: row["failed"]]]
