"""CommonRoad scenario files as a world (the ``commonroad`` extra; docs/commonroad.md).

- :mod:`.files`: reading and writing CommonRoad XML (commonroad-io's XML reader/writer);
- :mod:`.lanelets`: a lanelet network seen the way the corridor builder of
  :mod:`cormcts_ros.maps.corridor` reads a Lanelet2 map (successors, lane changes, widths,
  speed limits from traffic signs, turn directions from intersections), and routing;
- :mod:`.road`: the planner's :class:`~cormcts_ros.planner.road.Road` and curved
  reference-line frame along a route, with the mission of a goal;
- :mod:`.episode_setup`: an episode from a planning problem, or from a recorded vehicle;
- :mod:`.traffic`: the other vehicles, replayed or reactive (recorded path, IDM speed);
- :mod:`.world`: the closed-loop world behind the common
  :class:`~cormcts_ros.worlds.protocol.World` protocol;
- :mod:`.scoring`: the CommonRoad solution, collisions with the drivability checker, the
  planning problem's goal, at-fault classification;
- :mod:`.convert`: our scenario files -> CommonRoad files (the project's own test data).
"""
