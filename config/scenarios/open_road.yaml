# Control case: the same slow vehicle, but no lane end or exit within reach. Overtaking
# is right here; a timid planner loses time behind the 20 km/h vehicle.
name: open_road
description: "two lanes, nothing ends; slow lead 30 m ahead"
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
