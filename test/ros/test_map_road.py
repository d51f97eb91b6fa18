"""planner_node's road sources across processes, with no scenario given to the planner: a
Lanelet2 map converted from a shipped scenario (route as lanelet ids, or routed from a goal
pose), and the road fake perception publishes on road/lanes (road.source topic); fake
perception drives the same scenario in world coordinates."""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

import pytest

from support.ros import DISCOVERY_DEADLINE_S, Session

pytest.importorskip("lanelet2")
pytestmark = [pytest.mark.ros, pytest.mark.integration]

SCENARIO = "exit_curved"  # a curved road whose route leaves through the exit on the right
RATE_HZ = 10.0
FAST = (
    "-p",
    f"planning_rate_hz:={RATE_HZ}",
    "-p",
    "core.search.time_budget_s:=0.05",
    "-p",
    "log_decisions:=false",
)
PERCEPTION = ("-p", f"scenario:={SCENARIO}")
EPISODE_DEADLINE_S = 120.0  # [s] the nominal exit episode takes about 15 s of real time


def _map(tmp_path: Path) -> tuple[Path, tuple[int, ...]]:
    from cormcts_ros.maps.scenario_to_lanelet2 import write_scenario_map

    path = tmp_path / f"{SCENARIO}.osm"
    return path, write_scenario_map(SCENARIO, path)


def _rate_hz(values: list[dict[str, Any]]) -> float:
    stamps = [v["stamp_ns"] for v in values]
    return 1.0 / statistics.median((b - a) / 1e9 for a, b in zip(stamps, stamps[1:]))


def _drive(session: Session) -> dict[str, Any]:
    rec = session.recorder

    def decided() -> bool:
        return bool(rec.outcomes) and rec.outcomes[-1].get("status") != "running"

    assert session.wait_for(decided, DISCOVERY_DEADLINE_S + EPISODE_DEADLINE_S), session.logs()
    return rec.outcomes[-1]


def test_map_mode_with_a_route_of_lanelet_ids_takes_the_exit(
    session: Session, tmp_path: Path
) -> None:
    path, route = _map(tmp_path)
    session.start(
        "fake_perception", "cormcts_ros.ros.fake_perception", "-p", f"scenario:={SCENARIO}"
    )
    planner = session.start(
        "planner_node",
        "cormcts_ros.ros.planner_node",
        "-p",
        f"road.map_path:={path}",
        "-p",
        f"road.route_lanelet_ids:=[{','.join(str(i) for i in route)}]",
        *FAST,
    )
    outcome = _drive(session)
    assert outcome["status"] == "success" and "took the exit" in outcome["message"], outcome
    planned = [v for _, v in session.recorder.values if not v["fallback"]]
    assert len(planned) >= 20, session.logs()
    assert _rate_hz(planned) == pytest.approx(RATE_HZ, rel=0.2)
    assert {v["mission"] for v in planned} == {"take_exit"}  # the mission follows the route
    first = planned[0]["ego"]
    assert first["lane"] == 0 and set(first["lane_ids"]) & set(route)  # on the route's lane
    # the ego keeps to the route's lane up to the exit: its lane holds the route's lanelets
    assert all(set(v["ego"]["lane_ids"]) & set(route) for v in planned), [
        (v["ego"]["s_m"], v["ego"]["lane_ids"]) for v in planned[-3:]
    ]
    assert "road from map" in planner.output()


def test_map_mode_routes_to_a_goal_pose(session: Session, tmp_path: Path) -> None:
    import lanelet2
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile

    from cormcts_ros.maps.lanelet2_map import load_lanelet2_map

    path, route = _map(tmp_path)
    loaded = load_lanelet2_map(path)
    last = loaded.lanelet_map.laneletLayer[route[-1]]
    end = lanelet2.geometry.to2D(last.centerline)[len(last.centerline) - 1]
    rec = session.recorder
    session.start(
        "fake_perception", "cormcts_ros.ros.fake_perception", "-p", f"scenario:={SCENARIO}"
    )
    session.start(
        "planner_node", "cormcts_ros.ros.planner_node", "-p", f"road.map_path:={path}", *FAST
    )
    assert session.wait_for(
        lambda: any(d.status[0].message.startswith("no road") for d in rec.diagnostics),
        DISCOVERY_DEADLINE_S + 20.0,
    ), session.logs()  # no route yet: nothing to act on
    assert not rec.maneuvers
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = float(end.x), float(end.y)
    publisher = rec.create_publisher(PoseStamped, "goal_pose", QoSProfile(depth=1))
    assert session.wait_for(lambda: publisher.get_subscription_count() > 0, DISCOVERY_DEADLINE_S)
    publisher.publish(goal)
    outcome = _drive(session)
    assert outcome["status"] == "success" and "took the exit" in outcome["message"], outcome
    planned = [v for _, v in rec.values if not v["fallback"]]
    assert planned and {v["mission"] for v in planned} == {"take_exit"}


def test_topic_mode_plans_on_the_road_the_world_publishes(session: Session) -> None:
    session.start("fake_perception", "cormcts_ros.ros.fake_perception", *PERCEPTION)
    planner = session.start(
        "planner_node", "cormcts_ros.ros.planner_node", "-p", "road.source:=topic", *FAST
    )
    outcome = _drive(session)
    assert outcome["status"] == "success" and "took the exit" in outcome["message"], outcome
    planned = [v for _, v in session.recorder.values if not v["fallback"]]
    assert len(planned) >= 20 and {v["mission"] for v in planned} == {"take_exit"}
    assert _rate_hz(planned) == pytest.approx(RATE_HZ, rel=0.2)
    assert "road from topic road/lanes" in planner.output()
