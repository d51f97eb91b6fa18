controller:
  lane_change_duration_s: 1.0
