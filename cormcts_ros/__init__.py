"""cormcts_ros: COR-MCTS tactical maneuver planner for ROS 2 Jazzy.

Layout: ``planner/`` is the pure core (no rclpy); node modules beside it are thin ROS
wrappers; ``sim/`` and ``eval`` run closed-loop evaluations on the same core API.
"""

__version__ = "0.1.0"
