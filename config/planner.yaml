# Parameters of the cormcts_ros planner node: the VEHICLE profile, the node's defaults.
# Every value here equals the node's built-in default (cormcts_ros/planner/profiles.py;
# tested), so `planner_node` without arguments behaves the same. COR-MCTS planning at
# 10 Hz with a 50 ms deadline, so decisions follow the traffic closely, and a deeper search
# than the paper's: 3000 nodes (the paper: 50) with the mixed-return backup (a node's value
# is half the mean of the paths tried below it, half its best path's; docs/planner.md);
# vehicles moving into the ego's lane are predicted in it, and the search takes only gaps
# the safety gate accepts. With the compiled
# search a 3000-node plan takes about 5 ms, well inside the deadline. The paper's profile,
# for reproducing its figures: config/planner_paper.yaml.
#
#   evaluate exactly this profile's core settings:
#   python -m cormcts_ros.eval --planner-config config/planner.yaml
#   python -m cormcts_ros.sumo_eval --planner-config config/planner.yaml
#
#   planner_node --ros-args --params-file config/planner.yaml
/**:
  ros__parameters:
    # --- node ---
    # Planner: one of cor_mcts, cor_mcts_no_pruning, cor_mp.
    planner_name: "cor_mcts"
    # [Hz] Planning timer rate; the period must exceed core.search.time_budget_s.
    planning_rate_hz: 10.0
    # [s] An input received longer ago than this is stale: fallback and diagnostics ERROR.
    stale_timeout_s: 0.3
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
    core.search.node_budget: 3000
    # [s] wall-clock deadline per plan (paper: 1 s) (core search.time_budget_s; validated by the planner core)
    core.search.time_budget_s: 0.05
    # "mixed_return": U/m = (1 - w) mean path return + w best path return (docs/planner.md);
    # the paper profile keeps "horizon_return"
    core.search.backup: "mixed_return"
    # [-] w of the mixed-return backup
    core.search.mixed_max_weight: 0.5
    # [-] gamma of the backed-up return: the next few steps dominate, so a path that defers
    # driving on past the horizon does not score as well as driving on (docs/planner.md,
    # "Discount"; the paper profile: 0.9)
    core.search.discount: 0.8
    # [m/s] a vehicle next to the ego's lane moving toward it this fast (and due to touch it
    # within core.prediction.cut_in_horizon_s, seen for core.prediction.cut_in_persistence_s)
    # is predicted in the ego's lane too: a cut-in under way (docs/planner.md, "Prediction";
    # the paper profile: 0, off)
    core.prediction.cut_in_lateral_speed_mps: 0.4
    # The search judges every lane change with the gap model the safety gate uses (core.gap.*:
    # the braking a new follower would need, the ego's toward its new leader; docs/planner.md,
    # "Lane-change gaps"); a change into a refused gap is a collision at any depth
    core.gap.in_search: true
    # Zipper merges: within this distance of the end of the ego's lane, the search counts on
    # vehicles no faster than core.gap.zipper_max_speed_mps behind the ego in the lane that
    # goes on to let it in (the forecast's future only: the gate and the root see the
    # present; docs/planner.md, "Lane-change gaps"; the paper profile: 0, off)
    core.gap.zipper_distance_m: 50.0
    # [m] standstill gap of the gap model: below traffic's own jam gap (2 m), so a driver who
    # stops to let the ego in leaves a gap it accepts; at speed the time gap dominates (the
    # paper profile: 2)
    core.gap.min_gap_m: 1.0
    # [s] Rear guard: from the start of a lane change until this long after its end, the new
    # followers in the lane entered are not counted on to react to the ego (they follow their
    # own leaders in the forecast; their gap behind the ego is the ego's to keep), the window
    # in which a follower that hits the ego was cut off (docs/planner.md, "Lane-change gaps";
    # the paper profile: 0, off)
    core.gap.rear_guard_s: 3.0
    # [s] The speed resource counts a slower leader's free gap (beyond the gap the ego needs
    # behind it) as progress closed over this time, so a queue far ahead does not make
    # driving up to it worthless (docs/profit_model.md, "Speed"; the paper profile: 0, the
    # leader's speed caps the credited speed however far ahead it is)
    core.profit.speed_closing_time_s: 10.0
    # [m/s] A lane change may start from any speed: it accelerates toward the speed of the
    # lane it enters, so the ego pulls out from behind a stalled vehicle or out of a queue
    # from a standstill (the paper profile: 2, no lane change starts slower)
    core.rules.min_lane_change_start_speed_mps: 0.0
    # [-] tree levels below the root (bounds the prediction horizon) (core search.max_depth; validated by the planner core)
    core.search.max_depth: 12
    # [-] seed of the expansion RNG; same seed and input give the same decision (core search.seed; validated by the planner core)
    core.search.seed: 0
    # Keep the subtree under the running maneuver across cycles while the world matches the
    # prediction (time-anchored steps; tolerances core.reuse.*; docs/planner.md "Tree reuse")
    # (core reuse.enabled; validated by the planner core)
    core.reuse.enabled: false
