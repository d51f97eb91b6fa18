# exit.yaml on a curved road: a 300 m-radius right bend.
# Same road (in s, d), mission, ego, vehicles and family as the straight file; the
# geometry section lays the reference line (centre of lane 0) in the world, from
# 100 m behind the start to past the goal (straight beyond its ends).
#
# Paper, scenario 2 (Fig. 1b, Fig. 5b/d): two lanes approaching an exit the ego must take.
# Same speeds as scenario 1. Overtaking the slow vehicle puts the ego beside it when the
# exit comes, so a fixed-horizon planner misses the exit.
name: exit_curved
description: "two lanes, exit ramp off the right lane at 80-110 m; slow lead 30 m ahead; curved: a 300 m-radius right bend"
geometry:                 # the reference line (centre of lane 0) in the world frame
  kind: arc
  radius_m: -300.0        # [m] < 0: a right bend
  origin_x_m: 0.0         # [m] pose of the line at s = 0 (the ego's start)
  origin_y_m: 0.0         # [m]
  heading_rad: 0.0        # [rad]
  start_s_m: -100.0       # [m] the line starts 100 m behind s = 0
  length_m: 1200.0        # [m] ... and ends at s = 1100 m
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
