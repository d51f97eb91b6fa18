# lane_end.yaml on a curved road: a 300 m-radius left bend.
# Same road (in s, d), mission, ego, vehicles and family as the straight file; the
# geometry section lays the reference line (centre of lane 0) in the world, from
# 100 m behind the start to past the goal (straight beyond its ends).
#
# Paper, scenario 1 (Fig. 1a, Fig. 5a/c): a two-lane road whose left lane ends.
# A vehicle ahead drives at 20 km/h, the limit is 50 km/h, the ego starts at 20 km/h.
# Overtaking looks good over a 5 s horizon, but the left lane ends before the ego can
# pass the slow vehicle and merge back: a fixed-horizon planner gets stuck in it.
name: lane_end_curved
description: "two lanes, the left lane ends at 110 m; slow lead 30 m ahead; curved: a 300 m-radius left bend"
geometry:                 # the reference line (centre of lane 0) in the world frame
  kind: arc
  radius_m: 300.0         # [m] > 0: a left bend
  origin_x_m: 0.0         # [m] pose of the line at s = 0 (the ego's start)
  origin_y_m: 0.0         # [m]
  heading_rad: 0.0        # [rad]
  start_s_m: -100.0       # [m] the line starts 100 m behind s = 0
  length_m: 1200.0        # [m] ... and ends at s = 1100 m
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
