"""When the planner process collects garbage: between cycles, never inside a deadline.

No rclpy here: the node executables and the in-process soak use the same policy.
"""

from __future__ import annotations

import gc


def adopt_cycle_gc_policy() -> None:
    """Freeze what startup allocated and collect garbage only between planning cycles.

    The ~1e5 objects of numpy, numba and rclpy are long-lived; left in the collector's
    oldest generation, each full collection walks them all (~40 ms measured), which lands
    inside a planning cycle now and then. Frozen (gc.freeze), they are never scanned. The
    planner's search trees are reference cycles (a node and its parent): with automatic
    collection they pile up until a full collection, so RSS climbs by megabytes between
    them. Automatic collection is therefore turned off and the node collects after every
    cycle's outputs are out (:func:`collect_between_cycles`), never inside a deadline.
    """
    gc.collect()
    gc.freeze()
    gc.disable()


def collect_between_cycles() -> None:
    """Collect garbage now, if automatic collection is off (the node executables' policy)."""
    if not gc.isenabled():
        gc.collect()
