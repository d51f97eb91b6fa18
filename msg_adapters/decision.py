"""Planner outputs: the chosen maneuver (``std_msgs/String``) and the per-maneuver values.

- ``planner/maneuver``: ``std_msgs/msg/String``, ``data`` = the maneuver name, one of
  :data:`MANEUVER_NAMES` (e.g. ``KEEP_LANE_SAME_SPEED``).
- ``planner/maneuver_values``: ``std_msgs/msg/String`` whose ``data`` is one JSON object
  (schema :data:`VALUES_SCHEMA`): the chosen maneuver, the search statistics, the cycle
  timing, and a ``maneuvers`` list with one labelled entry per maneuver, in
  :class:`Maneuver` order (``maneuver``, ``feasible``, ``immediate_value``,
  ``mean_value``, ``accumulated_value``, ``visits``, ``terminal``). Labels travel with
  the numbers, so any language with a JSON parser can read it without this package.
  With tree reuse on it also carries ``tree_reuse`` (rebuilt / continued / advanced),
  ``tree_reuse_reason`` and ``reused_nodes`` (nodes carried over from earlier cycles).
"""

from __future__ import annotations

import json
from typing import Any, Mapping

from std_msgs.msg import String

from cormcts_ros.planner import Decision, Maneuver, ManeuverValue
from msg_adapters.errors import AdapterError
from msg_adapters.json_numbers import json_number

VALUES_SCHEMA = "cormcts_ros/maneuver_values/1"
REUSE_FIELDS: tuple[str, ...] = (
    "tree_reuse",
    "tree_reuse_reason",
    "reused_nodes",
)  # Decision.extra keys
MANEUVER_NAMES: tuple[str, ...] = tuple(m.name for m in Maneuver)
VALUE_FIELDS: tuple[str, ...] = (
    "feasible",
    "immediate_value",
    "mean_value",
    "accumulated_value",
    "visits",
    "terminal",
)


def maneuver_to_msg(maneuver: Maneuver) -> String:
    """The human-readable maneuver message."""
    return String(data=Maneuver(maneuver).name)


def maneuver_from_msg(msg: String) -> Maneuver:
    """The maneuver named by a message; :class:`AdapterError` for unknown names."""
    name = msg.data.strip()
    if name not in MANEUVER_NAMES:
        raise AdapterError(
            f"maneuver: unknown maneuver {name!r} (known: {', '.join(MANEUVER_NAMES)})"
        )
    return Maneuver[name]


def maneuver_value_dict(value: ManeuverValue) -> dict[str, Any]:
    """One labelled entry of the ``maneuvers`` list."""
    return {
        "maneuver": value.maneuver.name,
        "feasible": bool(value.feasible),
        "immediate_value": json_number(value.immediate_value),
        "mean_value": json_number(value.mean_value),
        "accumulated_value": json_number(value.accumulated_value),
        "visits": int(value.visits),
        "terminal": bool(value.terminal),
        "target_lane": value.target_lane,
        "target_speed_mps": json_number(value.target_speed_mps),
    }


def decision_to_values_dict(
    decision: Decision, cycle: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The values payload of a decision; ``cycle`` adds node-side fields (stamps, latency,
    inputs)."""
    payload: dict[str, Any] = {
        "schema": VALUES_SCHEMA,
        "chosen": decision.maneuver.name,
        "planner": decision.planner,
        "fallback": bool(decision.fallback),
        "reason": decision.reason,
        "nodes": int(decision.nodes),
        "depth": int(decision.depth),
        "iterations": int(decision.iterations),
        "stop_reason": decision.stop_reason,
        "planning_time_ms": json_number(1000.0 * decision.elapsed_s),
        "horizon_s": json_number(decision.horizon_s),
        "best_sequence": [m.name for m in decision.best_sequence],
        "ego_lane": decision.ego_lane,
        "target_lane": decision.target_lane,
        "target_speed_mps": json_number(decision.target_speed_mps),
        "maneuvers": [maneuver_value_dict(v) for v in decision.values],
    }
    for key in REUSE_FIELDS:  # present when tree reuse is enabled (core.reuse.enabled)
        if key in decision.extra:
            payload[key] = decision.extra[key]
    payload.update(dict(cycle or {}))
    return payload


def decision_to_values_msg(decision: Decision, cycle: Mapping[str, Any] | None = None) -> String:
    """The ``planner/maneuver_values`` message of a decision."""
    return String(data=json.dumps(decision_to_values_dict(decision, cycle), separators=(",", ":")))


def json_payload(msg: String, what: str, schema: str) -> dict[str, Any]:
    """The JSON object carried by a String message, checked for its ``schema`` field."""
    try:
        payload = json.loads(msg.data)
    except json.JSONDecodeError as exc:
        raise AdapterError(f"{what}: not JSON ({exc})") from exc
    if not isinstance(payload, dict) or payload.get("schema") != schema:
        raise AdapterError(f"{what}: schema is not {schema!r}")
    return payload


def values_from_msg(msg: String) -> dict[str, Any]:
    """Parse and check a values message; :class:`AdapterError` when it is not one."""
    payload = json_payload(msg, "maneuver_values", VALUES_SCHEMA)
    entries = payload.get("maneuvers")
    if not isinstance(entries, list) or [e.get("maneuver") for e in entries] != list(
        MANEUVER_NAMES
    ):
        raise AdapterError("maneuver_values: 'maneuvers' must list all six maneuvers in order")
    for entry in entries:
        missing = [f for f in VALUE_FIELDS if f not in entry]
        if missing:
            raise AdapterError(f"maneuver_values: {entry['maneuver']} lacks {', '.join(missing)}")
    if payload.get("chosen") not in MANEUVER_NAMES:
        raise AdapterError(f"maneuver_values: unknown chosen maneuver {payload.get('chosen')!r}")
    return payload
