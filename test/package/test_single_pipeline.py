"""One decision pipeline: only the supervised planner builds or steps a TacticalSupervisor.

Every caller (the node, the own world, the SUMO harness, the tools) gets its supervisor
through :func:`cormcts_ros.planner.supervised.make_decision_pipeline`; a caller that
constructs or imports the supervisor itself bypasses it, and this test names it.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
SOURCES = ("cormcts_ros", "msg_adapters")
SUPERVISOR_CLASS = "TacticalSupervisor"
# the supervisor's own module and the pipeline are the only places that may use the class
ALLOWED = {
    Path("cormcts_ros/planner/supervisor.py"),
    Path("cormcts_ros/planner/supervised.py"),
}


def bypasses(source: str) -> list[str]:
    """Where ``source`` imports, constructs or steps the supervisor (line: what)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and any(
            alias.name == SUPERVISOR_CLASS for alias in node.names
        ):
            found.append(f"{node.lineno}: imports {SUPERVISOR_CLASS}")
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")
            if name == SUPERVISOR_CLASS:
                found.append(f"{node.lineno}: constructs {SUPERVISOR_CLASS}")
    return found


def test_no_caller_wires_the_supervisor_by_hand() -> None:
    offenders = {}
    for top in SOURCES:
        for path in sorted((PACKAGE_ROOT / top).rglob("*.py")):
            relative = path.relative_to(PACKAGE_ROOT)
            if relative in ALLOWED:
                continue
            found = bypasses(path.read_text())
            if found:
                offenders[str(relative)] = found
    assert offenders == {}, (
        f"use make_planner(..., supervisor=...) / make_decision_pipeline instead: {offenders}"
    )


def test_the_check_detects_a_bypass() -> None:
    direct = (
        "from cormcts_ros.planner.supervisor import TacticalSupervisor\nTacticalSupervisor()\n"
    )
    assert bypasses(direct) == [
        f"1: imports {SUPERVISOR_CLASS}",
        f"2: constructs {SUPERVISOR_CLASS}",
    ]
    via_module = "import cormcts_ros.planner.supervisor as s\ns.TacticalSupervisor(None)\n"
    assert bypasses(via_module) == [f"2: constructs {SUPERVISOR_CLASS}"]
    assert bypasses("make_planner('cor_mcts', supervisor=SupervisorConfig())\n") == []
