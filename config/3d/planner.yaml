# planner, 3-D: A* on the voxels of /voxel_map, the dynamic window with the depth of the 3-D path.
#   ros2 run uv_navigation planner --ros-args --params-file config/3d/planner.yaml
# run_scenario sets the bounds and depth_max_m from the scene.
planner:
  ros__parameters:
    use_sim_time: false            # true when vehicle_sim owns /clock
    heuristic: "octile"                 # A* heuristic: octile, euclidean, paper, dijkstra
    allow_corner_cutting: false         # let diagonal steps cut the corner of a blocked cell
    unknown_cost: 1.0                   # step-cost multiplier of unknown cells (1 = free) [1 .. 100]
    soft_cost_weight: 5.0               # step-cost multiplier added at soft cost 97 [0 .. 100]
    escape_penalty: 50.0                # step-cost multiplier inside a virtual obstacle when the vehicle must leave it [1 .. 1e+06]
    goal_tolerance_m: 0.5               # goal reached within this distance [m] ... [0.01 .. 100]
    goal_settle_speed_mps: 0.1          # ... and below this speed [m/s] [0 .. 10]
    max_expansions: 5000000             # A* expansion budget (then Timeout) [1 .. 2.14748e+09]
    planning_margin_m: 0.3              # A* also keeps this far beyond the passing distance from sensed obstacles [m] [0 .. 10]
    goal_x: .nan                        # goal at start-up, east [m] in map (NaN = wait for /goal_pose)
    goal_y: .nan                        # goal at start-up, north [m] in map (NaN = wait for /goal_pose)
    waypoints: ''                       # mission at start-up, visited in order before goal_x, goal_y: "x y [depth [tolerance_m]]; ..." [m] in map, nan = a default (empty = none)
    depth_m: 2.0                        # depth of the published paths [m], positive down [0 .. 11000]
    replan_rate_hz: 1.0                 # periodic replanning at most this often [Hz]; 0 = off [0 .. 100]
    replan_deviation_m: 1.0             # replan when farther than this from the path [m] [0.01 .. 100]
    switch_margin: 0.1                  # a periodic plan must be this fraction cheaper to replace the path [0 .. 1]
    pose_wait_s: 1.0                    # a costmap stamped at most this far ahead of the odometry waits for it [s] [0 .. 10]
    costmap_timeout_s: 2.0              # without a /costmap this long: stop if the mapper was publishing, else (a static map) replan on the control timer [s] [0.1 .. 3600]
    odom_timeout_s: 1.0                 # without /odom this long: stop [s] [0.01 .. 3600]
    control_rate_hz: 10.0               # /local_plan rate [Hz] [0.1 .. 100]
    action_feedback_rate_hz: 5.0        # feedback of the action goal being served (/navigate_to_pose, /follow_waypoints) this often [Hz] [0.1 .. 100]
    action_abort_after_s: 5.0           # an action goal whose plan fails this long ends aborted [s] [0 .. 3600]
    max_speed_mps: 1.0                  # the vehicle's speed limit [m/s]: the dynamic window's, and sent to the regulator on /speed_limit [0.01 .. 10]
    max_yaw_rate_radps: 0.8             # DWA yaw-rate limit [rad/s] [0.01 .. 10]
    accel_mps2: 0.5                     # DWA surge acceleration [m/s²] [0.01 .. 10]
    yaw_accel_radps2: 2.0               # DWA yaw acceleration [rad/s²] [0.01 .. 100]
    predict_time_s: 3.0                 # DWA rollout horizon [s] [0.1 .. 30]
    rollout_dt_s: 0.1                   # DWA rollout step [s] [0.01 .. 1]
    v_samples: 21                       # DWA speed samples [1 .. 200]
    w_samples: 41                       # DWA yaw-rate samples [1 .. 400]
    passing_distance_m: 2.0             # no rollout passes a sensed obstacle closer [m] [0 .. 100]
    clearance_margin_m: 0.15            # added to the passing distance for rollouts [m] [0 .. 10]
    lookahead_m: 2.0                    # DWA lookahead along the A* path [m] [0.1 .. 50]
    weight_clearance: 0.5               # DWA critic weight (0 = off) [0 .. 100]
    weight_path_distance: 3.0           # DWA critic weight (0 = off) [0 .. 100]
    weight_heading: 0.6                 # DWA critic weight (0 = off) [0 .. 100]
    weight_speed: 0.4                   # DWA critic weight (0 = off) [0 .. 100]
    weight_progress: 1.0                # DWA critic weight (0 = off) [0 .. 100]
    track_timeout_s: 1.5                # tracks whose stamp is older than this are ignored (stale) [s] [0.05 .. 60]
    track_margin_m: 0.3                 # added to each track's radius in the predicted clearance [m] [0 .. 10]
    band_s: 6.0                         # A*: a track's soft-cost band reaches this far ahead along its velocity [s]; 0 = its present disc [0 .. 120]
    band_cost: 80                       # A*: the band's soft cost (/costmap values, never a wall) [1 .. 97]
    predict_horizon_s: 8.0              # the predicted-clearance critic and the safe action look this far ahead, each rollout continued straight beyond its horizon [s] [0 .. 60]
    weight_predicted: 2.0               # DWA critic weight of the predicted clearance to tracks (0 = off) [0 .. 100]
    predicted_saturation_m: 4.0         # the predicted-clearance critic stops rewarding beyond the passing distance plus this [m] [0.1 .. 100]
    colregs: true                       # prefer altering to starboard in head-on and crossing-from-starboard encounters (pass port to port)
    weight_colregs: 0.5                 # DWA critic weight of the COLREGs preference (with colregs) [0 .. 100]
    avoid_depth_m: 3.0                  # 3-D: to pass a track the vehicle may climb or dive up to this far from the path's depth (walls, seabed and avoid_min_depth_m allowing) [m]; 0 = it only turns or stops [0 .. 100]
    avoid_min_depth_m: 1.0              # 3-D: a depth change to pass a track goes no shallower than this [m] [0 .. 11000]
    avoid_horizon_s: 12.0               # 3-D: the depth change is judged over this look-ahead, the vehicle going on along its heading [s] [0.5 .. 120]
    stuck_timeout_s: 3.0                # no admissible rollout this long starts a recovery [s] [0.1 .. 600]
    recovery_duration_s: 6.0            # turn in place this long, then replan [s] [0.1 .. 600]
    mode: "3d"                          # 2d: A* on /costmap; 3d: A* on the voxels of /voxel_map, /plan with z = -depth
    resolution_m: 0.25                  # 3-D: voxel size, as the mapper's [m] [0.01 .. 10]
    x_min: -2.5                         # 3-D: scene bounds, west edge [m] in map
    y_min: -2.5                         # 3-D: scene bounds, south edge [m] in map
    x_max: 22.5                         # 3-D: scene bounds, east edge [m] in map
    y_max: 22.5                         # 3-D: scene bounds, north edge [m] in map
    window_size_m: 50.0                 # 3-D: the map the planner works on is a window of this side centred on the vehicle when the bounds are larger, moved by whole coarse cells; 0: the whole bounds [m] [0 .. 10000]
    coarse_resolution_m: 1.0            # 3-D: cell of the coarse layer kept over the whole mission (sparse tiles), and the step the window moves by; a whole number of cells [m] [0.05 .. 100]
    depth_max_m: 20.0                   # 3-D: the voxel grid spans depths [0, this] [m] [0.1 .. 11000]
    min_depth_m: 1.0                    # 3-D: paths stay at least this deep [m] [0 .. 11000]
    vertical_weight: 2.0                # 3-D: a vertical metre costs this many horizontal ones [0.1 .. 100]
    max_depth_rate_mps: 0.4             # 3-D: rollouts change depth at most this fast (the regulator's setpoint rate) [m/s] [0.01 .. 10]
    soft_cost_distance_m: 1.0           # 3-D: soft cost decays over this distance beyond the passing distance [m]; 0 = off [0 .. 100]
    seabed_confirm_readings: 5          # 3-D: the seabed bound moves to the median of this many consecutive valid /altitude readings [readings] [1 .. 100]
    coarse_replace_radius_m: 15.0       # 3-D, rolling window: coarse cells within this horizontal distance of the vehicle take what the window holds (the sonar sees them); farther ones only gain its obstacles [m] [0 .. 10000]
    altimeter_frame: base_link          # 3-D: frame of /altitude (the altimeter looks straight down from the vehicle); a reading in another frame is dropped
