# regulator, 3-D: as config/regulator.yaml; the depth setpoint follows the path's z (use_path_depth).
#   ros2 run uv_navigation regulator --ros-args --params-file config/3d/regulator.yaml
regulator:
  ros__parameters:
    use_sim_time: false            # true when vehicle_sim owns /clock
    control_rate_hz: 20.0               # regulator rate [Hz]; T of eqs. 5–7 is the measured period [1 .. 1000]
    v_max_mps: 1.0                      # V_max of eq. 8 [m/s] [0.01 .. 10]
    lookahead_m: 1.5                    # distance along the path to the point steered at [m] [0.05 .. 50]
    arrival_radius_m: 0.25              # brake and hold inside this distance of the final point [m] [0 .. 10]
    slowdown_a_per_m: 3.0               # a of eq. 9: sigmoid steepness [1/m] [0.01 .. 100]
    slowdown_b: 1.5                     # b of eq. 9: speed halves at b/a metres from the final point [0 .. 100]
    surge_kp: 40.0                      # k_p1 of eq. 5: surge P gain [N/(m/s)] [0 .. 100000]
    surge_kd: 0.0                       # k_d1 of eq. 5: surge D gain [N/(m/s²)] [0 .. 100000]
    depth_kp: 20.0                      # k_p2 of eq. 6: depth P gain [N/m] [0 .. 100000]
    depth_kd: 30.0                      # k_d2 of eq. 6: depth D gain [N/(m/s)] [0 .. 100000]
    yaw_kp: 8.0                         # k_p3 of eq. 7: yaw P gain [N·m/rad] [0 .. 100000]
    yaw_kd: 3.0                         # k_d3 of eq. 7: yaw D gain [N·m/(rad/s)] [0 .. 100000]
    derivative_filter_s: 0.1            # first-order filter on the D-components [s]; 0 = none [0 .. 10]
    depth_m: 2.0                        # depth held before the first path and when a path has no depth [m] [0 .. 11000]
    use_path_depth: true                # hold the depth of the path at the lookahead point (z = −depth)
    max_rpm: 2500.0                     # thruster limit [rev/min] [1 .. 100000]
    thrust_coeff_n_per_rpm2: 3.5e-06    # b in thrust = b n |n| [N/rpm²] [1e-12 .. 1]
    net_weight_n: -2.0                  # W − B [N] (negative = positively buoyant) [-100000 .. 100000]
    surge_drag_linear: 4.03             # surge drag −X_u [N/(m/s)] [0 .. 100000]
    surge_drag_quadratic: 18.18         # surge drag −X_u|u| [N/(m/s)²] [0 .. 100000]
    thruster_arm_m: 0.2                 # lateral offset of each horizontal thruster [m] [0.01 .. 10]
    odom_timeout_s: 0.5                 # stop the thrusters after this long without /odom [s] [0.01 .. 60]
    plan_timeout_s: 1.0                 # stop the thrusters after this long without /local_plan [s] [0.01 .. 60]
    watchdog_timeout_s: 1.0             # under sim time: stop the horizontal thrusters after this long of wall time without /odom (a dead clock owner stops sim-time timers; on the system clock odom_timeout_s does it) [s] [0.05 .. 60]
    max_depth_rate_mps: 0.4             # the depth setpoint follows the path at most this fast [m/s] [0.01 .. 10]
    hold_yaw_kp: 2.0                    # holding (stop): yaw P gain [N·m/rad] [0 .. 100000]
    hold_yaw_kd: 2.0                    # holding (stop): yaw D gain [N·m/(rad/s)] [0 .. 100000]
    hold_gain_speed_mps: 0.05           # a stop steers the yaw with the hold gains once the surge speed is below this (until the next path) [m/s] [0 .. 10]
    hold_speed_mps: 0.03                # holding: horizontal thrusters off below this surge speed, yaw settled (on again above twice it) [m/s] [0 .. 10]
    hold_yaw_rad: 0.02                  # holding: the yaw error counted as settled (on again above twice it) [rad] [0 .. 3.2]
    hold_yaw_rate_radps: 0.02           # holding: the yaw rate counted as settled (on again above twice it) [rad/s] [0 .. 10]
    stale_stop_all: false               # on stale inputs stop the vertical thruster too
