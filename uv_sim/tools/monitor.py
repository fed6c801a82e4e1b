"""Watching a run from the outside, as any node could: ``/odom``, ``/diagnostics``, ``/goal_pose``.

The planner's state and goal tolerance come from its ``/diagnostics`` status read as
:class:`uv_common.status.PlannerStatus` (``state``: waiting, following, recovering, reached,
failed; ``result``; ``replans``...), the collision flag from the simulator's
:class:`uv_common.status.SimulatorStatus`; a status that does not parse is dropped and counted.
The same monitor serves in-process and separate-process runs.

A scene with ``waypoints`` is a mission the planner has from its ``waypoints`` parameter (no goal is
sent); the monitor follows it against the truth: a waypoint counts as reached when the vehicle's true
position is within its tolerance (its own, else the planner's ``goal_tolerance_m``; horizontally),
in order; the last (the goal) as a goal is (within the tolerance, nearly still).  ``reached_goal``
means every one of them was reached in order (``waypoints_reached`` = ``waypoints_total``).
"""

from __future__ import annotations

import math
import struct
import time
from typing import Any

import numpy as np

from uv_common import cdr
from uv_common.status import NavState, PlannerStatus, S, SimulatorStatus, StatusError
from uv_sim.tools.metrics import scene_trajectory_metrics
from uv_sim.tools.result import ScenarioResult


class Monitor:
    """Watches a run from the outside, as any node could: ``/odom``, ``/diagnostics``; sends the
    goal on ``/goal_pose``.  Works the same in-process and against separate processes.
    """

    def __init__(self, node: Any, scene: Any, settle_speed_mps: float = 0.1,
                 unreachable_s: float = 5.0, goal_listeners: tuple[str, ...] = ('planner',),
                 subscribe_odom: bool = True) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry

        from uv_common.ros import LATCHED, RELIABLE_10
        self.node, self.scene = node, scene
        self.tol: float | None = None             # the planner's goal_tolerance_m, once it reports
        self.settle, self.unreachable_s = settle_speed_mps, unreachable_s
        self.is_3d = bool(scene.is_3d)
        self.goal = (np.array([scene.goal.x, scene.goal.y, -scene.goal.depth]) if self.is_3d
                     else np.array([scene.goal.x, scene.goal.y]))
        self.goal_listeners = set(goal_listeners)     # the planner, and a recorder if any
        self.result = ScenarioResult(scene=scene.name)
        self._goal = tuple(float(v) for v in self.goal)
        self.mission = list(scene.mission) if getattr(scene, 'waypoints_given', False) else []
        self.wp_index = 0                          # the mission's waypoint the vehicle is going to
        self.planner_waypoint = (-1, 0)            # (waypoint_index, waypoints_total) the planner reports
        self.result.waypoints_total = max(len(self.mission), 1)
        self.last: tuple[float, ...] | None = None      # the vehicle's position [m] (x, y[, z]) at the last /odom
        self.speed = 0.0
        self.t = 0.0
        self.goal_sent_at: float | None = None
        self.planner_has_goal = False
        self.failure: str | None = None
        self.unreachable_since: float | None = None
        self.dropped_statuses = 0                  # /diagnostics statuses that did not parse
        self.ended: str | None = None              # the end reason, once found: later messages are ignored
        self._watch: tuple[float, Any, float] | None = None   # (timeout_s, future, wall deadline) while callbacks watch
        self.goal_pub = node.create_publisher(PoseStamped, '/goal_pose', LATCHED)   # a restarted planner keeps it
        if subscribe_odom:       # else the caller hands it each /odom (in one process: the simulator)
            node.create_subscription(Odometry, '/odom', self.on_odom, RELIABLE_10, raw=True)
        node.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, RELIABLE_10)

    def on_odom(self, data: bytes) -> None:
        """Take a serialised Odometry (read by :mod:`uv_common.cdr`)."""
        if self.ended is not None:
            return
        try:
            f = cdr.read_odometry(data)
        except (ValueError, struct.error):
            return
        x, y, z = f.pose[:3]
        tx, ty, tz = f.twist[:3]
        self.last = (x, y, z) if self.is_3d else (x, y)
        self.speed = math.sqrt(tx ** 2 + ty ** 2 + tz ** 2) if self.is_3d else math.hypot(tx, ty)
        self.t = f.sec + f.nanosec * 1e-9
        self.result.trajectory.append((self.t, x, y, z, self.speed))
        self._advance(x, y)
        self._check()

    def _advance(self, x: float, y: float) -> None:
        """The mission's waypoints (but the last) the vehicle at (x, y) [m] reaches now, in order."""
        if self.tol is None:
            return
        while self.wp_index < len(self.mission) - 1:
            w = self.mission[self.wp_index]
            if math.hypot(x - w.x, y - w.y) > w.tolerance(self.tol):
                return
            self.wp_index += 1
            self.result.waypoints_reached = self.wp_index

    def _on_last(self) -> bool:
        """Every waypoint before the goal reached (always, without a mission)."""
        return self.wp_index >= len(self.mission) - 1

    def _goal_reached(self) -> None:
        r = self.result
        r.reached_goal, r.time_to_goal_s = True, self.t
        r.waypoints_reached = r.waypoints_total

    def watch(self, timeout_s: float, future: Any, wall_deadline_s: float = math.inf) -> None:
        """From now on each message checks :meth:`end_reason` itself and completes ``future``: with
        the reason when the run is over, with None when the goal must be (re)sent (the caller then
        polls, since whether the planner listens is graph state no message announces).  Past
        ``wall_deadline_s`` (``time.monotonic()`` [s]) the reason is "wall-clock timeout": the
        executor's spin may not come back while messages keep coming, so the messages check it.
        """
        self._watch = (timeout_s, future, wall_deadline_s)

    def polling(self) -> bool:
        """True while :meth:`send_goal` may act: the planner has not reported a goal."""
        return not self.planner_has_goal

    def _check(self) -> None:
        if self._watch is None:
            return
        timeout_s, future, deadline_s = self._watch
        reason = self.end_reason(timeout_s)
        if reason is None and time.monotonic() > deadline_s:
            reason = 'wall-clock timeout'
        if reason is not None or self.polling():
            self.ended = reason
            self._watch = None
            future.set_result(reason)

    def on_diagnostics(self, msg: Any) -> None:
        """Collision flag, planner state, replans and goal tolerance."""
        if self.ended is not None:
            return
        self._diagnostics(msg)
        self._check()

    def _diagnostics(self, msg: Any) -> None:
        for st in msg.status:
            if SimulatorStatus.is_from(st):
                sim = self._read(SimulatorStatus, st)
                if sim is not None and sim.collision:
                    self.result.collision = True
            elif PlannerStatus.is_from(st):
                pl = self._read(PlannerStatus, st)
                if pl is None:
                    continue
                r = self.result
                r.replans = pl.replans
                r.planning_ms = {'median': pl.planning_ms_median, 'max': pl.planning_ms_max}
                self.tol = pl.goal_tolerance_m
                self.planner_waypoint = (pl.waypoint_index, pl.waypoints_total)   # the planner's view, for the log
                self.planner_has_goal = pl.state is not NavState.WAITING
                if pl.state is NavState.REACHED and not r.reached_goal and self._on_last():
                    self._goal_reached()
                self.failure = pl.result if pl.state is NavState.FAILED else None

    def _read(self, cls: type[S], st: Any) -> S | None:
        """``st`` as the typed status ``cls``, or None (dropped, counted, a throttled warning)."""
        try:
            return cls.from_diagnostic(st)
        except StatusError as exc:
            self.dropped_statuses += 1
            self.node.get_logger().warning(f'dropping a /diagnostics status: {exc}', throttle_duration_sec=5.0)
            return None

    def listening(self) -> bool:
        """Every node that must hear the goal (by name: the planner subscribes twice) listens."""
        names = {info.node_name for info in self.node.get_subscriptions_info_by_topic('/goal_pose')}
        return self.goal_listeners <= names

    def send_goal(self) -> None:
        """(Re)send the goal until the planner reports it has one."""
        from geometry_msgs.msg import PoseStamped
        if self.mission or self.planner_has_goal or self.last is None or not self.listening():
            return
        if self.goal_sent_at is not None and self.t - self.goal_sent_at < 2.0:
            return
        msg = PoseStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp.sec = int(self.t)
        msg.header.stamp.nanosec = int((self.t % 1.0) * 1e9)
        msg.pose.position.x, msg.pose.position.y = float(self.goal[0]), float(self.goal[1])
        msg.pose.position.z = -self.scene.goal.depth
        msg.pose.orientation.w = 1.0
        self.goal_pub.publish(msg)
        self.goal_sent_at = self.t

    def end_reason(self, timeout_s: float) -> str | None:
        """Why the run is over, or None while it goes on."""
        self.send_goal()
        if self.ended is not None:
            return self.ended
        r = self.result
        if r.collision:
            return 'collision'
        tol = self.mission[-1].tolerance(self.tol) if self.mission and self.tol is not None else self.tol
        if self.last is not None and tol is not None and self._on_last() \
                and math.dist(self._goal, self.last) <= tol \
                and self.speed < self.settle and not r.reached_goal:
            self._goal_reached()
        if r.reached_goal:
            return 'reached'
        if self.failure is not None:
            self.unreachable_since = self.t if self.unreachable_since is None else self.unreachable_since
            if self.t - self.unreachable_since >= self.unreachable_s and self.speed < self.settle:
                return f'unreachable ({self.failure})'
        else:
            self.unreachable_since = None
        if self.t >= timeout_s:
            return 'timeout'
        return None

    def progress_line(self) -> str:
        d = math.dist(self._goal, self.last) if self.last is not None else math.inf
        i, n = self.planner_waypoint
        where = f'  waypoint {i}/{n}' if n > 1 else ''
        return (f'[{self.scene.name}] t={self.t:6.1f} s  to goal {d:5.2f} m  speed {self.speed:4.2f} m/s'
                f'  replans {self.result.replans}{where}')

    def finish(self, reason: str, wall_s: float) -> ScenarioResult:
        r = self.result
        traj = np.array(r.trajectory).reshape(-1, 5)
        tol = self.tol if self.tol is not None else 0.0
        m = scene_trajectory_metrics(traj, self.scene, self.goal, tol, self.settle)
        if self.is_3d:
            r.is_3d, r.min_altitude_m = True, m.min_altitude_m
            r.min_depth_m, r.max_depth_m = m.min_depth_m, m.max_depth_m
        r.min_clearance_m, r.path_length_m = m.min_clearance_m, m.path_length_m
        r.min_clearance_static_m, r.min_clearance_moving_m = m.min_clearance_static_m, m.min_clearance_moving_m
        r.end_reason, r.wall_time_s, r.sim_time_s, r.final_speed_mps = reason, wall_s, self.t, self.speed
        return r
