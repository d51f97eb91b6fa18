# open_road.yaml on a curved road: an S-curve of 300 m radius.
# Same road (in s, d), mission, ego, vehicles and family as the straight file; the
# geometry section lays the reference line (centre of lane 0) in the world, from
# 100 m behind the start to past the goal (straight beyond its ends).
#
# Control case: the same slow vehicle, but no lane end or exit within reach. Overtaking
# is right here; a timid planner loses time behind the 20 km/h vehicle.
name: open_road_curved
description: "two lanes, nothing ends; slow lead 30 m ahead; curved: an S-curve of 300 m radius"
geometry:                 # the reference line (centre of lane 0) in the world frame
  kind: s_curve
  radius_m: -300.0        # [m] first bend to the right, then the same radius to the left
  curve_start_s_m: 50.0   # [m] straight before
  transition_m: 50.0      # [m] clothoid into, between (twice this) and out of the arcs
  arc_length_m: 150.0     # [m] of each arc; straight again from s = 550 m
  origin_x_m: 0.0         # [m] pose of the line at s = 0 (the ego's start)
  origin_y_m: 0.0         # [m]
  heading_rad: 0.0        # [rad]
  start_s_m: -100.0       # [m] the line starts 100 m behind s = 0
  length_m: 1200.0        # [m] ... and ends at s = 1100 m
road:
  lanes:
    - {width_m: 3.5, speed_limit_kph: 50}
    - {width_m: 3.5, speed_limit_kph: 50}
mission: {kind: drive_on}
ego: {s_m: 0.0, lane: 0, speed_kph: 20}
vehicles:
  - {id: 1, s_m: 30.0, lane: 0, speed_kph: 20, role: lead}
goal_s_m: 500.0
duration_s: 70.0
traffic_span_m: [-60.0, 300.0]
family:
  vehicles.0.s_m: [20.0, 45.0]
  vehicles.0.speed_kph: [15.0, 30.0]
  ego.speed_kph: [15.0, 30.0]
  extra_traffic: [0, 15]
