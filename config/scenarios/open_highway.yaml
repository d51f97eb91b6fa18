# Generated family (issue #17): an open multi-lane road, nothing ends. 2-4 lanes, limits
# 30-130 km/h, the ego in any lane, traffic from empty to congested, trucks (12-18 m)
# mixed in. What it measures: lane changes per km and decision steadiness where nothing
# forces a lane change (no weaving on near-equal values).
name: open_highway
description: "2-4 lanes, nothing ends; traffic from empty to congested"
layout:
  lanes: 3
  speed_limit_kph: 120
ego: {s_m: 0.0, lane: 0, speed_fraction: 0.7}
traffic:
  density_veh_per_km: 15.0
  truck_share: 0.15
goal_s_m: 500.0
duration_s: 120.0
family:
  layout.lanes: [2, 4, 1]
  layout.speed_limit_kph: [30, 130, 10]
  ego.lane: {choice: [random]}
  ego.speed_fraction: [0.3, 0.9]
  traffic.density_veh_per_km: [0.0, 60.0]
  traffic.truck_share: [0.0, 0.3]
