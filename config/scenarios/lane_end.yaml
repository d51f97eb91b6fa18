# Paper, scenario 1 (Fig. 1a, Fig. 5a/c): a two-lane road whose left lane ends.
# A vehicle ahead drives at 20 km/h, the limit is 50 km/h, the ego starts at 20 km/h.
# Overtaking looks good over a 5 s horizon, but the left lane ends before the ego can
# pass the slow vehicle and merge back: a fixed-horizon planner gets stuck in it.
name: lane_end
description: "two lanes, the left lane ends at 110 m; slow lead 30 m ahead"
road:
  lanes:
    - {width_m: 3.5, speed_limit_kph: 50}                  # lane 0 (right), continues
    - {width_m: 3.5, speed_limit_kph: 50, end_s_m: 110.0}  # lane 1 (left), ends
mission: {kind: drive_on}
ego: {s_m: 0.0, lane: 0, speed_kph: 20}
vehicles:
  - {id: 1, s_m: 30.0, lane: 0, speed_kph: 20, role: lead}
duration_s: 70.0    # [s]
traffic_span_m: [-60.0, 250.0]
family:
  road.lanes.1.end_s_m: [100.0, 260.0]
  vehicles.0.s_m: [20.0, 45.0]
  vehicles.0.speed_kph: [15.0, 30.0]
  ego.speed_kph: [15.0, 30.0]
  extra_traffic: [0, 15]
