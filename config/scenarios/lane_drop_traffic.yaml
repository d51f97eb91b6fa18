# Generated family (issue #17): a lane drop in traffic. The leftmost lane ends 8-20 s
# ahead at the limit; the ego starts in the ending lane or in any lane; 2-4 lanes, limits
# 30-130 km/h, traffic from empty to congested (0-60 vehicles per km and lane), trucks
# (12-18 m) mixed in.
name: lane_drop_traffic
description: "the leftmost lane ends; the ego starts in it or in any lane; traffic from empty to congested"
layout:
  lanes: 3
  speed_limit_kph: 80
  lane_drop_time_s: 12.0
ego: {s_m: 0.0, lane: ending, speed_fraction: 0.7}
traffic:
  density_veh_per_km: 15.0
  truck_share: 0.1
duration_s: 120.0
family:
  layout.lanes: [2, 4, 1]
  layout.speed_limit_kph: [30, 130, 10]
  layout.lane_drop_time_s: [8.0, 20.0]
  ego.lane: {choice: [ending, random]}
  ego.speed_fraction: [0.3, 0.9]
  traffic.density_veh_per_km: [0.0, 60.0]
  traffic.truck_share: [0.0, 0.3]
