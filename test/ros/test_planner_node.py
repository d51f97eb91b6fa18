"""The planner node in process, on a private rclpy Context: parameters, fallback, diagnostics."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from cormcts_ros.planner import Agent, EgoState, MissionKind
from cormcts_ros.ros.params import ParamsError
from msg_adapters import Level, status_level, status_values
from support.paths import REPO_ROOT as ROOT
from support.planner_harness import FAST, Harness, make_planner_node

pytestmark = pytest.mark.ros


def _write(tmp_path: Path, params: dict[str, Any]) -> str:
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}), encoding="utf-8")
    return str(path)


# --- parameters -------------------------------------------------------------------------


def test_params_file_and_overrides(tmp_path: Path) -> None:
    import rclpy

    path = _write(
        tmp_path,
        {
            "planning_rate_hz": 5.0,
            "core.search.node_budget": 30,
            "scenario": "exit",
            "core.profit.loss_aversion": 3.0,
            "core.search.time_budget_s": 0.1,
        },
    )
    context = rclpy.Context()
    rclpy.init(
        context=context, args=["--ros-args", "--params-file", path, "-p", "planning_rate_hz:=8.0"]
    )
    try:
        node = make_planner_node(context)
        assert (
            node.get_parameter("planning_rate_hz").value == 8.0
        )  # the override wins over the file
        assert node.settings.planning_rate_hz == 8.0
        assert node.settings.core.search.node_budget == 30
        assert node.settings.core.profit.loss_aversion == 3.0
        assert node.road_settings.mission.kind is MissionKind.TAKE_EXIT
        assert node.road_settings.source.startswith("scenario exit")
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_road_and_mission_from_parameters(tmp_path: Path) -> None:
    import rclpy

    path = _write(
        tmp_path,
        {
            "scenario": "",
            "road.lane_widths_m": [3.5, 3.5, 3.25],
            "road.lane_speed_limits_mps": [25.0, 30.0, 30.0],
            "road.lane_start_s_m": [-math.inf, -math.inf, -math.inf],
            "road.lane_end_s_m": [math.inf, math.inf, 400.0],
            "road.exit_from_lanes": [0],
            "road.exit_diverge_start_s_m": [300.0],
            "road.exit_diverge_end_s_m": [350.0],
            "road.exit_names": ["north"],
            "mission.kind": "take_exit",
            "road_frame.frame_id": "odom",
            "road_frame.heading_rad": 1.0,
        },
    )
    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "--params-file", path])
    try:
        node = make_planner_node(context)
        road = node.road_settings.road
        assert (
            road.lane_count == 3
            and road.lane_end_s_m(2) == 400.0
            and road.speed_limit_mps(0) == 25.0
        )
        assert road.exits[0].name == "north" and node.road_settings.mission.open_s_m == 300.0
        assert (
            node.road_settings.frame.frame_id == "odom"
            and node.road_settings.frame.heading_rad == 1.0
        )
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("name", ["planner.yaml", "planner_paper.yaml"])
def test_shipped_params_files_load(name: str) -> None:
    """The shipped files load; planner.yaml holds exactly the node's built-in defaults."""
    import rclpy

    path = ROOT / "config" / name
    given = yaml.safe_load(path.read_text(encoding="utf-8"))["/**"]["ros__parameters"]
    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "--params-file", str(path)])
    try:
        node = make_planner_node(context)
        for key, value in given.items():
            assert node.get_parameter(key).value == value, key
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    if name == "planner.yaml":
        from cormcts_ros.ros.params import planner_specs

        defaults = {s.name: s.default for s in planner_specs()}
        assert {k: defaults[k] for k in given} == given
        assert (
            given["planner_name"],
            given["core.search.node_budget"],
            given["core.search.time_budget_s"],
            given["planning_rate_hz"],
        ) == ("cor_mcts", 3000, 0.05, 10.0)  # the vehicle profile is the product


@pytest.mark.parametrize(
    "params, key",
    [
        (
            {"core.search.node_budgt": 40, "strict_parameters": True},
            "core.search.node_budgt (did you mean core.search.node_budget?)",
        ),  # unknown key, strict
        ({"planning_rate_hz": "fast"}, "planning_rate_hz"),  # wrong type
        ({"planning_rate_hz": 5}, "planning_rate_hz"),  # integer for a double
        ({"core.search.node_budget": 1}, "core.search.node_budget"),  # out of range
        (
            {"core.search.time_budget_s": 0.9, "planning_rate_hz": 2.0},
            "core.search.time_budget_s",
        ),  # >= period
        (
            {"core.profit.weights.safety": 0.9},
            "core.profit.weights",
        ),  # core validation: weights sum to 1
        ({"scenario": "no_such_scenario"}, "scenario"),
        (
            {"scenario": "lane_end", "road.lane_end_s_m": [0.0, 10.0]},
            "road.lane_end_s_m",
        ),  # road given together with a scenario
        ({"road.source": "lanelet"}, "road.source"),  # not a road source
        (
            {
                "scenario": "",
                "road.lane_widths_m": [3.5],
                "road.lane_speed_limits_mps": [10.0, 10.0],
            },
            "road.lane_speed_limits_mps",
        ),
        ({"planner_name": "alpha_zero"}, "planner_name"),
        (
            {"supervisor.hysterisis": 0.1, "strict_parameters": True},
            "supervisor.hysterisis",
        ),  # unknown supervisor key, strict
        ({"supervisor.enabled": 1}, "supervisor.enabled"),  # integer for a bool
        (
            {"supervisor.hysteresis": "slow"},
            "supervisor.hysteresis",
        ),  # wrong type
        (
            {"core.gap.follower_decel_mps2": 0.0},
            "core.gap.follower_decel_mps2",
        ),  # core validation: braking must be > 0
        ({"debug.tree_max_depth": 1000}, "debug.tree_max_depth"),  # out of range
    ],
)
def test_bad_params_file_is_a_clear_startup_error(
    tmp_path: Path, params: dict[str, Any], key: str
) -> None:
    import rclpy

    path = _write(tmp_path, params)
    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "--params-file", path])
    try:
        with pytest.raises(ParamsError) as info:
            make_planner_node(context)
        assert str(info.value).startswith(key), str(info.value)
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros_args(FAST)
def test_invalid_updates_rejected_with_reason_and_old_values_kept(ros_context: Any) -> None:
    from rclpy.parameter import Parameter

    node = make_planner_node(ros_context)
    try:
        before = node.settings
        cases = [
            (Parameter("core.search.time_budget_s", value=0.2), "less than the planning period"),
            (Parameter("planning_rate_hz", value=0.0), "planning_rate_hz"),
            (Parameter("planner_name", value="bogus"), "planner_name: must be one of"),
            (Parameter("core.profit.weights.safety", value=0.9), "must sum to 1"),
            (Parameter("core.search.node_budget", value=1), "out of range"),
            (Parameter("fallback_maneuver", value="CHANGE_LANE_LEFT"), "fallback_maneuver"),
            (Parameter("scenario", value="exit"), "read-only"),
            (Parameter("planning_rate_hz", value="fast"), "type"),
            (Parameter("core.gap.follower_decel_mps2", value=0.0), "must be a finite number > 0"),
            (Parameter("supervisor.hysteresis", value=-0.5), "out of range"),
            (Parameter("supervisor.commit_lane_changes", value="yes"), "type"),
            (Parameter("debug.tree_max_depth", value=-1), "out of range"),
        ]
        for parameter, reason in cases:
            result = node.set_parameters([parameter])[0]
            assert not result.successful, parameter.name
            assert reason in result.reason, (parameter.name, result.reason)
        assert node.settings == before
        assert node.get_parameter("core.search.time_budget_s").value == 0.05
        # a valid supervisor update is applied (and builds a new supervisor with the new rules)
        old_supervisor = node._planner.supervisor
        assert node.set_parameters([Parameter("supervisor.lane_change_hold_s", value=1.5)])[
            0
        ].successful
        assert (
            node.settings.supervisor.lane_change_hold_s == 1.5
            and node._planner.supervisor is not old_supervisor
        )
        assert node._planner.supervisor.config.lane_change_hold_s == 1.5
        # an update that leaves the rules alone keeps the supervisor (and its lane change)
        kept = node._planner.supervisor
        assert node.set_parameters([Parameter("debug.dump_tree", value=True)])[0].successful
        assert node._planner.supervisor is kept
        # a valid update is applied: a new planner config and a new timer period
        result = node.set_parameters(
            [
                Parameter("planning_rate_hz", value=4.0),
                Parameter("core.search.node_budget", value=20),
            ]
        )
        assert all(r.successful for r in result)
        assert (
            node.settings.planning_rate_hz == 4.0 and node.settings.core.search.node_budget == 20
        )
        assert node._timer.timer_period_ns == 250_000_000
        # an atomic update that is only valid as a whole is accepted
        result = node.set_parameters_atomically(
            [
                Parameter("planning_rate_hz", value=0.5),
                Parameter("core.search.time_budget_s", value=1.0),
            ]
        )
        assert result.successful, result.reason
    finally:
        node.destroy_node()


# --- planning, fallback and diagnostics ----------------------------------------------------


@pytest.mark.ros_args(FAST)
def test_plans_with_good_inputs(harness: Harness) -> None:
    values = harness.wait_level(Level.OK, count=3)
    assert all(not v["fallback"] and v["nodes"] > 1 for v in values)
    assert [e["maneuver"] for e in values[-1]["maneuvers"]][0] == "CHANGE_LANE_LEFT"
    assert harness.recorder.maneuvers[-1] in {e["maneuver"] for e in values[-1]["maneuvers"]}
    status = harness.last_status()
    assert status_level(status) is Level.OK
    diag = status_values(status)
    for key in ("planning_time_ms", "nodes", "depth", "ego_age_s", "objects_age_s", "latency_ms"):
        assert key in diag
    assert float(diag["ego_age_s"]) < 0.3 and int(diag["objects"]) == 1


@pytest.mark.ros_args(FAST)
def test_missing_inputs_warn_and_fall_back(harness: Harness) -> None:
    harness.feeding = False
    values = harness.wait_level(Level.WARN, count=2)
    assert values[-1]["fallback"] and values[-1]["chosen"] == "KEEP_LANE_DECELERATE"
    assert any("not received yet" in p for p in values[-1]["problems"])
    assert harness.recorder.maneuvers[-1] == "KEEP_LANE_DECELERATE"
    assert status_level(harness.last_status()) is Level.WARN


@pytest.mark.ros_args(FAST)
def test_stale_inputs_fall_back_with_error_then_resume(harness: Harness) -> None:
    harness.wait_level(Level.OK)
    harness.feeding = False  # perception goes silent: inputs become stale after 0.3 s
    values = harness.wait_level(Level.ERROR)
    assert values[-1]["fallback"] and values[-1]["chosen"] == "KEEP_LANE_DECELERATE"
    assert any("stale" in p for p in values[-1]["problems"])
    status = harness.last_status()
    assert status_level(status) is Level.ERROR and "stale" in status.message
    assert harness.recorder.maneuvers[-1] == "KEEP_LANE_DECELERATE"
    harness.feeding = True  # and comes back: planning resumes by itself
    values = harness.wait_level(Level.OK)
    assert not values[-1]["fallback"] and values[-1]["nodes"] > 1


@pytest.mark.ros_args(FAST)
@pytest.mark.parametrize(
    "spoil, reason",
    [
        (lambda m: setattr(m.pose.pose.position, "x", math.nan), "non-finite"),
        (lambda m: setattr(m.twist.twist.linear, "x", math.inf), "non-finite"),
        (lambda m: setattr(m.header, "frame_id", "odom"), "frame 'odom'"),
    ],
)
def test_invalid_ego_falls_back_with_error_then_resumes(
    harness: Harness, spoil: Any, reason: str
) -> None:
    harness.wait_level(Level.OK)
    harness.corrupt = spoil
    values = harness.wait_level(Level.ERROR)
    assert values[-1]["fallback"] and any(reason in p for p in values[-1]["problems"])
    assert reason in harness.last_status().message
    harness.corrupt = None
    assert not harness.wait_level(Level.OK)[-1]["fallback"]


@pytest.mark.ros_args(FAST + ["-p", "fallback_maneuver:=STOP"])
def test_unusable_objects_fall_back_to_the_configured_maneuver(harness: Harness) -> None:
    harness.wait_level(Level.OK)
    harness.agents = [Agent(3, 30.0, 0.0, 5.0), Agent(4, 60.0, 0.0, 5.0)]

    def all_in_odom(msg: Any) -> None:
        for marker in msg.markers:
            marker.header.frame_id = "odom"

    harness.corrupt_objects = all_in_odom  # every object in the wrong frame: list unusable
    values = harness.wait_level(Level.ERROR)
    assert values[-1]["chosen"] == "STOP" and any(
        "unusable, 2 of 2 objects dropped (wrong_frame: 2)" in p and "frame 'odom'" in p
        for p in values[-1]["problems"]
    )
    harness.ego = EgoState(0.0, 0.0, 0.0)  # standing: the fallback holds instead of braking
    assert harness.wait_for(
        lambda: harness.recorder.values[-1][1]["chosen"] == "KEEP_LANE_SAME_SPEED"
    )


# --- supervisor and planner/debug ---------------------------------------------------------


@pytest.mark.ros_args(FAST + ["-p", "debug.dump_tree:=true", "-p", "debug.tree_max_depth:=1"])
def test_debug_topic_explains_the_supervised_choice(harness: Harness) -> None:
    harness.wait_level(Level.OK, count=3)
    assert harness.wait_for(
        lambda: any(not d["fallback"] and d["level"] == "OK" for d in harness.recorder.debug)
    )
    debug = [d for d in harness.recorder.debug if not d["fallback"] and d["level"] == "OK"][-1]
    assert debug["schema"] == "cormcts_ros/debug/1"
    assert debug["rule"] in (
        "planner",
        "commit",
        "abort",
        "gate",
        "hold",
        "hysteresis",
        "recovery",
    )
    assert debug["decided_by"] and isinstance(debug["rule_reason"], str)
    assert debug["planner_maneuver"] in {e["maneuver"] for e in debug["maneuvers"]}
    assert (
        sum(e["visits"] for e in debug["maneuvers"]) > 0
        and debug["nodes"] > 1
        and debug["depth"] >= 1
    )
    assert debug["stop_reason"] and isinstance(debug["stuck"], bool)
    tree = debug["tree"]  # tree dump limited to one level below the root
    assert tree["maneuver"] == "ROOT" and tree["m"] > 0 and tree["children"]
    assert all("children" not in child for child in tree["children"])
    # the published maneuver is the supervised one, and the values message says so too
    values = [v for _, v in harness.recorder.values if v["cycle"] == debug["cycle"]][0]
    assert (
        values["chosen"] == debug["chosen"]
        and values["planner_maneuver"] == debug["planner_maneuver"]
    )
    assert debug["chosen"] in harness.recorder.maneuvers
    diag = status_values(harness.last_status())
    for key in (
        "supervisor_rule",
        "supervisor_reason",
        "planner_maneuver",
        "stuck",
        "lane_change_active",
    ):
        assert key in diag, key


@pytest.mark.ros_args(FAST + ["-p", "supervisor.enabled:=false"])
def test_supervisor_disabled_publishes_the_planners_choice(harness: Harness) -> None:
    harness.wait_level(Level.OK, count=3)
    assert harness.wait_for(
        lambda: len([d for d in harness.recorder.debug if not d["fallback"]]) >= 3
    )
    planned = [d for d in harness.recorder.debug if not d["fallback"]]
    assert all(d["rule"] == "disabled" and d["chosen"] == d["planner_maneuver"] for d in planned)
    assert planned[-1]["tree"] is None  # debug.dump_tree defaults to false


@pytest.mark.ros_args(FAST)
def test_a_raising_supervisor_publishes_the_input_fallback(harness: Harness) -> None:
    harness.wait_level(Level.OK, count=3)

    def broken(*args: Any) -> None:
        raise ZeroDivisionError("a supervisor bug")

    harness.planner._planner.supervisor.step = broken  # the node's pipeline's supervisor
    assert harness.wait_for(
        lambda: any(d["rule"] == "supervisor_error" for d in harness.recorder.debug)
    )
    debug = [d for d in harness.recorder.debug if d["rule"] == "supervisor_error"][-1]
    assert debug["level"] == "ERROR" and debug["chosen"] == "KEEP_LANE_DECELERATE"
    assert "supervisor raised ZeroDivisionError: a supervisor bug" in debug["rule_reason"]


@pytest.mark.ros_args(FAST + ["-p", "scenario:=open_road", "-p", "core.gap.in_search:=false"])
def test_gate_blocks_a_lane_change_into_an_occupied_gap(harness: Harness) -> None:
    """A slow leader invites an overtake; a faster car close behind in the left lane makes it
    unsafe (the gap model). A search without the gap rule (the paper's) proposes the change:
    the gate refuses it."""
    harness.ego = EgoState(0.0, 0.0, 8.0)
    harness.agents = [Agent(1, 30.0, 0.0, 20.0 / 3.6), Agent(2, -15.0, 3.5, 12.0)]
    harness.wait_level(Level.OK, count=3)

    def wanted() -> list[dict]:
        return [d for d in harness.recorder.debug if d["planner_maneuver"] == "CHANGE_LANE_LEFT"]

    assert harness.wait_for(lambda: len(wanted()) >= 3), harness.recorder.debug[-1:]
    for d in wanted():
        assert d["chosen"] != "CHANGE_LANE_LEFT" and d["rule"] == "gate", (
            d
        )  # never into the unsafe gap
        gate = d["gate"]
        assert (
            gate["safe"] is False and gate["target_lane"] == 1 and "follower 2" in gate["reason"]
        )
        assert gate["follower_gap_m"] < gate["follower_required_m"]
    assert "CHANGE_LANE_LEFT" not in harness.recorder.maneuvers
    assert status_values(harness.last_status())["supervisor_rule"] == "gate"


@pytest.mark.ros_args(FAST + ["-p", "scenario:=open_road"])
def test_with_the_default_profile_the_search_already_refuses_the_gap(harness: Harness) -> None:
    """The same scene with the node's defaults (core.gap.in_search): the search judges the gap
    as the gate does, so it never proposes the change and the gate has nothing to refuse."""
    harness.ego = EgoState(0.0, 0.0, 8.0)
    harness.agents = [Agent(1, 30.0, 0.0, 20.0 / 3.6), Agent(2, -15.0, 3.5, 12.0)]
    harness.wait_level(Level.OK, count=3)
    assert harness.wait_for(lambda: len(harness.recorder.debug) >= 10)
    debug = harness.recorder.debug
    assert not any(d["planner_maneuver"] == "CHANGE_LANE_LEFT" for d in debug), debug[-1:]
    assert not any(d["rule"] == "gate" for d in debug)
    assert "CHANGE_LANE_LEFT" not in harness.recorder.maneuvers


def test_gc_policy_freezes_startup_objects_and_collects_only_between_cycles() -> None:
    """run_node freezes the import-time objects and turns automatic collection off; the node
    collects after each cycle instead, so cycles of garbage do not pile up."""
    import gc

    from cormcts_ros.ros.gc_policy import adopt_cycle_gc_policy, collect_between_cycles

    class Cycle:
        def __init__(self) -> None:
            self.me = self

    try:
        gc.unfreeze()
        assert gc.get_freeze_count() == 0
        adopt_cycle_gc_policy()
        assert gc.get_freeze_count() > 10_000  # numpy, rclpy and the package itself
        assert not gc.isenabled()
        probe = Cycle()
        alive = __import__("weakref").ref(probe)
        del probe
        assert alive() is not None  # a reference cycle: only a collection frees it
        collect_between_cycles()
        assert alive() is None
    finally:
        gc.enable()
        gc.unfreeze()


def test_a_failing_callback_does_not_end_the_node(ros_context: Any) -> None:
    """run_node's spin logs an exception escaping a callback and goes on spinning."""
    import threading
    import time

    from rclpy.node import Node

    from cormcts_ros.ros.node_main import spin_resiliently

    node = Node("flaky", context=ros_context)
    calls = {"n": 0}

    def flaky() -> None:
        calls["n"] += 1
        if calls["n"] <= 2:
            raise RuntimeError("a malformed message")

    node.create_timer(0.01, flaky)
    spinner = threading.Thread(target=spin_resiliently, args=(node,), daemon=True)
    spinner.start()
    deadline = time.monotonic() + 10.0
    while calls["n"] < 5 and time.monotonic() < deadline:
        spinner.join(timeout=0.05)
    assert calls["n"] >= 5 and spinner.is_alive()  # it failed twice and kept spinning
    ros_context.shutdown()
    spinner.join(timeout=5.0)
    assert not spinner.is_alive()  # shutdown ends the spin
    node.destroy_node()
