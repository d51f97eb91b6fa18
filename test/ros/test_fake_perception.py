"""fake_perception holds its world until the planner's first maneuver (wait_for_planner)."""

from __future__ import annotations

import time

import pytest

from cormcts_ros.planner import Maneuver

pytestmark = [pytest.mark.ros]

TICKS_DEADLINE_S = 20.0  # [s] to see the ticks below on a loaded machine
TICKS = 5  # world ticks (0.1 s each at the default rate)


def spin_ticks(executor, node, ticks: int) -> None:
    """Spin until the node's timer has fired ``ticks`` more times (deadline-bounded)."""
    start = node.ticks
    deadline = time.monotonic() + TICKS_DEADLINE_S
    while node.ticks < start + ticks:
        assert time.monotonic() < deadline, "fake_perception did not tick"
        executor.spin_once(timeout_sec=0.1)


def counting_node(context, **parameters):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from cormcts_ros.ros.fake_perception import FakePerceptionNode

    class Counting(FakePerceptionNode):
        ticks = 0

        def _on_tick(self) -> None:
            super()._on_tick()
            self.ticks += 1

    node = Counting(
        context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()],
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    return node, executor


@pytest.mark.parametrize("wait", [True, False])
def test_the_world_waits_for_the_first_maneuver(ros_context: object, wait: bool) -> None:
    node, executor = counting_node(ros_context, wait_for_planner=wait)
    try:
        start_s = node._world.ego_state().s_m
        spin_ticks(executor, node, TICKS)
        held_s = node._world.ego_state().s_m
        assert (held_s == start_s) is wait  # held until a planner speaks, or running anyway
        node.on_maneuver(Maneuver.KEEP_LANE_SAME_SPEED)
        spin_ticks(executor, node, TICKS)
        assert node._world.ego_state().s_m > held_s  # the episode runs
    finally:
        executor.shutdown()
        node.destroy_node()
