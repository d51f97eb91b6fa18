# Parameters of the cormcts_ros planner node: the PAPER profile, for reproducing the paper.
# COR-MCTS with pruning, at most 50 nodes and a 1 s deadline per plan (the paper's settings),
# planning at 0.9 Hz (the period must exceed the deadline), the paper's horizon-return
# backup and prediction (agents keep their lane), no gap model in the search (the
# supervisor's gate still applies it). Its core values are the core's own defaults
# (PlannerConfig(), what `python -m cormcts_ros.eval` runs without --planner-config).
# The node's defaults are the vehicle profile: config/planner.yaml.
#
#   planner_node --ros-args --params-file config/planner_paper.yaml
#   ros2 run cormcts_ros planner_node --ros-args --params-file \
#       $(ros2 pkg prefix cormcts_ros)/share/cormcts_ros/config/planner_paper.yaml
/**:
  ros__parameters:
    # --- node ---
    # Planner: one of cor_mcts, cor_mcts_no_pruning, cor_mp.
    planner_name: "cor_mcts"
    # [Hz] Planning timer rate; the period must exceed core.search.time_budget_s.
    planning_rate_hz: 0.9
    # [s] An input received longer ago than this is stale: fallback and diagnostics ERROR.
    stale_timeout_s: 0.5
    # Maneuver published when inputs are missing, stale or invalid: one of KEEP_LANE_DECELERATE, STOP, KEEP_LANE_SAME_SPEED.
    fallback_maneuver: "KEEP_LANE_DECELERATE"
    # Marker namespace of the tracked objects in perception/objects ('' = every namespace).
    objects_namespace: "objects"
    # Log every decision with its per-maneuver values (INFO).
    log_decisions: true
    # --- road and mission (read-only: fixed at startup) ---
    # A profile carries no road: give one at startup, or the node plans nothing and reports
    # ERROR on /diagnostics ("no road"). road.source: scenario | parameters | '' (inferred:
    # scenario when scenario is set, parameters when road.* / mission.* are given). E.g.:
    #   planner_node --ros-args --params-file <this file> -p scenario:=lane_end
    # road.source: ""
    # scenario: "lane_end"
    # World frame of the road and of every input (inputs in another frame are rejected).
    road_frame.frame_id: "map"
    # [m] World x of the road origin (s = 0 on the centre of lane 0).
    road_frame.origin_x_m: 0.0
    # [m] World y of the road origin.
    road_frame.origin_y_m: 0.0
    # [rad] World yaw of the road direction (s grows along it).
    road_frame.heading_rad: 0.0
    # Or the road and mission come from these (road.source: parameters) (an example: the
    # paper's two-lane road whose left lane ends at 160 m; exits need all four road.exit_* arrays):
    # [m] Lane widths, lane 0 = rightmost (one entry per lane).
    # road.lane_widths_m: [3.5, 3.5]
    # [m/s] Speed limit per lane.
    # road.lane_speed_limits_mps: [13.8888888889, 13.8888888889]
    # [m] Station where each lane starts (-.inf: before the horizon).
    # road.lane_start_s_m: [-.inf, -.inf]
    # [m] Station where each lane ends (.inf: it does not).
    # road.lane_end_s_m: [.inf, 160.0]
    # Lane each exit ramp leaves from (one entry per exit; [] = none).
    # road.exit_from_lanes: [0]
    # [m] Station where each exit's diverge window opens.
    # road.exit_diverge_start_s_m: [160.0]
    # [m] Station where each exit's diverge window closes.
    # road.exit_diverge_end_s_m: [220.0]
    # Name of each exit.
    # road.exit_names: ["exit"]
    # Whether the road ends at an intersection.
    # road.intersection.enabled: false
    # [m] Station of the intersection's stop line.
    # road.intersection.stop_line_s_m: 180.0
    # Lane that turns left at the stop line.
    # road.intersection.left_turn_lane: 1
    # Name of the intersection.
    # road.intersection.name: "intersection"
    # Mission: one of drive_on, take_exit, turn_left.
    # mission.kind: "drive_on"
    # Exit to take (index into road.exit_*) when mission.kind is take_exit.
    # mission.exit_index: 0
    # [m] turn_left: be in the turn lane this long before the stop line.
    # mission.window_m: 5.0
    # --- planner core: core.<section>.<field>, every field of the core's PlannerConfig; the
    # rest keep the node's defaults (list: docs/ros_interface.md) ---
    # [-] nodes in the tree, root included (paper: 50) (core search.node_budget; validated by the planner core)
    core.search.node_budget: 50
    # [s] wall-clock deadline per plan (paper: 1 s) (core search.time_budget_s; validated by the planner core)
    core.search.time_budget_s: 1.0
    # the paper's backup: a node's value is the return along its best path's horizon
    core.search.backup: "horizon_return"
    # the paper's discount (eq. 2)
    core.search.discount: 0.9
    # agents keep their lane: no cut-in or merge prediction (the paper's reading)
    core.prediction.cut_in_lateral_speed_mps: 0.0
    # the search has no lane-change gap rule (the supervisor's gate uses core.gap.* still)
    core.gap.in_search: false
    # no zipper merges in the search (the paper's search has none)
    core.gap.zipper_distance_m: 0.0
    # the core's standstill gap of the gap model
    core.gap.min_gap_m: 2.0
    # no rear guard: new followers are responsible for their gap at once (the paper's search)
    core.gap.rear_guard_s: 0.0
    # the paper's speed resource: a slower leader's speed caps the credited speed, however
    # far ahead it is
    core.profit.speed_closing_time_s: 0.0
    # no lane change starts slower than 2 m/s
    core.rules.min_lane_change_start_speed_mps: 2.0
    # [-] tree levels below the root (bounds the prediction horizon) (core search.max_depth; validated by the planner core)
    core.search.max_depth: 12
    # [-] seed of the expansion RNG; same seed and input give the same decision (core search.seed; validated by the planner core)
    core.search.seed: 0
    # Keep the subtree under the running maneuver across cycles while the world matches the
    # prediction (time-anchored steps; tolerances core.reuse.*; docs/planner.md "Tree reuse")
    # (core reuse.enabled; validated by the planner core)
    core.reuse.enabled: false
