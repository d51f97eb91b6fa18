# config/planner.yaml (0.4.3) with the core's 2 m standstill gap: the row before the 1 m gap
/**:
  ros__parameters:
    core.gap.min_gap_m: 2.0
