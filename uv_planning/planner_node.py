"""``planner``: A* on the costmap, then the dynamic window, for the regulator to follow.

Subscribes ``/costmap``, ``/odom``, ``/goal_pose``; publishes ``/plan`` (the A* path, transient
local, on change), ``/local_plan`` (the DWA path at ``control_rate_hz``; empty = stop) and
``/diagnostics``.  The behaviour is :class:`uv_planning.navigator.Navigator`'s; this node turns
messages and parameters into its calls and its outputs into messages.

A* runs on costmap events, at the pose interpolated at the costmap's stamp (a costmap waits up to
``pose_wait_s`` for odometry to reach its stamp), with the replanning clock read from those stamps:
the plans are a function of the messages, not of when they arrive, so replaying a bag's ``/scan``
and ``/odom`` through a fresh mapper and planner gives the recorded ``/plan`` again.  A goal stamped
after the newest costmap is planned on the next one; an older goal (or one stamped 0) at once.
Without a costmap for ``costmap_timeout_s``: a static map (published once) is replanned on by the
control timer; a mapper that was publishing and stopped makes the vehicle stop (``navigator``).

Malformed input is dropped with a throttled warning and counted in ``/diagnostics``: a costmap of
zero, negative or NaN resolution, NaN origin, rotated, or not in ``map``; a goal not in ``map`` or not
finite.  A costmap of another size, resolution or origin is planned on anew.  Parameter changes are
validated before they are accepted (an unknown heuristic is refused with the reason); ``goal_x``,
``goal_y`` are read-only (start-up only).

``/goal_pose`` is subscribed twice: volatile (RViz's goal tool, any publisher) and transient local,
so that a mission publisher that latches its goal gives a planner started — or restarted — after
it the goal again.  Each goal comes in on both subscriptions from a latching publisher; the second
is the same goal and changes nothing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.event_handler import SubscriptionEventCallbacks
from sensor_msgs.msg import PointCloud2, Range

from uv_common import ros as rc
from uv_common.messages import path_bytes
from uv_common.stamp_sync import StampQueue
from uv_planning import astar as A
from uv_planning.conversions import read_grid
from uv_planning.dwa import DwaConfig
from uv_planning.grid import GridSpec
from uv_planning.kernels import warm_kernels
from uv_planning.mapping import PoseHistory
from uv_planning.navigator import Navigator, NavigatorConfig, NavOutput, Pose
from uv_planning.navigator3d import Navigator3D, Pose3D, nav3d_config
from uv_planning.voxel_mapping_node import PoseHistory3D, cloud_xyz

MAX_PENDING_COSTMAPS = 50     # costmaps waiting for odometry

PARAMS = [
    rc.Param('heuristic', 'octile', 'A* heuristic', choices=('octile', 'euclidean', 'paper', 'dijkstra')),
    rc.Param('allow_corner_cutting', False, 'let diagonal steps cut the corner of a blocked cell'),
    rc.Param('unknown_cost', 1.0, 'step-cost multiplier of unknown cells (1 = free)', 1.0, 100.0),
    rc.Param('soft_cost_weight', 5.0, 'step-cost multiplier added at soft cost 97', 0.0, 100.0),
    rc.Param('escape_penalty', 50.0, 'step-cost multiplier inside a virtual obstacle when the '
             'vehicle must leave it', 1.0, 1e6),
    rc.Param('goal_tolerance_m', 0.5, 'goal reached within this distance [m] ...', 0.01, 100.0),
    rc.Param('goal_settle_speed_mps', 0.1, '... and below this speed [m/s]', 0.0, 10.0),
    rc.Param('max_expansions', 5_000_000, 'A* expansion budget (then Timeout)', 1, 2**31 - 1),
    rc.Param('planning_margin_m', 0.3, 'A* also keeps this far beyond the passing distance from '
             'sensed obstacles [m]', 0.0, 10.0),
    rc.Param('goal_x', math.nan, 'goal at start-up, east [m] in map (NaN = wait for /goal_pose)',
             read_only=True),
    rc.Param('goal_y', math.nan, 'goal at start-up, north [m] in map (NaN = wait for /goal_pose)',
             read_only=True),
    rc.Param('depth_m', 2.0, 'depth of the published paths [m], positive down', 0.0, 11000.0),
    rc.Param('replan_rate_hz', 1.0, 'periodic replanning at most this often [Hz]; 0 = off',
             0.0, 100.0),
    rc.Param('replan_deviation_m', 1.0, 'replan when farther than this from the path [m]',
             0.01, 100.0),
    rc.Param('switch_margin', 0.1, 'a periodic plan must be this fraction cheaper to replace the '
             'path', 0.0, 1.0),
    rc.Param('pose_wait_s', 1.0, 'a costmap stamped at most this far ahead of the odometry waits '
             'for it [s]', 0.0, 10.0),
    rc.Param('costmap_timeout_s', 2.0, 'without a /costmap this long: stop if the mapper was '
             'publishing, else (a static map) replan on the control timer [s]', 0.1, 3600.0),
    rc.Param('odom_timeout_s', 1.0, 'without /odom this long: stop [s]', 0.01, 3600.0),
    rc.Param('control_rate_hz', 10.0, '/local_plan rate [Hz]', 0.1, 100.0),
    rc.Param('max_speed_mps', 1.0, 'DWA speed limit [m/s]', 0.01, 10.0),
    rc.Param('max_yaw_rate_radps', 0.8, 'DWA yaw-rate limit [rad/s]', 0.01, 10.0),
    rc.Param('accel_mps2', 0.5, 'DWA surge acceleration [m/s²]', 0.01, 10.0),
    rc.Param('yaw_accel_radps2', 2.0, 'DWA yaw acceleration [rad/s²]', 0.01, 100.0),
    rc.Param('predict_time_s', 3.0, 'DWA rollout horizon [s]', 0.1, 30.0),
    rc.Param('rollout_dt_s', 0.1, 'DWA rollout step [s]', 0.01, 1.0),
    rc.Param('v_samples', 21, 'DWA speed samples', 1, 200),
    rc.Param('w_samples', 41, 'DWA yaw-rate samples', 1, 400),
    rc.Param('passing_distance_m', 2.0, 'no rollout passes a sensed obstacle closer [m]',
             0.0, 100.0),
    rc.Param('clearance_margin_m', 0.15, 'added to the passing distance for rollouts [m]',
             0.0, 10.0),
    rc.Param('lookahead_m', 2.0, 'DWA lookahead along the A* path [m]', 0.1, 50.0),
    rc.Param('weight_clearance', 0.5, 'DWA critic weight (0 = off)', 0.0, 100.0),
    rc.Param('weight_path_distance', 3.0, 'DWA critic weight (0 = off)', 0.0, 100.0),
    rc.Param('weight_heading', 0.6, 'DWA critic weight (0 = off)', 0.0, 100.0),
    rc.Param('weight_speed', 0.4, 'DWA critic weight (0 = off)', 0.0, 100.0),
    rc.Param('weight_progress', 1.0, 'DWA critic weight (0 = off)', 0.0, 100.0),
    rc.Param('stuck_timeout_s', 3.0, 'no admissible rollout this long starts a recovery [s]',
             0.1, 600.0),
    rc.Param('recovery_duration_s', 6.0, 'turn in place this long, then replan [s]', 0.1, 600.0),
    rc.Param('mode', '2d', '2d: A* on /costmap; 3d: A* on the voxels of /voxel_map, /plan with z = -depth',
             choices=('2d', '3d'), read_only=True),
    rc.Param('resolution_m', 0.25, '3-D: voxel size, as the mapper\'s [m]', 0.01, 10.0, read_only=True),
    rc.Param('x_min', -2.5, '3-D: scene bounds, west edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('y_min', -2.5, '3-D: scene bounds, south edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('x_max', 22.5, '3-D: scene bounds, east edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('y_max', 22.5, '3-D: scene bounds, north edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('depth_max_m', 20.0, '3-D: the voxel grid spans depths [0, this] [m]', 0.1, 11000.0, read_only=True),
    rc.Param('min_depth_m', 1.0, '3-D: paths stay at least this deep [m]', 0.0, 11000.0),
    rc.Param('vertical_weight', 2.0, '3-D: a vertical metre costs this many horizontal ones', 0.1, 100.0),
    rc.Param('max_depth_rate_mps', 0.4, '3-D: rollouts change depth at most this fast (the regulator\'s '
             'setpoint rate) [m/s]', 0.01, 10.0),
    rc.Param('soft_cost_distance_m', 1.0, '3-D: soft cost decays over this distance beyond the passing '
             'distance [m]; 0 = off', 0.0, 100.0),
]


def navigator_config(p: dict[str, Any]) -> NavigatorConfig:
    """The navigator's configuration from parameter values.

    Raises:
        ValueError: a value the navigator refuses (an unknown heuristic).
    """
    astar = A.AStarConfig(
        heuristic=p['heuristic'], allow_corner_cutting=p['allow_corner_cutting'],
        unknown_cost=p['unknown_cost'], soft_cost_weight=p['soft_cost_weight'],
        escape_penalty=p['escape_penalty'], goal_tolerance_m=p['goal_tolerance_m'],
        max_expansions=p['max_expansions'])
    dwa = DwaConfig(
        max_speed_mps=p['max_speed_mps'], max_yaw_rate_radps=p['max_yaw_rate_radps'],
        accel_mps2=p['accel_mps2'], yaw_accel_radps2=p['yaw_accel_radps2'],
        control_period_s=1.0 / p['control_rate_hz'], predict_time_s=p['predict_time_s'],
        rollout_dt_s=p['rollout_dt_s'], v_samples=p['v_samples'], w_samples=p['w_samples'],
        passing_distance_m=p['passing_distance_m'], clearance_margin_m=p['clearance_margin_m'],
        lookahead_m=p['lookahead_m'],
        weights={k: p[f'weight_{k}'] for k in ('clearance', 'path_distance', 'heading', 'speed', 'progress')})
    return NavigatorConfig(
        astar=astar, dwa=dwa, replan_rate_hz=p['replan_rate_hz'], replan_deviation_m=p['replan_deviation_m'],
        switch_margin=p['switch_margin'], goal_tolerance_m=p['goal_tolerance_m'],
        goal_settle_speed_mps=p['goal_settle_speed_mps'], planning_margin_m=p['planning_margin_m'],
        costmap_timeout_s=p['costmap_timeout_s'], odom_timeout_s=p['odom_timeout_s'],
        stuck_timeout_s=p['stuck_timeout_s'], recovery_duration_s=p['recovery_duration_s'])


class PlannerNode(rc.GuardedNode):
    """Messages and parameters in, :class:`Navigator` calls, messages out."""

    def __init__(self, **kwargs) -> None:
        super().__init__('planner', **kwargs)
        rc.declare_parameters(self, PARAMS, [rc.builds(navigator_config)])
        self.p = rc.parameter_values(self, PARAMS)
        self.mode3d = self.p['mode'] == '3d'
        warm_kernels(self.mode3d)               # compiled (or loaded) now, not at the first plan
        self.nav = Navigator3D(navigator_config(self.p), nav3d_config(self.p)) if self.mode3d \
            else Navigator(navigator_config(self.p))
        self.poses3d = PoseHistory3D()
        self.pose: Pose | None = None
        self.poses = PoseHistory()
        self.pending_costmaps: StampQueue[tuple[np.ndarray, GridSpec]] = StampQueue(
            MAX_PENDING_COSTMAPS, self.p['pose_wait_s'])
        self.dropped = {'costmap': 0, 'goal': 0}
        self.plan_pub = self.create_publisher(Path, '/plan', rc.LATCHED)
        self.local_pub = self.create_publisher(Path, '/local_plan', rc.RELIABLE_1)
        self.diag_pub = self.create_publisher(rc.DiagnosticArray, '/diagnostics', rc.RELIABLE_10)
        if self.mode3d:
            self.create_subscription(PointCloud2, '/voxel_map', self.on_voxel_map, rc.LATCHED)
            self.create_subscription(Range, '/altitude', self.on_altitude, rc.SENSOR)
        else:
            self.create_subscription(OccupancyGrid, '/costmap', self.on_costmap, rc.LATCHED, raw=True)
        # /odom is read when the planner computes (control tick, new map, goal), not on each message.
        self.odom_in = self.create_polled_input(Odometry, '/odom', rc.RELIABLE_10, raw=True)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal, rc.RELIABLE_1)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal, rc.LATCHED,   # volatile publishers expected
                                 event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda _: None))
        self.timer = self.create_timer(1.0 / self.p['control_rate_hz'], self.control)
        self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
        self.add_post_set_parameters_callback(lambda _: self.apply_parameters())
        if math.isfinite(self.p['goal_x']) and math.isfinite(self.p['goal_y']):
            self.publish(self.nav.set_goal(self.p['goal_x'], self.p['goal_y']))
        self.get_logger().info(f'A* heuristic {self.p["heuristic"]}, passing distance '
                               f'{self.p["passing_distance_m"]:g} m, replanning at '
                               f'{self.p["replan_rate_hz"]:g} Hz')

    def apply_parameters(self) -> None:
        """Changed parameters (already validated) to the navigator, the queue and the timer."""
        rate = self.p['control_rate_hz']
        self.p = rc.parameter_values(self, PARAMS)
        if self.mode3d:
            self.nav.configure(navigator_config(self.p), nav3d_config(self.p))
        else:
            self.nav.configure(navigator_config(self.p))
        self.pending_costmaps.max_wait_s = self.p['pose_wait_s']
        if self.p['control_rate_hz'] != rate:
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(1.0 / self.p['control_rate_hz'], self.control)

    def now_s(self) -> float:
        """Node time [s] (sim time under use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    # ---- inputs -----------------------------------------------------------------------------

    def take_odom(self) -> None:
        """The /odom messages that arrived since the last look, in order."""
        for msg in self.odom_in.take_all(self.polled_until_ns()):
            self.on_odom(msg)

    def on_goal(self, msg: PoseStamped) -> None:
        """``/goal_pose`` in frame map."""
        self.take_odom()
        p = msg.pose.position
        if msg.header.frame_id != 'map' or not rc.all_finite(p.x, p.y):
            self.dropped['goal'] += 1
            self.get_logger().warning(f'dropping /goal_pose: frame "{msg.header.frame_id}" (want '
                                      f'"map") or non-finite position', throttle_duration_sec=5.0)
            return
        xy = (self.pose.x, self.pose.y) if self.pose is not None else None
        if self.mode3d:
            xyz = (self.pose.x, self.pose.y, -self.pose.depth_m) if self.pose is not None else None
            self.publish(self.nav.set_goal3d(p.x, p.y, p.z, rc.stamp_to_sec(msg.header.stamp), xyz))
            return
        self.publish(self.nav.set_goal(p.x, p.y, rc.stamp_to_sec(msg.header.stamp), xy))

    def on_altitude(self, msg: Range) -> None:
        """3-D: the altimeter's distance to the seabed below, which bounds how deep paths go."""
        self.take_odom()
        if self.pose is not None and self.mode3d:
            self.nav.observe_altitude(self.pose.depth_m, float(msg.range))

    def on_odom(self, msg: Odometry | bytes) -> None:
        """Vehicle pose and body velocity; costmaps waiting for this pose are planned on."""
        o = rc.read_odometry(self, msg)
        if o is None:
            return
        if self.mode3d:
            self.pose = Pose3D(o.x, o.y, o.yaw, o.surge_mps, o.yaw_rate_radps, self.now_s(), depth_m=-o.z)
            self.nav.update_depth(-o.z)
            self.poses3d.add(o.t_s, np.array([o.x, o.y, o.z]), np.array([0.0, 0.0, 0.0, 1.0]))
        else:
            self.pose = Pose(o.x, o.y, o.yaw, o.surge_mps, o.yaw_rate_radps, self.now_s())
        self.poses.add(o.t_s, o.x, o.y, o.yaw)
        self.take_costmaps()

    def on_costmap(self, msg: OccupancyGrid | bytes) -> None:
        """A new costmap (a message, or its bytes: read without rclpy's message objects): queued
        until odometry reaches its stamp (see the module docstring).
        """
        self.take_odom()
        try:
            frame, stamp_s, values, spec = read_grid(msg)
            if frame != 'map':
                raise ValueError(f'frame "{frame}" (want "map")')
        except ValueError as exc:
            self.dropped['costmap'] += 1
            self.get_logger().warning(f'dropping /costmap: {exc}', throttle_duration_sec=5.0)
            return
        self.pending_costmaps.push(stamp_s, (values, spec))
        if self.poses.latest_s is None:
            self.pending_costmaps.keep_newest()            # no pose yet: only the newest matters
        self.take_costmaps()

    def on_voxel_map(self, msg: PointCloud2) -> None:
        """A new ``/voxel_map``: queued until odometry reaches its stamp, as a costmap."""
        self.take_odom()
        try:
            if msg.header.frame_id != 'map':
                raise ValueError(f'frame "{msg.header.frame_id}" (want "map")')
            centres = cloud_xyz(msg)
        except ValueError as exc:
            self.dropped['costmap'] += 1
            self.get_logger().warning(f'dropping /voxel_map: {exc}', throttle_duration_sec=5.0)
            return
        self.pending_costmaps.push(rc.stamp_to_sec(msg.header.stamp), (centres, None))
        if self.poses.latest_s is None:
            self.pending_costmaps.keep_newest()
        self.take_costmaps()

    def take_costmaps(self) -> None:
        """Plan on each queued costmap whose pose is known: interpolated at its stamp, or the
        latest one when the stamp is older than the odometry kept or far ahead of it (clocks that
        disagree, a map stamped 0).
        """
        for stamp_s, (values, spec), caught_up in self.pending_costmaps.pop_ready(self.poses.latest_s):
            pose = self.poses.at(stamp_s, 0.0) if caught_up else None
            if self.mode3d:
                at = self.poses3d.at(stamp_s, 0.0) if caught_up else None
                self.nav.update_depth(-at[0][2] if at is not None else self.pose.depth_m)
                self.nav.take_voxel_map(stamp_s, values, self.now_s())
                self.publish(self.nav.replan(stamp_s, pose[:2] if pose is not None else (self.pose.x, self.pose.y)))
                self.nav.update_depth(self.pose.depth_m)
                continue
            self.nav.take_costmap(stamp_s, values, spec, self.now_s())
            self.publish(self.nav.replan(stamp_s, pose[:2] if pose is not None else (self.pose.x, self.pose.y)))

    def control(self) -> None:
        """Each control period: one navigator step → /local_plan."""
        self.take_odom()
        self.publish(self.nav.step(self.now_s(), self.pose))

    # ---- outputs ----------------------------------------------------------------------------

    def publish(self, out: NavOutput) -> None:
        """Log the navigator's events; publish its /plan, /local_plan and diagnostics if due."""
        log = self.get_logger()
        for e in out.events:                               # one call site per severity (rclpy)
            if e.level == 'debug':
                log.debug(e.text)
            elif e.level == 'info':
                log.info(e.text)
            elif e.level == 'warning':
                log.warning(e.text)
            else:
                log.error(e.text)
        if out.plan is not None:
            self.publish_path(self.plan_pub, out.plan)
        if out.local is not None:
            self.publish_path(self.local_pub, out.local)
        if out.diagnostics:
            self.publish_diagnostics()

    def publish_path(self, pub: Any, pts: np.ndarray) -> None:
        """A path at the planning depth, or (3-D) with its own z (an empty /local_plan = stop and hold depth)."""
        if pts.ndim == 2 and pts.shape[1] == 3:
            pub.publish(path_bytes(pts, 'map', self.get_clock().now().to_msg()))
            return
        z = np.full((len(pts), 1), -self.p['depth_m'])
        pub.publish(path_bytes(np.hstack([pts, z]), 'map', self.get_clock().now().to_msg()))

    def publish_diagnostics(self) -> None:
        """The navigator's state and statistics, and the inputs dropped."""
        level, text, values = self.nav.status()
        self.diag_pub.publish(rc.diagnostic_array(self, [rc.status(
            self, {'ok': rc.OK, 'warn': rc.WARN, 'error': rc.ERROR}[level], text, **values,
            dropped_costmaps=self.dropped['costmap'], dropped_goals=self.dropped['goal'],
            callback_errors=self.callback_errors)]))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation planner``."""
    rc.exit_with(rc.spin_main(lambda: PlannerNode(), args, fatal=(ValueError,), name='planner'))
