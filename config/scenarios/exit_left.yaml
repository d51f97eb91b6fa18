# Generated family (issue #17): an exit off the leftmost lane that the ego must take,
# 10-25 s ahead at the limit, diverge window 60 m. The ego starts in any lane (nominal:
# the rightmost lane, so it must change lanes through the traffic); 2-4 lanes, limits
# 30-130 km/h, traffic from empty to congested, trucks (12-18 m) mixed in.
name: exit_left
description: "exit off the leftmost lane; the ego starts in any lane; traffic from empty to congested"
layout:
  lanes: 3
  speed_limit_kph: 100
  exit: {side: left, diverge_start_time_s: 15.0, length_m: 60.0}
ego: {s_m: 0.0, lane: rightmost, speed_fraction: 0.7}
traffic:
  density_veh_per_km: 15.0
  truck_share: 0.1
duration_s: 120.0
family:
  layout.lanes: [2, 4, 1]
  layout.speed_limit_kph: [30, 130, 10]
  layout.exit.diverge_start_time_s: [10.0, 25.0]
  ego.lane: {choice: [random]}
  ego.speed_fraction: [0.3, 0.9]
  traffic.density_veh_per_km: [0.0, 60.0]
  traffic.truck_share: [0.0, 0.3]
