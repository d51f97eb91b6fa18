# Generated family (issue #17): a forced merge into a queue. The leftmost lane ends; the
# ego starts in it, beside a queue in the continuing lane whose gaps range from dense
# (3 m mean: a crawling queue) to free (60 m) across seeds, with at least one gap of the
# ego's length plus two standstill gaps before the lane end. 2-4 lanes, limits 30-130
# km/h, the lane end 8-20 s ahead at the limit, background traffic from empty to
# congested in the other lanes, trucks (12-18 m) mixed in. Sections: layout
# (worlds/road_layout.py), traffic (worlds/traffic_mix.py); docs/evaluation.md.
name: forced_merge_queue
description: "the leftmost lane ends; the ego starts in it beside a queue in the continuing lane"
layout:
  lanes: 2
  speed_limit_kph: 50
  lane_drop_time_s: 15.0       # [s] at the limit: 210 m at 50 km/h
ego: {s_m: 0.0, lane: ending, speed_fraction: 0.6}
traffic:
  density_veh_per_km: 10.0
  truck_share: 0.1
  queue: {lane: continuing, mean_gap_m: 8.0, start_m: -60.0, past_lane_drop_m: 60.0}
duration_s: 120.0
family:
  layout.lanes: [2, 4, 1]
  layout.speed_limit_kph: [30, 130, 10]
  layout.lane_drop_time_s: [8.0, 20.0]
  ego.speed_fraction: [0.3, 0.9]
  traffic.density_veh_per_km: [0.0, 60.0]
  traffic.truck_share: [0.0, 0.3]
  traffic.queue.mean_gap_m: [3.0, 60.0]
