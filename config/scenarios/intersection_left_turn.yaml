# Paper, Fig. 1c: the ego must turn left at the intersection. The left lane becomes the
# left-turn lane at the stop line; a slow vehicle ahead in it tempts the ego to pass on
# the right, but going back to the right lane risks not getting back in time.
name: intersection_left_turn
description: "two lanes, the left lane turns left at the stop line at 110 m; slow lead 30 m ahead in it"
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
