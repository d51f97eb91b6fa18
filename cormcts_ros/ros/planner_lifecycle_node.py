"""The planner as a managed (lifecycle) node: ``planner_lifecycle_node``.

Same topics, parameters and cycle as ``planner_node`` (:class:`PlannerBehaviour`), driven
by the standard lifecycle (``lifecycle_msgs`` services ``~/change_state``,
``~/get_state``; ``ros2 lifecycle set /cormcts_planner configure``):

- configure: validate the parameters, warm the compiled planner up, create the
  publishers (lifecycle publishers: silent until active) and subscriptions. Invalid
  parameters fail the transition with the reason logged; the node stays unconfigured
  and can be configured again once a runtime-changeable parameter is fixed.
- activate: start the planning timer and the clock watchdog.
- deactivate: stop them (nothing is published while inactive).
- cleanup / shutdown: release the topics, timers and the planner.
"""

from __future__ import annotations

import sys
from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from cormcts_ros.ros.node_main import run_node
from cormcts_ros.ros.params import ParamsError
from cormcts_ros.ros.planner_node import NODE_NAME, PlannerBehaviour


class PlannerLifecycleNode(PlannerBehaviour, LifecycleNode):
    """The planner node with configure / activate / deactivate / cleanup / shutdown."""

    def __init__(self, **kwargs: Any) -> None:
        LifecycleNode.__init__(self, NODE_NAME, **kwargs)
        self._make_publisher = self.create_lifecycle_publisher
        self._declare()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._configure()
        except ParamsError as exc:
            self.get_logger().error(f"configure failed: invalid parameters: {exc}")
            self._cleanup()
            return TransitionCallbackReturn.FAILURE
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._activate()
        self.get_logger().info("active: planning")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._deactivate()
        self.get_logger().info("inactive: planning stopped")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._cleanup()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._cleanup()
        return super().on_shutdown(state)

    def _cleanup(self) -> None:
        for publisher in self._own_publishers:
            self._managed_entities.discard(publisher)
        super()._cleanup()


def main(args: list[str] | None = None) -> int:
    """Console entry point (``planner_lifecycle_node``)."""
    return run_node(PlannerLifecycleNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
