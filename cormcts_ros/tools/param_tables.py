"""The parameter tables of docs/ros_interface.md, generated from the declared parameters.

``python -m cormcts_ros.tools.param_tables`` prints one Markdown table per group (node,
interface, input, road, core, supervisor, debug); ``--write docs/ros_interface.md``
replaces the tables under the document's group headings in place.
test/tools/test_param_tables.py checks that the document holds every row exactly as printed
here, so the documentation cannot drift from the code.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Iterable, Sequence

from cormcts_ros.ros.params import (
    ParamSpec,
    core_specs,
    debug_specs,
    input_specs,
    interface_specs,
    node_specs,
    road_specs,
    supervisor_specs,
)

GROUP_HEADINGS = {  # the heading in docs/ros_interface.md under which each group's table sits
    "node": "### Node parameters",
    "interface": "### Stack interface parameters",
    "input": "### Input check parameters",
    "road": "### Road, mission and road frame",
    "core": "### Core parameters",
    "supervisor": "### Supervisor parameters",
    "debug": "### Debug parameters",
}
TABLE_HEADER = (
    "| name | type | default | range / choices | description |",
    "|---|---|---|---|---|",
)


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
    return (
        f"| `{spec.name}` | {spec.kind} | `{_default_text(spec.default)}` | {_range_text(spec)} "
        f"| {description} |"
    )


def markdown_table(specs: Iterable[ParamSpec]) -> list[str]:
    return list(TABLE_HEADER) + [markdown_row(spec) for spec in specs]


def groups() -> Sequence[tuple[str, list[ParamSpec]]]:
    """The documented parameter groups, in document order."""
    return (
        ("node", node_specs()),
        ("interface", interface_specs()),
        ("input", input_specs()),
        ("road", road_specs()),
        ("core", core_specs()),
        ("supervisor", supervisor_specs()),
        ("debug", debug_specs()),
    )


def rewrite_tables(text: str) -> str:
    """``text`` with the first table after each group heading replaced by the generated one."""
    lines = text.split("\n")
    for name, specs in groups():
        heading = next(i for i, line in enumerate(lines) if line.startswith(GROUP_HEADINGS[name]))
        start = next(i for i in range(heading, len(lines)) if lines[i].startswith(TABLE_HEADER[0]))
        end = start
        while end < len(lines) and lines[end].startswith("|"):
            end += 1
        lines[start:end] = markdown_table(specs)
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--write", type=Path, help="rewrite the tables of this Markdown file in place"
    )
    args = parser.parse_args(argv)
    if args.write:
        args.write.write_text(
            rewrite_tables(args.write.read_text(encoding="utf-8")), encoding="utf-8"
        )
        return 0
    for name, specs in groups():
        print(f"<!-- {name} parameters -->")
        print("\n".join(markdown_table(specs)))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
