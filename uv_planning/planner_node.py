"""``planner``: A* on the map, then the dynamic window, for the regulator to follow.

Subscribes the map — ``/costmap`` (``mode`` 2d), or ``/voxel_map`` and ``/altitude`` (3d) —,
``/odom``, ``/goal_pose``, ``/obstacles`` (the tracks of moving obstacles, ``moving``);
publishes ``/plan`` (the A* path, transient local, on change),
``/local_plan`` (the DWA path at ``control_rate_hz``; empty = stop), ``/speed_limit`` (its
``max_speed_mps``, transient local, at start and on change: the regulator moves no faster, so the
speed the user sets here is the vehicle's) and ``/diagnostics``
(:class:`uv_common.status.PlannerStatus`).  The behaviour is
:class:`uv_planning.navigator.Navigator`'s, built from the parts of the mode, chosen once
(``planner_setup.build_navigator``); this node turns messages and parameters into its calls and
its outputs into messages.  Its parameters are those of the config classes (their one home) and
its own.

A* runs on map events, at the pose interpolated at the map's stamp (a map waits up to
``pose_wait_s`` for odometry to reach its stamp), with the replanning clock read from those stamps:
the plans are a function of the messages, not of when they arrive, so replaying a bag's ``/scan``
and ``/odom`` through a fresh mapper and planner gives the recorded ``/plan`` again.  A goal stamped
after the newest costmap is planned on the next one; an older goal (or one stamped 0) at once.
Without a costmap for ``costmap_timeout_s``: a static map (published once) is replanned on by the
control timer; a mapper that was publishing and stopped makes the vehicle stop (``navigator``).

Malformed input is dropped with a throttled warning and counted in ``/diagnostics``: a costmap of
zero, negative or NaN resolution, NaN origin, rotated, or not in ``map``; a ``/voxel_map`` not in
``map`` or with a point not finite; a goal not in ``map``; an ``/altitude`` that breaks REP-117 or
is not in ``altimeter_frame`` (``dropped_altitudes``); an ``/obstacles`` message that
``track_messages.tracks_from_msg`` refuses (``dropped_obstacles``).  A goal the system cannot honour (not finite,
off the map, beyond the depth limits) is refused (``navigator``: ``goal_refused``, ``refused_goals``).
``/odom`` is read from a bounded queue (:data:`ODOM_QUEUE`, oldest lost first): a look that finds it
full is counted (``odom_queue_full``) with a throttled warning.  A costmap of another size,
resolution or origin is planned on anew.  Parameter changes are
validated before they are accepted (an unknown heuristic is refused with the reason); ``goal_x``,
``goal_y`` are read-only (start-up only).

Missions: the ``waypoints`` parameter (read at start-up; ``goal_x``, ``goal_y`` last if given) or
Nav2's actions, served as Nav2 does (:mod:`uv_planning.actions` holds the behaviour):
``/navigate_to_pose`` (``nav2_msgs/action/NavigateToPose``) and ``/follow_waypoints``
(``nav2_msgs/action/FollowWaypoints``).  Goals are accepted; one that cannot be flown ends aborted
with Nav2's error code and the reason; feedback at ``action_feedback_rate_hz``; a cancel stops the
vehicle, which holds its depth; a new goal (either action, or ``/goal_pose``) preempts the one
served, which ends aborted.  The execute callbacks are coroutines that wait on a future the
control timer (or the cancel) completes: nothing blocks the node's timers.

``/goal_pose`` is subscribed twice: volatile (RViz's goal tool, any publisher) and transient local,
so that a mission publisher that latches its goal gives a planner started — or restarted — after
it the goal again.  Each goal comes in on both subscriptions from a latching publisher; the second
is the same goal and changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped
from nav2_dynamic_msgs.msg import ObstacleArray
from nav2_msgs.action import FollowWaypoints, NavigateToPose
from nav2_msgs.msg import WaypointStatus
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.action import ActionServer, CancelResponse
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.task import Future
from sensor_msgs.msg import PointCloud2, Range
from std_msgs.msg import Float64

from uv_common import ros as rc
from uv_common.config import from_values
from uv_common.messages import path_bytes
from uv_common.status import PlannerStatus
from uv_common.transforms import stamp_to_sec
from uv_planning.actions import (
    ActionConfig,
    ActionKind,
    Feedback,
    GoalEnd,
    MissionActions,
    Outcome,
    waypoint_from_pose,
)
from uv_planning.conversions import cloud_xyz, read_grid
from uv_planning.grid_parts import GridMap
from uv_planning.kernels import warm_kernels
from uv_planning.mission import Waypoint, parse_waypoints
from uv_planning.navigator import NavOutput
from uv_planning.planner import Planner
from uv_planning.planner_setup import PARAMS, check_parameters
from uv_planning.track_messages import tracks_from_msg

ODOM_QUEUE = 200          # /odom messages kept between two looks (4 s of 50 Hz odometry)


class PlannerNode(rc.GuardedNode):
    """Messages and parameters in, :class:`Navigator` calls, messages out."""

    def __init__(self, **kwargs) -> None:
        super().__init__('planner', **kwargs)
        rc.declare_parameters(self, PARAMS, [rc.builds(check_parameters)])
        self.p = rc.parameter_values(self, PARAMS)
        mission = parse_waypoints(self.p['waypoints'])      # a bad one: one line, exit 2 (spin_main)
        warm_kernels(self.p['mode'] == '3d')    # compiled (or loaded) now, not at the first plan
        self.planner = Planner(self.p)
        self.dropped = {'costmap': 0, 'goal': 0, 'odom_full': 0, 'obstacles': 0}
        self.plan_pub = self.create_publisher(Path, '/plan', rc.LATCHED)
        self.local_pub = self.create_publisher(Path, '/local_plan', rc.RELIABLE_1)
        self.diag_pub = self.create_publisher(rc.DiagnosticArray, '/diagnostics', rc.RELIABLE_10)
        self.speed_pub = self.create_publisher(Float64, '/speed_limit', rc.LATCHED)
        self.speed_pub.publish(Float64(data=float(self.p['max_speed_mps'])))
        if self.p['mode'] == '3d':              # the map input of the parts chosen above
            self.create_subscription(PointCloud2, '/voxel_map', self.on_voxel_map, rc.LATCHED)
            self.create_subscription(Range, '/altitude', self.on_altitude, rc.SENSOR)
        else:
            self.create_subscription(OccupancyGrid, '/costmap', self.on_costmap, rc.LATCHED, raw=True)
        # /odom is read when the planner computes (control tick, new map, goal), not on each message.
        self.odom_in = self.create_polled_input(Odometry, '/odom', rc.RELIABLE_10, raw=True, depth=ODOM_QUEUE)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal, rc.RELIABLE_1)
        # Best effort: matches the tracker's publisher whatever its reliability (the newest counts).
        self.create_subscription(ObstacleArray, '/obstacles', self.on_obstacles, rc.SENSOR)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal, rc.LATCHED,   # volatile publishers expected
                                 event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda _: None))
        self.timer = self.create_timer(1.0 / self.p['control_rate_hz'], self.control)
        self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
        # Nav2's actions: the goal served and how it ends are MissionActions'; here only messages.
        self.actions = MissionActions(self.planner, from_values(ActionConfig, self.p))
        self.goal_handles: dict[bytes, tuple[Any, Future]] = {}
        self.nav_server = ActionServer(self, NavigateToPose, '/navigate_to_pose', self.execute_navigate,
                                       cancel_callback=self.on_cancel)
        self.waypoints_server = ActionServer(self, FollowWaypoints, '/follow_waypoints', self.execute_waypoints,
                                             cancel_callback=self.on_cancel)
        self.feedback_timer = self.create_timer(1.0 / self.p['action_feedback_rate_hz'], self.publish_feedback)
        self.add_post_set_parameters_callback(lambda _: self.apply_parameters())
        goal_given = not (math.isnan(self.p['goal_x']) and math.isnan(self.p['goal_y']))   # NaN, NaN: none yet
        if mission:
            if goal_given:
                mission.append(Waypoint(self.p['goal_x'], self.p['goal_y']))
            self.publish(self.planner.start_mission(mission))
        elif goal_given:                                    # a goal alone (one not finite: refused, a warning)
            self.publish(self.planner.goal(self.p['goal_x'], self.p['goal_y'], 0.0, 0.0))
        self.get_logger().info(f'A* heuristic {self.p["heuristic"]}, passing distance '
                               f'{self.p["passing_distance_m"]:g} m, replanning at '
                               f'{self.p["replan_rate_hz"]:g} Hz')

    def apply_parameters(self) -> None:
        """Changed parameters (already validated) to the navigator, the queue and the timer."""
        rate = self.p['control_rate_hz']
        self.p = rc.parameter_values(self, PARAMS)
        self.planner.configure(self.p)
        self.actions.cfg = from_values(ActionConfig, self.p)
        self.speed_pub.publish(Float64(data=float(self.p['max_speed_mps'])))
        if self.p['control_rate_hz'] != rate:
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(1.0 / self.p['control_rate_hz'], self.control)
        if self.feedback_timer.timer_period_ns != int(1e9 / self.p['action_feedback_rate_hz']):
            self.destroy_timer(self.feedback_timer)
            self.feedback_timer = self.create_timer(1.0 / self.p['action_feedback_rate_hz'], self.publish_feedback)

    def now_s(self) -> float:
        """Node time [s] (sim time under use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    # ---- inputs -----------------------------------------------------------------------------

    def take_odom(self) -> None:
        """The /odom messages that arrived since the last look, in order (a full queue: counted)."""
        msgs = self.odom_in.take_all(self.polled_until_ns())
        if len(msgs) >= ODOM_QUEUE:
            self.dropped['odom_full'] += 1
            self.get_logger().warning(f'/odom faster than the planner reads it: its queue of {ODOM_QUEUE} '
                                      'was full, older messages lost', throttle_duration_sec=5.0)
        for msg in msgs:
            self.on_odom(msg)

    def on_goal(self, msg: PoseStamped) -> None:
        """``/goal_pose`` in frame map (the navigator refuses one it cannot honour)."""
        self.take_odom()
        p = msg.pose.position
        if msg.header.frame_id != 'map':
            self.dropped['goal'] += 1
            self.get_logger().warning(f'dropping /goal_pose: frame "{msg.header.frame_id}" (want "map")',
                                      throttle_duration_sec=5.0)
            return
        self.publish(self.planner.goal(p.x, p.y, p.z, stamp_to_sec(msg.header.stamp)))
        self.end_goals(self.actions.tick(self.now_s()))        # an action goal it replaced: preempted

    def on_obstacles(self, msg: ObstacleArray) -> None:
        """The tracker's tracks of moving obstacles (``/obstacles``): predicted by the dynamic window,
        a soft band for A*; a malformed message is dropped and counted, a stale one ignored.
        """
        tracks = tracks_from_msg(msg)
        if isinstance(tracks, str):
            self.dropped['obstacles'] += 1
            self.get_logger().warning(f'dropping /obstacles: {tracks}', throttle_duration_sec=5.0)
            return
        self.take_odom()
        self.publish(self.planner.tracks(tracks, self.now_s()))

    def on_altitude(self, msg: Range) -> None:
        """The altimeter's distance to the seabed below, which bounds how deep paths go (checked)."""
        self.take_odom()
        problem = self.planner.altitude(msg.range, msg.min_range, msg.max_range, msg.header.frame_id)
        if problem is not None:
            self.get_logger().warning(f'dropping /altitude: {problem}', throttle_duration_sec=5.0)

    def on_odom(self, msg: Odometry | bytes) -> None:
        """Vehicle pose and body velocity; maps waiting for this pose are planned on."""
        o = rc.read_odometry(self, msg)
        if o is None:
            return
        for out in self.planner.odometry(o, self.now_s()):
            self.publish(out)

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
        self.queue_map(stamp_s, GridMap(values, spec))

    def on_voxel_map(self, msg: PointCloud2) -> None:
        """A new ``/voxel_map``: queued until odometry reaches its stamp, as a costmap."""
        self.take_odom()
        try:
            if msg.header.frame_id != 'map':
                raise ValueError(f'frame "{msg.header.frame_id}" (want "map")')
            centres = cloud_xyz(msg)
            bad = int(np.count_nonzero(~np.isfinite(centres).all(axis=1)))
            if bad:
                raise ValueError(f'{bad} of {len(centres)} points not finite')
        except ValueError as exc:
            self.dropped['costmap'] += 1
            self.get_logger().warning(f'dropping /voxel_map: {exc}', throttle_duration_sec=5.0)
            return
        self.queue_map(stamp_to_sec(msg.header.stamp), centres)

    def queue_map(self, stamp_s: float, world_map: Any) -> None:
        """A map to plan on once odometry reaches its stamp (:meth:`Planner.map`)."""
        for out in self.planner.map(stamp_s, world_map, self.now_s()):
            self.publish(out)

    def control(self) -> None:
        """Each control period: one navigator step → /local_plan; the action goal served ended?"""
        self.take_odom()
        self.publish(self.planner.step(self.now_s()))
        self.end_goals(self.actions.tick(self.now_s()))

    # ---- actions ----------------------------------------------------------------------------

    async def execute_navigate(self, goal_handle: Any) -> NavigateToPose.Result:
        """A ``/navigate_to_pose`` goal: a mission of one waypoint, until it ends."""
        end = await self.serve(goal_handle, ActionKind.NAVIGATE_TO_POSE, [goal_handle.request.pose], 0)
        return NavigateToPose.Result(error_code=end.error_code, error_msg=end.error_msg)

    async def execute_waypoints(self, goal_handle: Any) -> FollowWaypoints.Result:
        """A ``/follow_waypoints`` goal: its poses in order from ``goal_index``, until it ends."""
        req = goal_handle.request
        end = await self.serve(goal_handle, ActionKind.FOLLOW_WAYPOINTS, list(req.poses), int(req.goal_index))
        missed = []
        for m in end.missed:
            st = WaypointStatus(waypoint_status=WaypointStatus.MISSED, waypoint_index=m.index,
                                error_code=m.error_code, error_msg=m.error_msg)
            st.waypoint_pose.header.frame_id = 'map'
            st.waypoint_pose.pose.position.x, st.waypoint_pose.pose.position.y = m.x, m.y
            st.waypoint_pose.pose.position.z = m.z
            st.waypoint_pose.pose.orientation.w = 1.0
            missed.append(st)
        return FollowWaypoints.Result(missed_waypoints=missed, error_code=end.error_code, error_msg=end.error_msg)

    async def serve(self, goal_handle: Any, kind: ActionKind, poses: list[PoseStamped], goal_index: int) -> GoalEnd:
        """Start the goal (the one served before is preempted), wait for its end without blocking
        the node, and put the goal handle in its terminal state.
        """
        key = bytes(goal_handle.goal_id.uuid)
        done = Future()
        self.goal_handles[key] = (goal_handle, done)
        self.take_odom()
        frames = sorted({ps.header.frame_id for ps in poses} - {'map'})
        problem = f'pose frame "{frames[0]}" (want "map")' if frames else None
        waypoints = [waypoint_from_pose(ps.pose.position.x, ps.pose.position.y, ps.pose.position.z) for ps in poses]
        out, ended = self.actions.start(key, kind, waypoints, self.now_s(), goal_index, problem)
        self.publish(out)
        self.end_goals(ended)
        self.get_logger().info(f'{kind} goal of {len(poses)} pose(s) accepted')
        end: GoalEnd = await done
        if end.outcome is Outcome.SUCCEEDED:
            goal_handle.succeed()
        elif end.outcome is Outcome.CANCELED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        if end.outcome is not Outcome.SUCCEEDED:
            self.get_logger().info(f'{kind} goal {end.outcome}: {end.error_msg} (error code {end.error_code})')
        return end

    def on_cancel(self, goal_handle: Any) -> CancelResponse:
        """A cancel request: the goal served stops the vehicle (it holds its depth) and ends canceled."""
        self.take_odom()
        out, ended = self.actions.cancel(bytes(goal_handle.goal_id.uuid))
        self.publish(out)
        self.end_goals(ended)
        return CancelResponse.ACCEPT if ended else CancelResponse.REJECT

    def end_goals(self, ended: list[tuple[Any, GoalEnd]]) -> None:
        """Wake the execute callbacks of the goals that ended."""
        for key, end in ended:
            entry = self.goal_handles.pop(key, None)
            if entry is not None and not entry[1].done():
                entry[1].set_result(end)
        if ended:
            self.publish_diagnostics()

    def publish_feedback(self) -> None:
        """The feedback of the action goal served (:class:`uv_planning.actions.Feedback`)."""
        fb = self.actions.feedback(self.now_s())
        served = self.actions.served
        if fb is None or served is None or served.key not in self.goal_handles:
            return
        handle = self.goal_handles[served.key][0]
        if served.kind is ActionKind.FOLLOW_WAYPOINTS:
            handle.publish_feedback(FollowWaypoints.Feedback(current_waypoint=fb.current_waypoint))
            return
        handle.publish_feedback(self.navigate_feedback(fb))

    def navigate_feedback(self, fb: Feedback) -> NavigateToPose.Feedback:
        """NavigateToPose's feedback message."""
        msg = NavigateToPose.Feedback()
        pose = msg.current_pose
        pose.header.frame_id = 'map'
        pose.header.stamp = self.get_clock().now().to_msg()
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = fb.x, fb.y, fb.z
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(fb.yaw / 2.0), math.cos(fb.yaw / 2.0)
        msg.navigation_time = _duration(fb.navigation_time_s)
        msg.estimated_time_remaining = _duration(fb.estimated_time_remaining_s)
        msg.number_of_recoveries = min(fb.recoveries, 32767)
        msg.distance_remaining = float(fb.distance_remaining_m) if math.isfinite(fb.distance_remaining_m) else 0.0
        return msg

    # ---- outputs ----------------------------------------------------------------------------

    def publish(self, out: NavOutput) -> None:
        """Log the navigator's events; publish its /plan, /local_plan and diagnostics if due."""
        log = self.get_logger()
        for e in out.events:                               # one call site per severity (rclpy)
            if e.throttled:                                # an input's line: at most one per 5 s
                log.warning(e.text, throttle_duration_sec=5.0)
            elif e.level == 'debug':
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
        self.diag_pub.publish(rc.diagnostic_array(self, [rc.typed_status(self, self.planner_status())]))

    def planner_status(self) -> PlannerStatus:
        """The status ``/diagnostics`` carries: the planner's, the node's counters, the action served."""
        return replace(self.planner.status(), dropped_costmaps=self.dropped['costmap'],
                     dropped_goals=self.dropped['goal'], callback_errors=self.callback_errors,
                     odom_queue_full=self.dropped['odom_full'], dropped_obstacles=self.dropped['obstacles'],
                     action=self.actions.kind)


def _duration(seconds: float) -> Duration:
    """A non-negative duration [s] as ``builtin_interfaces/Duration``."""
    ns = int(max(seconds, 0.0) * 1e9) if math.isfinite(seconds) else 0
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation planner``."""
    rc.exit_with(rc.spin_main(lambda: PlannerNode(), args, fatal=(ValueError,), name='planner'))
