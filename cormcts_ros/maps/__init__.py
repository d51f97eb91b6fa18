"""Roads from maps: a Lanelet2 map and route turned into the planner's road window.

Pure Python on the ``lanelet2`` wheel (the ``map`` extra); no rclpy. See docs/lanelet2.md.
"""
