"""builtin_interfaces/Time <-> integer nanoseconds (the clock-agnostic form nodes compute with)."""

from __future__ import annotations

from builtin_interfaces.msg import Time

NS_PER_S = 1_000_000_000  # [ns/s]


def time_from_ns(stamp_ns: int) -> Time:
    """A Time message from nanoseconds since the clock's epoch."""
    stamp_ns = int(stamp_ns)
    return Time(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S)


def ns_from_time(stamp: Time) -> int:
    """Nanoseconds since the clock's epoch of a Time message."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)
