"""``planner/debug``: one JSON object per cycle explaining the command (``std_msgs/String``).

Schema :data:`DEBUG_SCHEMA`. Keys: ``chosen`` (the supervised maneuver that was published),
``planner_maneuver`` (the planner's own choice), ``rule`` and ``rule_reason`` (the
supervisor rule that decided, e.g. ``planner``, ``gate``, ``commit``, ``abort``, ``hold``,
``hysteresis``, ``recovery``, ``fallback``, ``disabled``), ``decided_by`` (the planner's
``Decision.reason``: which resource decided), ``gate`` (the gap model's check: target lane,
leader / follower gap and required gap [m], or null), ``lane_change_active``, ``stuck``,
``maneuvers`` (per maneuver: value, U, U/m, visits, feasible), ``nodes``, ``depth``,
``iterations``, ``stop_reason``, plus the node's cycle fields and, when enabled, ``tree``.
Non-finite numbers travel as null.
"""

from __future__ import annotations

import json
from typing import Any, Mapping

from std_msgs.msg import String

from cormcts_ros.planner.safety_gate import GateResult
from cormcts_ros.planner.supervisor import SupervisedDecision
from msg_adapters.decision import json_payload, maneuver_value_dict
from msg_adapters.json_numbers import json_number

DEBUG_SCHEMA = "cormcts_ros/debug/1"


def gate_dict(gate: GateResult | None) -> dict[str, Any] | None:
    """The safety gate's result as plain data (inf gaps = no vehicle there = null)."""
    if gate is None:
        return None
    return {
        "safe": bool(gate.safe),
        "target_lane": int(gate.target_lane),
        "leader_gap_m": json_number(gate.leader_gap_m),
        "leader_required_m": json_number(gate.leader_required_m),
        "follower_gap_m": json_number(gate.follower_gap_m),
        "follower_required_m": json_number(gate.follower_required_m),
        "reason": gate.reason,
    }


def debug_dict(
    supervised: SupervisedDecision,
    cycle: Mapping[str, Any] | None = None,
    tree: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The debug payload of one cycle."""
    d = supervised.decision
    payload: dict[str, Any] = {
        "schema": DEBUG_SCHEMA,
        "chosen": supervised.maneuver.name,
        "planner_maneuver": d.maneuver.name,
        "rule": supervised.rule,
        "rule_reason": supervised.reason,
        "decided_by": d.reason,
        "fallback": bool(d.fallback),
        "gate": gate_dict(supervised.gate),
        "lane_change_active": bool(supervised.lane_change_active),
        "stuck": bool(supervised.stuck),
        "planner": d.planner,
        "nodes": int(d.nodes),
        "depth": int(d.depth),
        "iterations": int(d.iterations),
        "stop_reason": d.stop_reason,
        "planning_time_ms": json_number(1000.0 * d.elapsed_s),
        "best_sequence": [m.name for m in d.best_sequence],
        "maneuvers": [maneuver_value_dict(v) for v in d.values],
    }
    payload.update(dict(cycle or {}))
    payload["tree"] = dict(tree) if tree is not None else None
    return payload


def debug_to_msg(
    supervised: SupervisedDecision,
    cycle: Mapping[str, Any] | None = None,
    tree: Mapping[str, Any] | None = None,
) -> String:
    """The ``planner/debug`` message."""
    return String(
        data=json.dumps(
            debug_dict(supervised, cycle, tree),
            separators=(",", ":"),
            allow_nan=False,
            default=_non_json,
        )
    )


def _non_json(value: Any) -> Any:
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def debug_from_msg(msg: String) -> dict[str, Any]:
    """Parse and check a debug message; :class:`AdapterError` when it is not one."""
    return json_payload(msg, "debug", DEBUG_SCHEMA)
