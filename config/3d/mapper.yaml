# mapper, 3-D: the log-odds voxel map from /sonar/points (interfaces.md, "Three dimensions").
#   ros2 run uv_navigation mapper --ros-args --params-file config/3d/mapper.yaml
# run_scenario sets the bounds and depth_max_m from the scene.
mapper:
  ros__parameters:
    use_sim_time: false            # true when vehicle_sim owns /clock
    resolution_m: 0.25                  # cell size [m] [0.01 .. 10]
    x_min: -2.5                         # scene bounds, west edge [m] in map [-100000 .. 100000]
    y_min: -2.5                         # scene bounds, south edge [m] in map [-100000 .. 100000]
    x_max: 22.5                         # scene bounds, east edge [m] in map [-100000 .. 100000]
    y_max: 22.5                         # scene bounds, north edge [m] in map [-100000 .. 100000]
    window_size_m: 50.0                 # the map the planner works on is a window of this side centred on the vehicle when the bounds are larger, moved by whole coarse cells; 0: the whole bounds [m] [0 .. 10000]
    coarse_resolution_m: 1.0            # cell of the coarse layer kept over the whole mission (sparse tiles), and the step the window moves by; a whole number of cells [m] [0.05 .. 100]
    passing_distance_m: 2.0             # minimum passing distance: closer cells are virtual obstacles [m] [0 .. 100]
    soft_cost_distance_m: 1.0           # soft cost decays over this distance beyond the passing distance [m]; 0 = off [0 .. 100]
    log_odds_hit: 0.85                  # log-odds added at a return [0.01 .. 10]
    log_odds_miss: -0.4                 # log-odds added where a beam passes [-10 .. -0.01]
    log_odds_min: -2.0                  # log-odds clamp, low [-100 .. 0]
    log_odds_max: 3.5                   # log-odds clamp, high [0 .. 100]
    occupied_threshold: 1.2             # log-odds above which a cell is occupied [0 .. 100]
    free_threshold: -0.3                # log-odds below which a cell is free [-100 .. 0]
    visit_cell_size_m: 1.0              # size of the cells whose entries are counted [m] [0.05 .. 100]
    visit_mark_threshold: 3             # entries that mark a cell (paper: "several"); 0 = off [0 .. 1000]
    decay_time_constant_s: 10.0         # occupied cells not confirmed static decay: log-odds times exp(-dt / this) [s]; 0 = off [0 .. 100000]
    # 3-D: the sonar's 64 x 16 beams sample a wall sparsely (0.4 m x 0.9 m apart at 13 m), so a wall
    # voxel is often hit in only two or three pings: 0.4 s (two pings apart at 5 Hz) keeps 98 % of
    # them static (bench/bench_decay.py), where 1 s would let a fifth of a wall decay behind the vehicle.
    static_confirm_s: 0.4               # a cell hit by returns not flagged moving over at least this long is static: it never decays, only beams clear it [s] [0 .. 3600]
    log_odds_hit_moving: 0.85           # log-odds added at a return flagged moving (its cell stays transient and decays); 0 = such returns mark nothing [0 .. 10]
    publish_rate_hz: 2.0                # /map and /costmap at least this often (of scan time), and after every scan that changes the occupancy [Hz] [0.01 .. 100]
    pose_tolerance_s: 0.2               # a scan without odometry this close to its stamp is dropped [s] [0 .. 10]
    # Tracker of moving obstacles (uv_planning/tracker.py): /obstacles and /obstacles/markers.
    track_moving_obstacles: true        # track returns the static map does not hold, publish /obstacles, and keep the moving ones out of the static map
    cluster_distance_m: 0.5             # returns closer than this are one cluster [m] [0.01 .. 10]
    cluster_angle_deg: 10.0             # and returns closer than this angle seen from the sensor (a sparse sensor's neighbouring beams far away) [deg] [0 .. 45]
    min_points: 2                       # returns a cluster needs to be tracked [1 .. 10000]
    max_size_m: 12.0                    # a cluster wider than this (a wall) is not tracked [m] [0.1 .. 1000]
    max_static_fraction: 0.5            # a cluster with more of its returns in static occupied cells is part of the static map, not tracked [0 .. 1]
    gate_m: 1.5                         # a cluster farther than this from a track's prediction is not its measurement [m] [0.01 .. 100]
    confirm_hits: 4                     # readings that confirm a track [1 .. 1000]
    max_coast_s: 2.0                    # a confirmed track unseen this long ends [s] [0 .. 3600]
    tentative_coast_s: 0.5              # a tentative track unseen this long ends [s] [0 .. 3600]
    accel_noise_mps2: 0.3               # process noise: white acceleration σ of the constant-velocity filter [m/s²] [0.0001 .. 100]
    measurement_noise_m: 0.1            # measurement noise σ of a cluster centre [m] [0.0001 .. 100]
    initial_speed_sigma_mps: 1.0        # σ of a new track's velocity [m/s] [0.001 .. 100]
    min_speed_mps: 0.15                 # a confirmed track faster than this (and than twice its speed σ) is moving; one below half of it stands still [m/s] [0 .. 100]
    near_side_correction: false         # measure a round cluster's centre by a circle (3-D: sphere) fit, not its centroid (which lies on the side the sensor sees)
    fit_tolerance_m: 0.05               # RMS residual up to which a circle (sphere) fit is the cluster's centre [m] [0 .. 10]
    # 3-D: the return's own voxel only (0.25 m voxels; the sparse sonar seldom passes the voxel behind a surface).
    # A share of 0.5 left fewer false tracks on round solids and seabeds but proved the same-depth vehicle too late.
    motion_evidence: 0.15               # a track may be moving only once the running share of its returns that came into space the map held free (or of its old returns now vacated) reaches this; 0 = every track may [0 .. 1]
    free_depth_m: 0.0                   # such a return's cell and the one this far beyond it along the beam were free (a surface's own cells and noise are not) [m] [0 .. 10]
    vacated_after_s: 1.5                # a track's returns this old count as vacated when the map now holds them (to free_depth_m) free [s] [0.05 .. 60]
    unproven_flag_s: 3.0                # a track not yet seen moving keeps its returns out of the static map this long from its start, then they confirm static like any wall's [s] [0 .. 600]
    # 3-D: a track is moving only once its centres' velocity is also steady over two 0.8 s windows (the sonar's
    # grazing beams let a round solid's limb or a sloping seabed return into voxels held free; their centroid jumps).
    motion_window_s: 0.8                 # and (3-D) once straight-line fits to its cluster centres over the last two windows this long give agreeing velocities (a static surface's centroid jumps and slides with the view); 0 = not asked [s] [0 .. 10]
    motion_agreement: 0.5               # the two windows' velocities agree when they differ by less than this share of the faster plus motion_agreement_mps, and both exceed min_speed_mps [0 .. 10]
    motion_agreement_mps: 0.1           # the absolute part of that difference [m/s] [0 .. 10]
    motion_agreeing_readings: 2         # readings in a row whose windows agree [1 .. 1000]
    sensor_motion_share: 0.3            # and whose velocity differs from that of its point fixed in the sensor's frame (the footprint of the fan's edge on a seabed moves with the sensor) by more than this share of it plus motion_agreement_mps [0 .. 10]
    mode: "3d"                          # 2d: the grid from /scan; 3d: the voxel map from /sonar/points, /voxel_map, and /map and /costmap as the layer at the vehicle's depth
    depth_max_m: 20.0                   # 3-D: the voxel map spans depths [0, this] [m] [0.1 .. 11000]
    sonar_range_max_m: 20.0             # 3-D: returns farther than this clear up to it and mark nothing [m] [0.1 .. 1000]
