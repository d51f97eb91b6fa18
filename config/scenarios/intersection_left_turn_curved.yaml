# intersection_left_turn.yaml on a curved road: an S-curve of 300 m radius.
# Same road (in s, d), mission, ego, vehicles and family as the straight file; the
# geometry section lays the reference line (centre of lane 0) in the world, from
# 100 m behind the start to past the goal (straight beyond its ends).
#
# Paper, Fig. 1c: the ego must turn left at the intersection. The left lane becomes the
# left-turn lane at the stop line; a slow vehicle ahead in it tempts the ego to pass on
# the right, but going back to the right lane risks not getting back in time.
name: intersection_left_turn_curved
description: "two lanes, the left lane turns left at the stop line at 110 m; slow lead 30 m ahead in it; curved: an S-curve of 300 m radius"
geometry:                 # the reference line (centre of lane 0) in the world frame
  kind: s_curve
  radius_m: 300.0         # [m] first bend to the left, then the same radius to the right
  curve_start_s_m: 0.0    # [m] straight before
  transition_m: 40.0      # [m] clothoid into, between (twice this) and out of the arcs
  arc_length_m: 120.0     # [m] of each arc; straight again from s = 400 m
  origin_x_m: 0.0         # [m] pose of the line at s = 0 (the ego's start)
  origin_y_m: 0.0         # [m]
  heading_rad: 0.0        # [rad]
  start_s_m: -100.0       # [m] the line starts 100 m behind s = 0
  length_m: 1200.0        # [m] ... and ends at s = 1100 m
road:
  lanes:
    - {width_m: 3.5, speed_limit_kph: 50}                  # lane 0: straight on
    - {width_m: 3.5, speed_limit_kph: 50, end_s_m: 110.0}  # lane 1: left-turn lane, ends at the stop line
  intersection: {stop_line_s_m: 110.0, left_turn_lane: 1, name: intersection}
mission: {kind: turn_left}
ego: {s_m: 0.0, lane: 1, speed_kph: 20}
vehicles:
  - {id: 1, s_m: 30.0, lane: 1, speed_kph: 20, role: lead}
duration_s: 70.0
traffic_span_m: [-60.0, 250.0]
family:
  road.lanes.1.end_s_m|road.intersection.stop_line_s_m: [80.0, 260.0]
  vehicles.0.s_m: [20.0, 45.0]
  vehicles.0.speed_kph: [15.0, 30.0]
  ego.speed_kph: [15.0, 30.0]
  extra_traffic: [0, 15]
