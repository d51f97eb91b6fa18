"""search.backend: explicit, lazy, and numba's own NUMBA_DISABLE_JIT honoured."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import pytest

from cormcts_ros.planner import ConfigError, PlannerConfig, SearchConfig, make_planner
from cormcts_ros.planner.backends import kernels_for, numba_unavailable_reason, resolve_backend
from support.paths import SUPPORT_DIR
from support.scenes import nominal_scene

PROBE = """
import json, os, sys
import cormcts_ros.planner as planner
imported = "numba" in sys.modules
from cormcts_ros.planner import PlannerConfig, make_planner, warm_up
from support.scenes import nominal_scene
warm_up()  # as the nodes do at startup: loading the compiled kernels is not the plan's time
p = make_planner("cor_mcts", PlannerConfig())
decision = p.plan(nominal_scene("lane_end"))
print(json.dumps({"numba_at_import": imported, "kernels": p.kernels.name,
                  "compiled_loop": p.uses_compiled_loop, "maneuver": decision.maneuver.name,
                  "values": [v.accumulated_value for v in decision.values]}))
"""


def probe(**env: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", PROBE],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(SUPPORT_DIR.parent), **env},
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_an_unknown_backend_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="search.backend"):
        SearchConfig(backend="cuda")


def test_python_is_always_available_and_never_compiled() -> None:
    assert resolve_backend("python") == "python"
    planner = make_planner(
        "cor_mcts", dataclasses.replace(PlannerConfig(), search=SearchConfig(backend="python"))
    )
    assert planner.kernels.name == "python" and not planner.uses_compiled_loop


@pytest.mark.skipif(bool(numba_unavailable_reason()), reason=numba_unavailable_reason() or "-")
def test_auto_is_numba_when_it_is_installed() -> None:
    assert resolve_backend("auto") == "numba" and kernels_for("auto").name == "numba"


@pytest.mark.skipif(bool(numba_unavailable_reason()), reason=numba_unavailable_reason() or "-")
def test_importing_the_planner_compiles_nothing_and_numba_disable_jit_gives_the_same_plan() -> (
    None
):
    default = probe()
    disabled = probe(NUMBA_DISABLE_JIT="1")
    assert not default["numba_at_import"] and not disabled["numba_at_import"]
    assert default["kernels"] == "numba" and default["compiled_loop"]
    assert disabled["kernels"] == "python" and not disabled["compiled_loop"]
    assert disabled["maneuver"] == default["maneuver"] and disabled["values"] == default["values"]


def test_a_plan_on_the_python_backend_is_a_real_plan() -> None:
    config = dataclasses.replace(PlannerConfig(), search=SearchConfig(backend="python"))
    decision = make_planner("cor_mcts", config).plan(nominal_scene("lane_end"))
    assert decision.nodes == config.search.node_budget and not decision.fallback
