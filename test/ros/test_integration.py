"""planner_node and fake_perception as separate processes over DDS (own domain, LOCALHOST)."""

from __future__ import annotations

import signal
import statistics
from pathlib import Path
from typing import Any

import pytest

from cormcts_ros.planner.profiles import VEHICLE_RATE_HZ, vehicle_config
from msg_adapters import MANEUVER_NAMES
from support.paths import REPO_ROOT as ROOT
from support.ros import DISCOVERY_DEADLINE_S, Session

pytestmark = [pytest.mark.ros, pytest.mark.integration]

LANE_END_DEADLINE_S = 150.0  # [s] the nominal lane_end episode takes about 50 s of real time
RATE_TOLERANCE = 0.2  # [-] measured decision rate within 20 % of the configured one


def _decision_rate_hz(values: list[tuple[float, dict[str, Any]]]) -> float:
    """Decisions per second from the planner's own tick stamps (robust to delivery jitter)."""
    stamps = [v["stamp_ns"] for _, v in values]
    periods = [(b - a) / 1e9 for a, b in zip(stamps, stamps[1:])]
    return 1.0 / statistics.median(periods)


@pytest.mark.slow
def test_lane_end_default_configuration_closed_loop(session: Session) -> None:
    """Both nodes with their defaults (the vehicle profile) on the paper's lane_end scenario:
    not stuck."""
    session.start("fake_perception", "cormcts_ros.ros.fake_perception")
    session.start("planner_node", "cormcts_ros.ros.planner_node", "-p", "scenario:=lane_end")
    rec = session.recorder

    def lane_end_decided() -> bool:
        last = rec.outcomes[-1] if rec.outcomes else {}
        return bool(last.get("lane_ends_passed")) or last.get("status") in ("failure", "timeout")

    assert session.wait_for(lane_end_decided, LANE_END_DEADLINE_S), session.logs()
    outcome = rec.outcomes[-1]
    assert outcome["scenario"] == "lane_end"
    assert outcome["status"] in ("running", "success"), outcome
    passed = outcome["lane_ends_passed"][0]
    assert passed["lane"] == 1 and passed["ego_lane"] == 0, (
        outcome
    )  # left lane ended, ego was in lane 0
    assert "stuck" not in outcome["message"]
    # decisions came at the configured (default: the vehicle profile's) rate, from real inputs
    planned = [(t, v) for t, v in rec.values if not v["fallback"]]
    assert len(planned) >= 10, session.logs()
    assert _decision_rate_hz(rec.values) == pytest.approx(VEHICLE_RATE_HZ, rel=RATE_TOLERANCE)
    assert all(v["period_s"] == pytest.approx(1 / VEHICLE_RATE_HZ) for _, v in rec.values)
    for _, v in planned:
        entries = v["maneuvers"]
        assert [e["maneuver"] for e in entries] == list(MANEUVER_NAMES)
        assert all(
            isinstance(e["accumulated_value"], float) and isinstance(e["visits"], int)
            for e in entries
        )
        assert v["chosen"] in MANEUVER_NAMES and v["nodes"] <= vehicle_config().search.node_budget
    assert set(rec.maneuvers) <= set(MANEUVER_NAMES)


def test_vehicle_profile_rate_values_and_clean_sigterm(session: Session) -> None:
    """10 Hz profile: decisions at the configured rate, labelled values; SIGTERM exits cleanly."""
    session.start(
        "fake_perception",
        "cormcts_ros.ros.fake_perception",
        "-p",
        "publish_rate_hz:=20.0",
        "-p",
        "scenario:=open_road",
    )
    planner = session.start(
        "planner_node",
        "cormcts_ros.ros.planner_node",
        "--params-file",
        str(ROOT / "config" / "planner.yaml"),
        "-p",
        "scenario:=open_road",
        "-p",
        "log_decisions:=false",
    )
    rec = session.recorder

    def enough_planned() -> bool:
        return sum(1 for _, v in rec.values if not v["fallback"]) >= 40

    assert session.wait_for(enough_planned, DISCOVERY_DEADLINE_S + 30.0), session.logs()
    planned = [(t, v) for t, v in rec.values if not v["fallback"]]
    assert _decision_rate_hz(planned) == pytest.approx(10.0, rel=RATE_TOLERANCE)
    last = planned[-1][1]
    assert [e["maneuver"] for e in last["maneuvers"]] == list(MANEUVER_NAMES)
    assert last["objects"] == 1 and last["ego"]["lane"] in (0, 1) and last["level"] == "OK"
    assert rec.maneuvers and rec.maneuvers[-1] in MANEUVER_NAMES
    assert rec.diagnostics, "no /diagnostics received"
    assert planner.stop(signal.SIGTERM) == 0, planner.output()


def test_without_a_road_nothing_is_planned_and_diagnostics_say_why(session: Session) -> None:
    """planner_node with no arguments has no road: no maneuver, ERROR "no road" (never a
    silent test road)."""
    from msg_adapters import Level, status_level

    session.start("fake_perception", "cormcts_ros.ros.fake_perception")
    planner = session.start("planner_node", "cormcts_ros.ros.planner_node")
    rec = session.recorder
    assert session.wait_for(lambda: len(rec.diagnostics) >= 3, DISCOVERY_DEADLINE_S + 20.0), (
        session.logs()
    )
    status = rec.diagnostics[-1].status[0]
    assert status_level(status) is Level.ERROR and status.message.startswith("no road")
    assert any(d["problems"][0].startswith("no road") for d in rec.debug)
    assert not rec.maneuvers and not rec.values  # nothing to act on
    assert planner.running(), planner.output()


def test_startup_error_names_the_key(session: Session, tmp_path: Path) -> None:
    params = tmp_path / "bad.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    strict_parameters: true\n    core.search.node_budgt: 20\n",
        encoding="utf-8",
    )
    planner = session.start(
        "planner_node", "cormcts_ros.ros.planner_node", "--params-file", str(params)
    )
    assert planner.process is not None
    assert planner.process.wait(timeout=60) == 2
    assert "core.search.node_budgt (did you mean core.search.node_budget?): unknown" in (
        planner.output()
    )


def test_tree_reuse_over_dds_keeps_the_tree_while_the_world_follows_it(session: Session) -> None:
    """core.reuse.enabled: the node anchors steps on the odometry's arrival time and keeps
    the tree across cycles while fake perception's world follows the prediction."""
    session.start(
        "fake_perception",
        "cormcts_ros.ros.fake_perception",
        "-p",
        "publish_rate_hz:=20.0",
        "-p",
        "scenario:=open_road",
    )
    session.start(
        "planner_node",
        "cormcts_ros.ros.planner_node",
        "--params-file",
        str(ROOT / "config" / "planner.yaml"),
        "-p",
        "scenario:=open_road",
        "-p",
        "log_decisions:=false",
        "-p",
        "core.reuse.enabled:=true",
    )
    rec = session.recorder

    def kept(v: dict[str, Any]) -> bool:
        return v.get("tree_reuse") in ("continued", "advanced")

    def enough_kept() -> bool:
        return sum(1 for _, v in rec.values if kept(v)) >= 20

    assert session.wait_for(enough_kept, DISCOVERY_DEADLINE_S + 40.0), (
        [v.get("tree_reuse_reason") for _, v in rec.values[-20:]],
        session.logs(),
    )
    continued = [v for _, v in rec.values if v.get("tree_reuse") == "continued"]
    assert (
        continued and max(v["reused_nodes"] for v in continued) > 50
    )  # the tree grew across cycles
    assert all(v["chosen"] in MANEUVER_NAMES for _, v in rec.values)
