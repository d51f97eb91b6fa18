"""Part B: the real planner_node process drives a SUMO vehicle through sumo_bridge over DDS.

Both nodes run as their own processes on this test's ROS domain with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. The ego starts in the LEFT lane of a short exit
scenario, so the exit can only be taken if the planner's CHANGE_LANE_RIGHT travels over
DDS and is applied in SUMO; left alone, the ego would stay in lane 1 and miss the exit.
The planner runs COR-MP (planner_name parameter) so that this test checks the plumbing,
not the tuning of the tree search (which the SUMO sweep reports).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterator

import pytest

from support.sumo import require_sumo

require_sumo()
pytest.importorskip("rclpy", reason="ROS 2 (rclpy) is not installed")

from cormcts_ros.worlds.sumo.networks import NetworkParams, build_network  # noqa: E402
from cormcts_ros.worlds.sumo.planner_params import write_params_file  # noqa: E402
from support.ros import DISCOVERY_DEADLINE_S, Session, spin_until  # noqa: E402

pytestmark = [pytest.mark.sumo, pytest.mark.ros, pytest.mark.integration]

FEATURE_S_M = 60.0  # [m] diverge window 60-120 m (split ~116 m): about 20 s of simulated time
REAL_TIME_FACTOR = 2.0  # [-] SUMO runs twice as fast as the wall clock
EPISODE_DEADLINE_S = (
    DISCOVERY_DEADLINE_S + 60.0
)  # [s] wall clock, generous for a loaded 2-core machine
PLANNER_OVERRIDES = {
    "planner_name": "cor_mp",
    "planning_rate_hz": 2.0,
    "core.search.time_budget_s": 0.3,
    "stale_timeout_s": 1.0,
    "log_decisions": False,
}


class SumoSession(Session):
    """The shared node session, plus the bridge's outcome topic on the recorder."""

    def __init__(self, domain_id: int, tmp_path: Path) -> None:
        from std_msgs.msg import String

        from cormcts_ros.ros import topics
        from cormcts_ros.ros.sumo_bridge import OUTCOME_TOPIC

        super().__init__(domain_id, tmp_path)
        self.bridge_outcomes: list[dict[str, Any]] = []
        self.recorder.create_subscription(
            String,
            OUTCOME_TOPIC,
            lambda m: self.bridge_outcomes.append(json.loads(m.data)),
            topics.OUTCOME_QOS,
        )


@pytest.fixture
def session(ros_domain: int, tmp_path: Path, sumo_cache: Path) -> Iterator[SumoSession]:
    s = SumoSession(ros_domain, tmp_path)
    s.env["CORMCTS_SUMO_CACHE"] = str(sumo_cache)
    try:
        yield s
    finally:
        s.close()


def _start_bridge(session: SumoSession, scenario: str) -> Any:
    """sumo_bridge on ``scenario`` with the ego in the LEFT lane (it must change right)."""
    return session.start(
        "sumo_bridge",
        "cormcts_ros.ros.sumo_bridge",
        "-p",
        f"scenario:={scenario}",
        "-p",
        "ego_lane:=1",
        "-p",
        f"feature_s_m:={FEATURE_S_M}",
        "-p",
        f"real_time_factor:={REAL_TIME_FACTOR}",
    )


def _finished(session: SumoSession) -> dict[str, Any]:
    """Wait for the bridge's judged result; returns it."""

    def finished() -> bool:
        return (
            bool(session.bridge_outcomes)
            and session.bridge_outcomes[-1].get("status") == "finished"
        )

    assert spin_until(session.executor, finished, EPISODE_DEADLINE_S), session.logs()
    return session.bridge_outcomes[-1]


def test_planner_node_takes_the_exit_in_sumo_over_dds(
    session: SumoSession, tmp_path: Path
) -> None:
    network = build_network(NetworkParams("exit", FEATURE_S_M))
    params = write_params_file(tmp_path / "planner_exit.yaml", network, PLANNER_OVERRIDES)
    bridge = _start_bridge(session, "exit")
    planner = session.start(
        "planner_node", "cormcts_ros.ros.planner_node", "--params-file", str(params)
    )
    result = _finished(session)
    assert result["outcome"] == "exit_taken" and result["final_edge"] == "ramp", (
        result,
        session.logs(),
    )
    assert result["lane_changes"] >= 1, "the ego started in lane 1: it must have changed right"
    assert result["maneuvers_applied"] >= 5 and "CHANGE_LANE_RIGHT" in session.recorder.maneuvers
    assert result["ego_collisions"] == 0
    assert bridge.running() and planner.running(), session.logs()
    assert planner.stop() == 0 and bridge.stop() == 0, session.logs()


def test_planner_on_the_road_topic_takes_a_curved_exit_with_no_scenario_parameters(
    session: SumoSession,
) -> None:
    """sumo_bridge publishes the curved network's road on road/lanes; planner_node gets no
    road parameters at all (road.source topic) and still takes the exit."""
    _start_bridge(session, "exit_curved")
    overrides = [a for k, v in PLANNER_OVERRIDES.items() for a in ("-p", f"{k}:={_ros(v)}")]
    planner = session.start(
        "planner_node", "cormcts_ros.ros.planner_node", "-p", "road.source:=topic", *overrides
    )
    result = _finished(session)
    assert result["outcome"] == "exit_taken" and result["ego_collisions"] == 0, (
        result,
        session.logs(),
    )
    assert "CHANGE_LANE_RIGHT" in session.recorder.maneuvers
    planned = [v for _, v in session.recorder.values if not v["fallback"]]
    assert planned and {v["mission"] for v in planned} == {"take_exit"}
    assert "road from topic road/lanes" in planner.output()


def _ros(value: Any) -> str:
    """A parameter value as ``-p name:=value`` text."""
    return str(value).lower() if isinstance(value, bool) else str(value)
