"""The tree search of a fresh plan as one numba call (imported by the numba backend only).

This is the Python loop of ``CorMctsPlanner._search`` (pruning, normalised UCB, the
horizon-, max- or mixed-return backup) over the arrays of :mod:`..search.array_tree`,
in the same order: the tree bookkeeping is written again for arrays, while every rule it
applies (the step and its score, feasibility, the UCB score, the path returns, the draw,
which states are leaves) is the shared math the Python loop calls. ``min``/``max`` of
Python are written out as comparisons, so that ties resolve the way Python resolves them:
the first argument is kept unless a later one is strictly smaller (larger).

The deadline is read from ``CLOCK_MONOTONIC``, the clock behind ``time.perf_counter`` on
Linux, before every expansion, as in the Python loop (at most one expansion late); the
expansion draws come from the planner's own ``numpy.random.Generator``, whose bit
generator numba advances exactly as Python does.
"""

from __future__ import annotations

import math
import sys
import time

import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.search.array_tree import (
    BACKUP_MAX_RETURN,
    BACKUP_MIXED_RETURN,
    COUNT_ITERATIONS,
    COUNT_MAX_DEPTH,
    COUNT_NODES,
    STOP_CAPACITY,
    STOP_DEADLINE,
    STOP_EXHAUSTED,
    STOP_ITERATION_CAP,
    STOP_NODE_BUDGET,
    UNTRIED_NOT_COMPUTED,
)
from cormcts_ros.planner.search.tree import (
    draw_from_mask,
    is_leaf_state,
    leaf_return_value,
    mixed_accumulated,
    normalized_mean,
    ucb_score,
)
from cormcts_ros.planner.step_kernel import STEP_RUNNING, feasible_mask, is_failure, simulate_step

NS_PER_S = 1_000_000_000

jit = numba.njit(cache=True, nogil=True)


def clock_available() -> bool:
    """Whether compiled code can read ``time.perf_counter``'s clock itself (64-bit Linux)."""
    info = time.get_clock_info("perf_counter")
    return (
        sys.platform.startswith("linux")
        and sys.maxsize > 2**32
        and hasattr(time, "CLOCK_MONOTONIC")
        and "CLOCK_MONOTONIC" in info.implementation
    )


@intrinsic
def _monotonic_ns(typingctx):
    """clock_gettime(CLOCK_MONOTONIC) in ns, called by symbol from compiled code (cacheable;
    a 64-bit ``struct timespec``, see :func:`clock_available`)."""

    def codegen(context, builder, signature, args):
        i64, i32 = ir.IntType(64), ir.IntType(32)
        timespec = ir.LiteralStructType([i64, i64])
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(i32, [i32, timespec.as_pointer()]), "clock_gettime"
        )
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(fn, [ir.Constant(i32, time.CLOCK_MONOTONIC), ts])
        sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
        nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
        return builder.add(builder.mul(sec, ir.Constant(i64, NS_PER_S)), nsec)

    return types.int64(), codegen


@jit
def perf_counter_s():
    """``time.perf_counter()``: the same clock, converted to seconds as CPython does."""
    ns = _monotonic_ns()
    if ns % NS_PER_S == 0:
        return float(ns // NS_PER_S)
    return float(ns) / 1e9


@jit
def _weight(weights, steps):
    """``tree.discounted_weight(steps)``, tabulated (0 for steps <= 0)."""
    return weights[steps] if steps > 0 else 0.0


@jit
def _is_leaf(node, search):
    return is_leaf_state(
        node["outcome"],
        node["depth"],
        search["max_depth"],
        node["has_levels"],
        node["safety"],
        search["unsafe_safety_level"],
    )


@jit
def _maneuvers_to_try(tree, slot, tables, search):
    """``CorMctsPlanner._maneuvers_to_try`` (pruning), as a mask."""
    node = tree.nodes[slot]
    if (
        node["depth"] >= search["max_depth"]
        or node["outcome"] != STEP_RUNNING
        or _is_leaf(node, search)
    ):
        return 0
    return feasible_mask(
        tables, node["s_m"], node["speed_mps"], node["lane"], tables.params[0]["samples_per_step"]
    )


@jit
def _select_child(tree, slot, bounds, exploration_c):
    """``tree.select_child`` with the normalised UCB; -1 when every child is closed."""
    nodes = tree.nodes
    log_visits = math.log(max(nodes[slot]["visits"], 1))
    low = bounds[0]
    span = bounds[1] - bounds[0]
    best = -1
    best_score = -math.inf
    for k in range(nodes[slot]["children"]):
        child = tree.children[slot, k]
        if nodes[child]["closed"]:
            continue
        visits = nodes[child]["visits"]
        if visits == 0:
            return child
        exploit = normalized_mean(nodes[child]["accumulated"] / visits, low, span)
        score = ucb_score(exploit, exploration_c, log_visits, visits)
        if score > best_score:
            best, best_score = child, score
    return best


@jit
def _close_upward(tree, slot):
    """``CorMctsPlanner._close_upward``."""
    nodes = tree.nodes
    while slot >= 0 and nodes[slot]["untried"] == 0:
        for k in range(nodes[slot]["children"]):
            if not nodes[tree.children[slot, k]]["closed"]:
                return
        nodes[slot]["closed"] = True
        slot = nodes[slot]["parent"]


@jit
def _leaf_return(nodes, leaf, dead_end, weights, discount, horizon):
    """``tree.leaf_return``."""
    return leaf_return_value(
        nodes[leaf]["value"],
        is_failure(nodes[leaf]["outcome"]) or dead_end,
        discount,
        _weight(weights, horizon - nodes[leaf]["depth"]),
    )


@jit
def _backup_mixed_return(tree, leaf, dead_end, weights, max_weight, search):
    """``tree.backpropagate_mixed_return`` with w = ``max_weight``."""
    nodes = tree.nodes
    discount = search["discount"]
    horizon = search["max_depth"]
    raw = _leaf_return(nodes, leaf, dead_end, weights, discount, horizon)
    if dead_end or nodes[leaf]["children"] == 0:
        nodes[leaf]["best_return"] = raw
    slot = leaf
    while slot >= 0:
        nodes[slot]["visits"] += 1
        parent = nodes[slot]["parent"]
        if parent >= 0:
            weight = _weight(weights, horizon - nodes[slot]["depth"] + 1)
            nodes[slot]["return_sum"] += raw / weight
            count = nodes[slot]["children"]
            if slot != leaf and count > 0:  # tree.refresh_best_return
                best = nodes[tree.children[slot, 0]]["best_return"]
                for k in range(1, count):
                    best = max(best, nodes[tree.children[slot, k]]["best_return"])
                nodes[slot]["best_return"] = nodes[slot]["value"] + discount * best
            nodes[slot]["accumulated"] = mixed_accumulated(
                nodes[slot]["return_sum"],
                nodes[slot]["visits"],
                nodes[slot]["best_return"],
                weight,
                max_weight,
            )
            if nodes[parent]["parent"] >= 0:
                raw = nodes[parent]["value"] + discount * raw
        slot = parent


@jit
def _backup_horizon_return(tree, leaf, dead_end, weights, search):
    """``tree.backpropagate_horizon_return``."""
    nodes = tree.nodes
    discount = search["discount"]
    horizon = search["max_depth"]
    raw = _leaf_return(nodes, leaf, dead_end, weights, discount, horizon)
    slot = leaf
    while slot >= 0:
        parent = nodes[slot]["parent"]
        if parent >= 0:
            nodes[slot]["accumulated"] += raw / _weight(
                weights, horizon - nodes[slot]["depth"] + 1
            )
        nodes[slot]["visits"] += 1
        if parent >= 0 and nodes[parent]["parent"] >= 0:
            raw = nodes[parent]["value"] + discount * raw
        slot = parent


@jit
def _backup(tree, leaf, dead_end, weights, bounds, search):
    """``CorMctsPlanner._backup``: the configured backup, then ``ValueBounds.update_path``."""
    if search["backup"] == BACKUP_MAX_RETURN:  # the mixed backup with w = 1
        _backup_mixed_return(tree, leaf, dead_end, weights, 1.0, search)
    elif search["backup"] == BACKUP_MIXED_RETURN:
        _backup_mixed_return(tree, leaf, dead_end, weights, search["mixed_max_weight"], search)
    else:
        _backup_horizon_return(tree, leaf, dead_end, weights, search)
    nodes = tree.nodes
    slot = leaf
    while slot >= 0 and nodes[slot]["parent"] >= 0:
        visits = nodes[slot]["visits"]
        mean = nodes[slot]["accumulated"] / visits if visits else 0.0
        if mean < bounds[0]:
            bounds[0] = mean
        if mean > bounds[1]:
            bounds[1] = mean
        slot = nodes[slot]["parent"]


@jit
def _select(tree, bounds, tables, search):
    """``CorMctsPlanner._select`` (pruning): the slot of the node to expand, -1 when exhausted."""
    nodes = tree.nodes
    slot = 0
    while True:
        if nodes[slot]["untried"] == UNTRIED_NOT_COMPUTED:
            nodes[slot]["untried"] = _maneuvers_to_try(tree, slot, tables, search)
        if nodes[slot]["untried"] != 0:
            return slot
        best = _select_child(tree, slot, bounds, search["exploration_c"])
        if best < 0:
            nodes[slot]["closed"] = True
            parent = nodes[slot]["parent"]
            if parent < 0:
                return -1
            _close_upward(tree, parent)
            slot = 0
            if nodes[0]["closed"]:
                return -1
            continue
        slot = best


@jit
def _prune(tree, leaf, child, weights, bounds, search):
    """``CorMctsPlanner._prune``: cut the failed ``child`` from ``leaf``."""
    nodes = tree.nodes
    count = nodes[leaf]["children"]
    k = 0
    while tree.children[leaf, k] != child:
        k += 1
    for j in range(k, count - 1):
        tree.children[leaf, j] = tree.children[leaf, j + 1]
    nodes[leaf]["children"] = count - 1
    tree.failed[leaf, nodes[leaf]["failed"]] = nodes[child]["maneuver"]
    nodes[leaf]["failed"] += 1
    if nodes[leaf]["untried"] != 0:
        return
    if nodes[leaf]["children"] == 0 and leaf != 0:
        _backup(tree, leaf, True, weights, bounds, search)
        nodes[leaf]["closed"] = True
        _close_upward(tree, nodes[leaf]["parent"])
    else:
        _close_upward(tree, leaf)


@jit
def _expand(tree, leaf, child, m, tables, fs, fv):
    """Simulate maneuver ``m`` from ``leaf`` into the new slot ``child``
    (``CorMctsPlanner._expand``)."""
    nodes = tree.nodes
    parent = nodes[leaf]
    origin_row = tables.params[0]["lane_count"] if parent["sample"] == 0 else parent["lane"]
    code, s_m, d_m, v_mps, a_mps2, lane, sample, value, levels = simulate_step(
        tables,
        fs,
        fv,
        parent["s_m"],
        parent["d_m"],
        parent["speed_mps"],
        parent["lane"],
        parent["sample"],
        origin_row,
        m,
        tables.params[0]["samples_per_step"],
    )
    node = nodes[child]
    node["parent"], node["maneuver"], node["depth"] = leaf, m, parent["depth"] + 1
    node["visits"], node["children"], node["failed"] = 0, 0, 0
    node["closed"], node["untried"], node["accumulated"] = False, UNTRIED_NOT_COMPUTED, 0.0
    node["best_return"], node["return_sum"] = 0.0, 0.0
    node["s_m"], node["d_m"], node["speed_mps"], node["accel_mps2"] = s_m, d_m, v_mps, a_mps2
    node["lane"], node["sample"], node["outcome"], node["value"] = lane, sample, code, value
    node["safety"], node["speed"], node["objective"] = levels[0], levels[1], levels[2]
    node["comfort"], node["apriori_lane"], node["energy"] = levels[3], levels[4], levels[5]
    node["has_levels"] = True


@jit
def search_loop(tree, counters, bounds, tables, fs, fv, weights, search_params, rng):
    """``CorMctsPlanner._search`` over the tree arrays; returns a ``STOP_*`` code.

    ``STOP_CAPACITY`` when the arrays are full: the caller grows them and calls again (all
    loop state is in the arrays, ``counters`` and ``bounds``).
    """
    search = search_params[0]
    nodes = tree.nodes
    capacity = nodes.shape[0]
    count, iterations, max_depth = (
        counters[COUNT_NODES],
        counters[COUNT_ITERATIONS],
        counters[COUNT_MAX_DEPTH],
    )
    stop = STOP_EXHAUSTED
    while True:
        if count >= search["node_limit"]:
            stop = STOP_NODE_BUDGET
            break
        if count >= capacity:
            stop = STOP_CAPACITY
            break
        if perf_counter_s() >= search["deadline_s"]:
            stop = STOP_DEADLINE
            break
        if iterations >= search["iteration_cap"]:
            stop = STOP_ITERATION_CAP
            break
        leaf = _select(tree, bounds, tables, search)
        if leaf < 0:
            break
        iterations += 1
        parent_maneuver = nodes[leaf]["maneuver"]
        after_lane_change = (
            parent_maneuver == Maneuver.CHANGE_LANE_LEFT
            or parent_maneuver == Maneuver.CHANGE_LANE_RIGHT
        )
        m = draw_from_mask(
            nodes[leaf]["untried"], after_lane_change, search["keep_lane_bias"], rng.random()
        )
        nodes[leaf]["untried"] &= ~(1 << m)
        child = count
        _expand(tree, leaf, child, m, tables, fs, fv)
        tree.children[leaf, nodes[leaf]["children"]] = child
        nodes[leaf]["children"] += 1
        if _is_leaf(nodes[child], search):
            nodes[child]["untried"] = 0
            nodes[child]["closed"] = True
        count += 1
        if is_failure(nodes[child]["outcome"]):
            _prune(tree, leaf, child, weights, bounds, search)
            continue
        _backup(tree, child, False, weights, bounds, search)
        if nodes[child]["depth"] > max_depth:
            max_depth = nodes[child]["depth"]
        if nodes[child]["closed"]:
            _close_upward(tree, leaf)
    counters[COUNT_NODES], counters[COUNT_ITERATIONS], counters[COUNT_MAX_DEPTH] = (
        count,
        iterations,
        max_depth,
    )
    return stop
