"""``diagnostic_msgs/msg/DiagnosticArray`` building and reading (one status per node)."""

from __future__ import annotations

import enum
from typing import Any, Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


class Level(enum.IntEnum):
    """DiagnosticStatus levels, as integers (the message field is a byte)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


def _text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def status_msg(
    name: str, hardware_id: str, level: Level, message: str, values: Mapping[str, Any]
) -> DiagnosticStatus:
    """One DiagnosticStatus; ``values`` become KeyValue pairs (floats with 6 significant
    digits)."""
    return DiagnosticStatus(
        level=bytes([int(level)]),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=_text(v)) for k, v in values.items()],
    )


def diagnostics_msg(stamp: Time, statuses: list[DiagnosticStatus]) -> DiagnosticArray:
    """The /diagnostics message."""
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = stamp
    return msg


def status_level(status: DiagnosticStatus) -> Level:
    """The level of a status as :class:`Level` (handles the byte field)."""
    raw = status.level
    return Level(raw[0] if isinstance(raw, (bytes, bytearray)) else int(raw))


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The KeyValue pairs of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}
