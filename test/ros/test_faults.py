"""Fault injection at topic level: both nodes as processes on a private domain (LOCALHOST).

- perception killed (SIGKILL) mid-run: the planner marks its inputs stale, publishes the
  documented fallback with diagnostics ERROR within the stale timeout, and resumes when a
  new perception process starts;
- a burst (aimed at 1 kHz, at least 200 Hz) of odometry and 50-object lists with
  out-of-order and duplicate stamps and wrong frame ids: the planner keeps its rate and its
  memory;
- parameter updates over the parameter services of the running process: every invalid
  update is rejected with a reason, and the node keeps planning with the old values.
"""

from __future__ import annotations

import signal
import statistics
import sys
import time
from typing import Any

import pytest

from msg_adapters import Level, status_level
from support.burst_publisher import DISCOVERY_WAIT_S
from support.paths import SUPPORT_DIR
from support.ros import DISCOVERY_DEADLINE_S, Session, rss_kib

pytestmark = [pytest.mark.ros, pytest.mark.integration]

RATE_HZ = 10.0  # [Hz] planner rate in these tests (vehicle profile)
STALE_TIMEOUT_S = 0.3  # [s]
PLANNER_ARGS = (
    "-p",
    f"planning_rate_hz:={RATE_HZ}",
    "-p",
    "core.search.time_budget_s:=0.05",
    "-p",
    f"stale_timeout_s:={STALE_TIMEOUT_S}",
    "-p",
    "log_decisions:=false",
    "-p",
    "scenario:=open_road",
)
PERCEPTION_ARGS = ("-p", "scenario:=open_road", "-p", "publish_rate_hz:=20.0")
# [s] the first ERROR tick after the kill must come within stale timeout + one period + this
# margin: the margin
# covers the last message's delivery delay and scheduling on a loaded 2-core machine (it is not a
# speed goal).
STALE_MARGIN_S = 1.0
BURST_RATE_HZ = 1000.0  # [Hz] the rate the burst publisher aims at, per topic
# [Hz] the rate it must reach for the run to count as a burst: 20x the planner's rate per topic.
# The publisher is CPU-bound in Python beside the flooded node, so on a shared 2-core machine it
# reaches 330-620 Hz of its 1000 Hz aim.
BURST_MIN_RATE_HZ = 20.0 * RATE_HZ
BURST_DURATION_S = 2.5  # [s]
# objects per list in the burst (a larger message makes a per-message leak obvious)
BURST_OBJECTS = 50
# [-] the decision rate during the burst stays within 20 % of the configured rate
RATE_TOLERANCE = 0.2
# [KiB] allowed VmRSS growth over the burst. The node keeps only the newest message per topic and
# DDS keeps at most
# 5 per reader (keep last 5), so steady state needs no new memory; allocator arenas and DDS pools
# may still grow a
# little. A leak of one decoded 50-object list per message (~2,500 lists of >= 20 KiB as Python
# objects) would be
# >= 50 MB, far above this bound.
RSS_GROWTH_BOUND_KIB = 12 * 1024


def _planned(
    session: Session, at_least: int, since: int = 0, timeout_s: float = DISCOVERY_DEADLINE_S + 20.0
) -> None:
    rec = session.recorder

    def enough() -> bool:
        return (
            sum(1 for _, v in rec.values[since:] if not v["fallback"] and v["level"] == "OK")
            >= at_least
        )

    assert session.wait_for(enough, timeout_s), session.logs()


def test_perception_killed_then_restarted(session: Session) -> None:
    rec = session.recorder
    perception = session.start(
        "fake_perception", "cormcts_ros.ros.fake_perception", *PERCEPTION_ARGS
    )
    planner = session.start("planner_node", "cormcts_ros.ros.planner_node", *PLANNER_ARGS)
    _planned(session, 5)
    assert perception.process is not None
    kill_ns = time.time_ns()
    perception.process.send_signal(signal.SIGKILL)
    perception.process.wait(timeout=10)
    since = len(rec.values)

    def stale_error() -> bool:
        return any(v["level"] == "ERROR" for _, v in rec.values[since:])

    assert session.wait_for(stale_error, 10.0), session.logs()
    after = [v for _, v in rec.values[since:]]
    first_error = next(v for v in after if v["level"] == "ERROR")
    assert first_error["fallback"] and first_error["chosen"] == "KEEP_LANE_DECELERATE"
    assert any("stale" in p for p in first_error["problems"]), first_error["problems"]
    delay_s = (first_error["stamp_ns"] - kill_ns) / 1e9
    assert delay_s <= STALE_TIMEOUT_S + 1.0 / RATE_HZ + STALE_MARGIN_S, delay_s
    # no decision after the kill was planned on data older than the stale timeout
    for v in after:
        if not v["fallback"]:
            assert v["stamp_ns"] - kill_ns <= 1e9 * (STALE_TIMEOUT_S + STALE_MARGIN_S), v
    assert session.wait_for(lambda: rec.maneuvers[-1:] == ["KEEP_LANE_DECELERATE"], 5.0)
    assert session.wait_for(
        lambda: any(
            status_level(d.status[0]) is Level.ERROR and "stale" in d.status[0].message
            for d in rec.diagnostics
        ),
        5.0,
    )
    assert session.wait_for(
        lambda: any(d["cycle"] == first_error["cycle"] for d in rec.debug), 5.0
    )
    debug = next(d for d in rec.debug if d["cycle"] == first_error["cycle"])
    assert debug["rule"] == "fallback" and debug["chosen"] == "KEEP_LANE_DECELERATE"
    # a new perception process: planning resumes by itself
    resumed_from = len(rec.values)
    session.start("fake_perception", "cormcts_ros.ros.fake_perception", *PERCEPTION_ARGS)
    _planned(session, 5, since=resumed_from)
    assert rec.values[-1][1]["objects"] == 1
    assert planner.running(), planner.output()


def _rate_hz(stamps_ns: list[int]) -> float:
    periods = [(b - a) / 1e9 for a, b in zip(stamps_ns, stamps_ns[1:])]
    return 1.0 / statistics.median(periods)


def test_message_burst_keeps_rate_and_memory(session: Session) -> None:
    rec = session.recorder
    planner = session.start("planner_node", "cormcts_ros.ros.planner_node", *PLANNER_ARGS)
    burst = [sys.executable, str(SUPPORT_DIR / "burst_publisher.py")]
    warmup = session.start_argv("warmup", burst + [str(BURST_RATE_HZ), "1.0", str(BURST_OBJECTS)])
    assert session.wait_for(
        lambda: not warmup.running() and len(rec.values) > 5, DISCOVERY_DEADLINE_S + 20
    ), session.logs()
    assert planner.process is not None
    rss_before_kib = rss_kib(planner.process.pid)
    start_ns = time.time_ns()
    since = len(rec.values)
    flood = session.start_argv(
        "burst", burst + [str(BURST_RATE_HZ), str(BURST_DURATION_S), str(BURST_OBJECTS)]
    )
    assert session.wait_for(
        lambda: not flood.running(), BURST_DURATION_S + DISCOVERY_WAIT_S + DISCOVERY_DEADLINE_S
    ), session.logs()
    end_ns = time.time_ns()
    assert flood.process is not None and flood.process.returncode == 0, flood.output()
    # a few more cycles after the burst, so that the RSS reading is not taken mid-burst
    assert session.wait_for(
        lambda: any(v["stamp_ns"] > end_ns + 5e8 for _, v in rec.values[since:]), 10.0
    )
    rss_after_kib = rss_kib(planner.process.pid)
    report = flood.output()
    sent = __import__("json").loads(report.strip().splitlines()[-1])
    print(
        f"burst: {sent['sent']} messages per topic at {sent['rate_hz']:.0f} Hz; planner VmRSS "
        f"{rss_before_kib} -> {rss_after_kib} KiB ({rss_after_kib - rss_before_kib:+d} KiB)"
    )
    assert sent["rate_hz"] >= BURST_MIN_RATE_HZ, sent  # the burst really was a burst
    during = [v for _, v in rec.values[since:] if start_ns <= v["stamp_ns"] <= end_ns]
    window_s = (end_ns - start_ns) / 1e9
    assert len(during) >= (1.0 - RATE_TOLERANCE) * RATE_HZ * window_s - 1, (len(during), window_s)
    assert _rate_hz([v["stamp_ns"] for v in during]) == pytest.approx(RATE_HZ, rel=RATE_TOLERANCE)
    assert {v["level"] for v in during} <= {"OK", "WARN", "ERROR"}
    # the planner still planned on the good messages in the burst (the core's own result may be a
    # fallback when the
    # loaded machine cuts the search at the deadline, so count cycles that reached the planner)
    assert any(v["stop_reason"] != "input_fallback" for v in during), [
        v["problems"] for v in during[-3:]
    ]
    assert any("frame 'odom'" in p for v in during for p in v["problems"]), (
        "wrong frames went unnoticed"
    )
    assert rss_after_kib - rss_before_kib <= RSS_GROWTH_BOUND_KIB
    assert planner.running(), planner.output()


def _set(session: Session, client: Any, parameters: list[Any]) -> list[Any]:
    future = client.set_parameters(parameters)
    assert session.wait_for(future.done, 10.0), "parameter service did not answer"
    return list(future.result().results)


def test_invalid_parameter_updates_over_the_service_keep_the_node_planning(
    session: Session,
) -> None:
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    rec = session.recorder
    session.start("fake_perception", "cormcts_ros.ros.fake_perception", *PERCEPTION_ARGS)
    planner = session.start("planner_node", "cormcts_ros.ros.planner_node", *PLANNER_ARGS)
    _planned(session, 3)
    client = AsyncParameterClient(rec, "cormcts_planner")
    assert client.wait_for_services(timeout_sec=DISCOVERY_DEADLINE_S)
    cases = [
        (Parameter("planning_rate_hz", value=0.0), "planning_rate_hz"),
        (Parameter("core.search.time_budget_s", value=0.5), "less than the planning period"),
        (Parameter("core.profit.weights.safety", value=0.9), "must sum to 1"),
        (Parameter("supervisor.gate.enabled", value=3), "type"),
        (Parameter("supervisor.stuck_time_s", value=-1.0), "out of range"),
        (Parameter("debug.dump_tree", value="yes"), "type"),
        (Parameter("scenario", value="exit"), "read-only"),
    ]
    for parameter, reason in cases:
        result = _set(session, client, [parameter])[0]
        assert not result.successful and reason in result.reason, (parameter.name, result.reason)
    since = len(rec.values)
    _planned(session, 5, since=since)
    after = [v for _, v in rec.values[since:]]
    assert all(v["period_s"] == pytest.approx(1.0 / RATE_HZ) for v in after)
    assert _rate_hz([v["stamp_ns"] for v in after]) == pytest.approx(RATE_HZ, rel=RATE_TOLERANCE)
    # a valid update still works afterwards and takes effect
    assert _set(session, client, [Parameter("debug.dump_tree", value=True)])[0].successful
    assert session.wait_for(lambda: any(d["tree"] for d in rec.debug[-3:]), 10.0)
    assert planner.running(), planner.output()
