"""Closed-loop evaluation of the planners in Eclipse SUMO (the optional ``sumo`` extra).

- :mod:`.networks`: the scenario networks (straight and ``*_curved``), from plain XML
  through netconvert, cached; users' networks (``--net``/``--route``);
- :mod:`.route_road`: any network and route -> the planner's road (bands, lane starts
  and ends, exits, turns, limits, the reference-line frame) and the edges' roles;
- :mod:`.scenarios`: episode specs (lead, background traffic, time limit) from a seed;
- :mod:`.route_scenarios`: episode specs on a user's network (ego, traffic) from a seed;
- :mod:`.perception`: the one adapter from SUMO state to the core's types;
- :mod:`.actuation`: maneuvers -> SUMO lane-change requests and speed commands;
- :mod:`.world`, :mod:`.outcomes`, :mod:`.harness`: running and judging one episode;
- :mod:`.policies`: our planners, IDM+MOBIL, SUMO's own driver, scripted test policies;
- :mod:`.results`: table rows, results.md / results.json;
- :mod:`.planner_params`: the planner node's road parameters for a network (ROS bridge).

Nothing here imports libsumo or sumolib at module level, so the package imports without
the extra; running an episode needs it. See docs/sumo.md.
"""
