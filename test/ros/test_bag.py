"""Bag record / replay (rosbags): a demo run recorded, then replayed into a fresh planner_node.

The replay is lockstep (see cormcts_ros/tools/bags.py): each recorded decision names the
input stamps it planned on, and the replay feeds exactly those inputs to the new node
and waits for its decision on them, so timer phase does not matter and, with the same
seed and parameters, the decisions must agree in sequence. Allowed: a mismatch at the
first or last compared decision only (start-up / shutdown edge); a search cut at its
deadline (recorded or replayed, on a loaded machine) is not compared.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from support.paths import REPO_ROOT
from support.ros import DISCOVERY_DEADLINE_S, Session

pytest.importorskip("rosbags")
pytestmark = [pytest.mark.ros, pytest.mark.integration]

PLANNER_ARGS = (  # the paper profile, node-bound (not deadline-bound): replay is deterministic
    "--params-file",
    str(REPO_ROOT / "config" / "planner_paper.yaml"),
    "-p",
    "scenario:=lane_end",
    "-p",
    "planning_rate_hz:=5.0",
    "-p",
    "core.search.time_budget_s:=0.15",
    "-p",
    "log_decisions:=false",
    "-p",
    "core.search.seed:=7",
)
RECORD_S = 12.0  # [s] of recording (about 50 decisions at 5 Hz after discovery)
MIN_RECORDED = 20  # recorded planned decisions needed for a meaningful comparison


def _tool(*args: str) -> list[str]:
    return [sys.executable, "-m", "cormcts_ros.tools.bags", *args]


def test_record_demo_then_replay_reproduces_decisions(session: Session, tmp_path: Path) -> None:
    bag = tmp_path / "demo_bag"
    recorder = session.start_argv(
        "record", _tool("record", "--out", str(bag), "--duration", str(RECORD_S))
    )
    perception = session.start("fake_perception", "cormcts_ros.ros.fake_perception")
    planner = session.start("planner_node", "cormcts_ros.ros.planner_node", *PLANNER_ARGS)
    assert session.wait_for(
        lambda: not recorder.running(), RECORD_S + DISCOVERY_DEADLINE_S + 20
    ), session.logs()
    assert recorder.process is not None and recorder.process.returncode == 0, recorder.output()
    counts = json.loads(recorder.output().strip().splitlines()[-1])["messages"]
    assert min(counts.values()) > 0, counts
    planner.stop()
    perception.stop()

    from cormcts_ros.tools.bags import read_bag, replayable

    run = read_bag(bag)
    wanted = replayable(run)
    assert len(wanted) >= MIN_RECORDED, (len(wanted), counts)
    fresh = session.start(
        "planner_node", "cormcts_ros.ros.planner_node", *PLANNER_ARGS, "-p", "use_sim_time:=true"
    )
    replayer = session.start_argv("replay", _tool("replay", "--bag", str(bag), "--json"))
    assert session.wait_for(
        lambda: not replayer.running(), 3 * RECORD_S + DISCOVERY_DEADLINE_S + 30
    ), session.logs()
    assert replayer.process is not None and replayer.process.returncode == 0, replayer.output()
    report = json.loads(replayer.output().strip().splitlines()[-1])
    print(f"replay: {report}")
    assert report["recorded"] == len(wanted)
    cut = report["deadline_cut"]  # searches cut at a deadline depend on load: not compared
    assert cut <= report["recorded"] // 2, report  # node-bound: a deadline cut is the exception
    # every other decision reproduced (one edge allowed)
    assert report["compared"] >= report["recorded"] - cut - 1, report
    edges = {0, report["recorded"] - 1}
    assert all(m["index"] in edges for m in report["mismatches"]), report
    assert report["agreement"] >= 1.0 - 2.0 / report["compared"], report
    assert 0.0 <= report["supervised_agreement"] <= 1.0, (
        report
    )  # reported beside (docs/ros_interface.md)
    assert fresh.running(), fresh.output()
