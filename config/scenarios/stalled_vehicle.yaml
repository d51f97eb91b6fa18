# Generated family (issue #17): a stalled (standing) or very slow (3-20 km/h) vehicle
# 40-200 m ahead in the ego's lane, which must be passed; half of them stand. 2-4 lanes,
# limits 30-130 km/h, the ego in any lane, traffic from empty to dense in the other
# lanes, trucks (12-18 m) mixed in (the slow vehicle may be a truck).
name: stalled_vehicle
description: "a stalled or very slow vehicle ahead in the ego's lane; 2-4 lanes; traffic"
layout:
  lanes: 2
  speed_limit_kph: 80
ego: {s_m: 0.0, lane: 0, speed_fraction: 0.7}
traffic:
  density_veh_per_km: 10.0
  truck_share: 0.1
  slow_vehicle: {lane: ego, ahead_m: 100.0, speed_kph: 10.0, stalled_share: 0.5}
duration_s: 120.0
family:
  layout.lanes: [2, 4, 1]
  layout.speed_limit_kph: [30, 130, 10]
  ego.lane: {choice: [random]}
  ego.speed_fraction: [0.3, 0.9]
  traffic.density_veh_per_km: [0.0, 40.0]
  traffic.truck_share: [0.0, 0.3]
  traffic.slow_vehicle.ahead_m: [40.0, 200.0]
  traffic.slow_vehicle.speed_kph: [3.0, 20.0]
