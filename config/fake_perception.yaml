# Parameters of the fake perception node (its built-in defaults: the nominal lane_end
# scenario, the planner node's default road). All are read-only (set at startup).
#   fake_perception --ros-args --params-file config/fake_perception.yaml
/**:
  ros__parameters:
    # Scenario to run: a shipped name or a scenario file path.
    scenario: "lane_end"
    # -1 = the scenario's nominal case; >= 0 = a randomised instance of its family.
    seed: -1
    # [Hz] Rate of the ego odometry and object messages (= world step rate).
    publish_rate_hz: 10.0
    # After the outcome: 'hold' the final state or 'loop' (restart the scenario).
    on_finish: "hold"
    # Other vehicles: 'idm' (follow the vehicle ahead) or 'constant_speed'.
    traffic_model: "idm"
    # Additional vehicles placed ahead of the ego every 25 m, alternating lanes (benchmarks).
    extra_vehicles: 0
    # [s] Duration of the ego's lane change.
    lane_change_duration_s: 3.0
    # [m/s^2] KEEP_LANE_ACCELERATE.
    accel_mps2: 1.0
    # [m/s^2] KEEP_LANE_DECELERATE.
    decel_mps2: 1.5
    # [m/s^2] STOP.
    stop_decel_mps2: 3.0
    # [s] Standing this long ends the episode as stuck.
    stuck_time_s: 5.0
    # World frame of the published messages (same as the planner's).
    road_frame.frame_id: "map"
    # [m] World x of the road origin.
    road_frame.origin_x_m: 0.0
    # [m] World y of the road origin.
    road_frame.origin_y_m: 0.0
    # [rad] World yaw of the road direction.
    road_frame.heading_rad: 0.0
