"""The core's math written once: marked here, run as plain Python, compiled by numba.

A function decorated with :func:`jitable` is an ordinary Python function: the Python
backend calls it as it is. The numba backend (:mod:`.numba_backend`) registers every
marked function with ``numba.extending.register_jitable`` before it compiles anything,
so compiled code calls the very same source. Marked functions therefore use only what
numba compiles: numbers, numpy arrays (structured ones included), tuples and ``math``.
"""

from __future__ import annotations

from typing import Callable, TypeVar

F = TypeVar("F", bound=Callable)

SHARED_FUNCTIONS: list[Callable] = []  # every function marked so far, in definition order
_on_mark: list[Callable[[Callable], None]] = []  # set by the numba backend once it is loaded


def jitable(func: F) -> F:
    """Mark ``func`` as shared math (returned unchanged)."""
    SHARED_FUNCTIONS.append(func)
    for hook in _on_mark:
        hook(func)
    return func


def on_mark(hook: Callable[[Callable], None]) -> None:
    """Call ``hook`` for every marked function, now and for those marked later."""
    _on_mark.append(hook)
    for func in list(SHARED_FUNCTIONS):
        hook(func)
