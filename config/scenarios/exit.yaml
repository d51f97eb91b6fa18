# Paper, scenario 2 (Fig. 1b, Fig. 5b/d): two lanes approaching an exit the ego must take.
# Same speeds as scenario 1. Overtaking the slow vehicle puts the ego beside it when the
# exit comes, so a fixed-horizon planner misses the exit.
name: exit
description: "two lanes, exit ramp off the right lane at 80-110 m; slow lead 30 m ahead"
road:
  lanes:
    - {width_m: 3.5, speed_limit_kph: 50}
    - {width_m: 3.5, speed_limit_kph: 50}
  exits:
    - {from_lane: 0, diverge_start_s_m: 80.0, length_m: 30.0, name: exit}
mission: {kind: take_exit, exit: 0}
ego: {s_m: 0.0, lane: 0, speed_kph: 20}
vehicles:
  - {id: 1, s_m: 30.0, lane: 0, speed_kph: 20, role: lead}
duration_s: 70.0
traffic_span_m: [-60.0, 250.0]
family:
  road.exits.0.diverge_start_s_m: [50.0, 250.0]
  vehicles.0.s_m: [20.0, 45.0]
  vehicles.0.speed_kph: [15.0, 30.0]
  ego.speed_kph: [15.0, 30.0]
  extra_traffic: [0, 15]
