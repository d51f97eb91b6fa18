"""The parameter tables of docs/ros_interface.md, generated from the declared parameters.

``python -m cormcts_ros.param_tables`` prints one Markdown table per group (node, road,
core, supervisor, debug); test/test_param_docs.py checks that the document holds every
row exactly as printed here, so the documentation cannot drift from the code.
"""

from __future__ import annotations

import json
import sys
from typing import Any, Iterable, Sequence

from .ros_params import ParamSpec, core_specs, debug_specs, node_specs, road_specs, supervisor_specs

TABLE_HEADER = ("| name | type | default | range / choices | description |", "|---|---|---|---|---|")


def _default_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if value in (float("inf"), float("-inf")):
            return ".inf" if value > 0 else "-.inf"  # YAML's spelling, as in the params files
        return f"{value:g}"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_default_text(v) for v in value) + "]"
    return "[] (empty)" if value is None else str(value)


def _range_text(spec: ParamSpec) -> str:
    if spec.choices:
        return ", ".join(spec.choices)
    if spec.min_value is not None and spec.max_value is not None:
        return f"[{spec.min_value:g}, {spec.max_value:g}]"
    return ""


def markdown_row(spec: ParamSpec) -> str:
    """One table row: name, type, default, range or choices, description."""
    description = spec.description.replace("|", "/")
    return f"| `{spec.name}` | {spec.kind} | `{_default_text(spec.default)}` | {_range_text(spec)} | {description} |"


def markdown_table(specs: Iterable[ParamSpec]) -> list[str]:
    return list(TABLE_HEADER) + [markdown_row(spec) for spec in specs]


def groups() -> Sequence[tuple[str, list[ParamSpec]]]:
    """The documented parameter groups, in document order."""
    return (("node", node_specs()), ("road", road_specs()), ("core", core_specs()),
            ("supervisor", supervisor_specs()), ("debug", debug_specs()))


def main() -> int:
    for name, specs in groups():
        print(f"<!-- {name} parameters -->")
        print("\n".join(markdown_table(specs)))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
