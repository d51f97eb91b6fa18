"""How the planner meets a vehicle stack, across processes on a private domain: a shared
``/**`` params file with other nodes' keys, QoS overrides (a latched maneuver), atomic
parameter updates, and the managed node driven through the lifecycle_msgs services."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest

from support.ros import DISCOVERY_DEADLINE_S, Session

pytestmark = [pytest.mark.ros, pytest.mark.integration]

FAST = (
    "-p",
    "planning_rate_hz:=10.0",
    "-p",
    "core.search.time_budget_s:=0.05",
    "-p",
    "log_decisions:=false",
    "-p",
    "scenario:=open_road",
)
PERCEPTION = ("-p", "scenario:=open_road", "-p", "publish_rate_hz:=20.0")
SHARED_PARAMS = """\
/**:
  ros__parameters:
    wheel_base: 2.79            # a shared vehicle-info file: other nodes' keys
    vehicle_height: 1.6
    max_steer_angle: 0.7
    qos_overrides./planner/maneuver.publisher.durability: transient_local
    qos_overrides./planner/maneuver.publisher.depth: 1
    planning_rate_hz: 10.0
"""
WAIT_S = DISCOVERY_DEADLINE_S + 30.0


def _latched_listener(session: Session) -> list[str]:
    """A late subscriber that asks for a transient-local maneuver; returns what it receives."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    got: list[str] = []
    qos = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    session.recorder.create_subscription(
        String, "planner/maneuver", lambda m: got.append(m.data), qos
    )
    return got


def _maneuver_durability(session: Session) -> Any:
    infos = session.recorder.get_publishers_info_by_topic("/planner/maneuver")
    return infos[0].qos_profile.durability if infos else None


def test_shared_params_file_and_a_qos_override(session: Session, tmp_path: Path) -> None:
    from rclpy.qos import DurabilityPolicy

    params = tmp_path / "stack.yaml"
    params.write_text(SHARED_PARAMS, encoding="utf-8")
    session.start("fake_perception", "cormcts_ros.ros.fake_perception", *PERCEPTION)
    planner = session.start(
        "planner_node", "cormcts_ros.ros.planner_node", "--params-file", str(params), *FAST
    )
    rec = session.recorder
    assert session.wait_for(lambda: sum(not v["fallback"] for _, v in rec.values) >= 5, WAIT_S), (
        session.logs()
    )
    log = planner.output()
    assert "ignoring 3 parameter(s) this node does not declare" in log
    assert "max_steer_angle" in log and "wheel_base" in log
    assert _maneuver_durability(session) == DurabilityPolicy.TRANSIENT_LOCAL
    got = _latched_listener(session)  # a late, latched subscriber matches and is served
    assert session.wait_for(lambda: bool(got), 10.0)
    assert planner.running(), planner.output()


def test_maneuver_is_volatile_unless_asked(session: Session) -> None:
    from rclpy.qos import DurabilityPolicy

    first = session.start("planner_node", "cormcts_ros.ros.planner_node", *FAST)
    assert session.wait_for(lambda: _maneuver_durability(session) is not None, WAIT_S)
    assert _maneuver_durability(session) == DurabilityPolicy.VOLATILE
    assert first.stop() == 0
    assert session.wait_for(lambda: _maneuver_durability(session) is None, WAIT_S)
    session.start(
        "planner_node",
        "cormcts_ros.ros.planner_node",
        *FAST,
        "-p",
        "maneuver_transient_local:=true",
    )
    assert session.wait_for(
        lambda: _maneuver_durability(session) == DurabilityPolicy.TRANSIENT_LOCAL, WAIT_S
    )


def test_atomic_parameter_update_is_all_or_nothing(session: Session) -> None:
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.parameter import Parameter

    session.start("planner_node", "cormcts_ros.ros.planner_node", *FAST)
    client = session.recorder.create_client(
        SetParametersAtomically, "/cormcts_planner/set_parameters_atomically"
    )
    assert client.wait_for_service(timeout_sec=WAIT_S)

    def call(*parameters: Parameter) -> Any:
        future = client.call_async(
            SetParametersAtomically.Request(parameters=[p.to_parameter_msg() for p in parameters])
        )
        assert session.wait_for(future.done, 10.0)
        return future.result().result

    rejected = call(
        Parameter("core.search.node_budget", value=30),
        Parameter("planning_rate_hz", value=0.0),  # invalid: the whole update is rejected
    )
    assert not rejected.successful and "planning_rate_hz" in rejected.reason
    rec = session.recorder
    since = len(rec.values)
    assert session.wait_for(lambda: len(rec.values) >= since + 3, WAIT_S)
    assert all(v["period_s"] == pytest.approx(0.1) for _, v in rec.values[since:])
    accepted = call(
        Parameter("planning_rate_hz", value=5.0), Parameter("core.search.node_budget", value=30)
    )
    assert accepted.successful, accepted.reason
    since = len(rec.values)
    assert session.wait_for(
        lambda: any(v["period_s"] == pytest.approx(0.2) for _, v in rec.values[since:]), WAIT_S
    )


def test_lifecycle_transitions_over_the_services(session: Session) -> None:
    from lifecycle_msgs.msg import State, Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    rec = session.recorder
    session.start("fake_perception", "cormcts_ros.ros.fake_perception", *PERCEPTION)
    node = session.start("planner_lifecycle_node", "cormcts_ros.ros.planner_lifecycle_node", *FAST)
    change = rec.create_client(ChangeState, "/cormcts_planner/change_state")
    get = rec.create_client(GetState, "/cormcts_planner/get_state")
    assert change.wait_for_service(timeout_sec=WAIT_S) and get.wait_for_service(timeout_sec=10)

    def state() -> int:
        future = get.call_async(GetState.Request())
        assert session.wait_for(future.done, 10.0)
        return future.result().current_state.id

    def transition(transition_id: int) -> bool:
        request = ChangeState.Request()
        request.transition.id = transition_id
        future = change.call_async(request)
        assert session.wait_for(future.done, 60.0), node.output()
        return future.result().success

    def quiet_for(seconds: float, deadline_s: float = 10.0) -> bool:
        """A window of ``seconds`` without any new decision comes within ``deadline_s``."""
        start = time.monotonic()
        seen, since = len(rec.values), time.monotonic()

        def settled() -> bool:
            nonlocal seen, since
            if len(rec.values) != seen:
                seen, since = len(rec.values), time.monotonic()
            return time.monotonic() - since >= seconds

        return session.wait_for(settled, deadline_s) and time.monotonic() - start >= seconds

    assert state() == State.PRIMARY_STATE_UNCONFIGURED
    assert quiet_for(1.0)
    assert transition(Transition.TRANSITION_CONFIGURE)
    assert state() == State.PRIMARY_STATE_INACTIVE
    assert quiet_for(1.0)  # configured, not active: nothing published
    assert transition(Transition.TRANSITION_ACTIVATE)
    assert state() == State.PRIMARY_STATE_ACTIVE
    assert session.wait_for(lambda: sum(not v["fallback"] for _, v in rec.values) >= 3, WAIT_S)
    assert transition(Transition.TRANSITION_DEACTIVATE)
    assert state() == State.PRIMARY_STATE_INACTIVE
    assert quiet_for(1.0)
    assert transition(Transition.TRANSITION_CLEANUP)
    assert state() == State.PRIMARY_STATE_UNCONFIGURED
    assert transition(Transition.TRANSITION_CONFIGURE)  # and again: configure twice works
    assert transition(Transition.TRANSITION_ACTIVATE)
    since = len(rec.values)
    assert session.wait_for(lambda: len(rec.values) >= since + 3, WAIT_S)
    assert transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert state() == State.PRIMARY_STATE_FINALIZED
    assert node.running(), node.output()  # finalized, not crashed


def test_lifecycle_configure_fails_cleanly_on_bad_parameters(session: Session) -> None:
    from lifecycle_msgs.msg import State, Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    rec = session.recorder
    node = session.start(
        "planner_lifecycle_node",
        "cormcts_ros.ros.planner_lifecycle_node",
        *FAST,
        "-p",
        "core.search.time_budget_s:=0.5",  # longer than the 0.1 s period: invalid
    )
    change = rec.create_client(ChangeState, "/cormcts_planner/change_state")
    get = rec.create_client(GetState, "/cormcts_planner/get_state")
    assert change.wait_for_service(timeout_sec=WAIT_S)
    request = ChangeState.Request()
    request.transition.id = Transition.TRANSITION_CONFIGURE
    future = change.call_async(request)
    assert session.wait_for(future.done, 60.0)
    assert not future.result().success
    future = get.call_async(GetState.Request())
    assert session.wait_for(future.done, 10.0)
    assert future.result().current_state.id == State.PRIMARY_STATE_UNCONFIGURED
    assert session.wait_for(lambda: "less than the planning period" in node.output(), 10.0)
    assert node.running()
