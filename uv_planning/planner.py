"""The planner node's behaviour without ROS: validated inputs in, the navigator's outputs out.

:class:`Planner` keeps what the node keeps around the :class:`~uv_planning.navigator.Navigator`
(the vehicle's pose, the pose history by stamp, the maps waiting for odometry to reach their
stamp) and turns each input into the navigator's calls.  The planner node feeds it from messages
and publishes what it returns; the replay (``uv_sim/tools/replay.py``) feeds it straight from a bag, so
both run the same code.

A map is planned on at the pose interpolated at its stamp (a map waits up to ``pose_wait_s`` for
odometry to reach its stamp; with no pose yet only the newest is kept), with the replanning clock
read from those stamps: the plans are a function of the messages, not of when they arrive.

The goal is a :class:`~uv_planning.mission.Mission`: waypoints in order (the ``waypoints``
parameter, ``/follow_waypoints``), or one goal (``/goal_pose``, ``/navigate_to_pose``, ``goal_x``/
``goal_y``).  Each odometry sample moves the mission on when the vehicle is within the tolerance of
a waypoint that is not the last (the next one becomes the navigator's goal: a new plan, a function
of the messages, so a replay makes the same); the last is reached as any goal is.  A waypoint the
navigator refuses (off the map, not finite) ends the mission: the vehicle stops and holds its depth,
:attr:`Planner.mission_failure` says why.

An ``/altitude`` reading is checked as REP-117 has it for ``sensor_msgs/Range``
(:func:`altitude_problem`): one that is not a distance to a seabed in range is dropped and counted
(``dropped_altitudes``); the node warns with the reason.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from uv_common.frames import PlanarPoseHistory, SpatialPoseHistory
from uv_common.odometry import OdomSample
from uv_common.stamp_sync import StampQueue
from uv_common.status import PlannerStatus
from uv_planning.mission import Mission, Waypoint
from uv_planning.navigator import NavOutput, Pose
from uv_planning.planner_setup import build_navigator, navigator_config, part_configs
from uv_planning.tracks import TrackSet

MAX_PENDING_MAPS = 50     # maps waiting for odometry
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])   # a quaternion: the history keeps positions only


def altitude_problem(range_m: float, min_range_m: float, max_range_m: float, frame: str | None,
                     want_frame: str) -> str | None:
    """Why an altimeter reading (``sensor_msgs/Range``: range, limits [m], frame) is no distance to the
    seabed, or None.  REP-117: the limits must be finite with 0 ≤ min ≤ max; the range finite, above
    0 and within [min, max] (``+inf``: nothing in range, ``-inf``: too close, NaN: no reading — none
    of them a distance); the frame the altimeter's (``frame`` None: not checked).
    """
    if not (math.isfinite(min_range_m) and math.isfinite(max_range_m) and 0.0 <= min_range_m <= max_range_m):
        return f'limits min_range {min_range_m:g} m, max_range {max_range_m:g} m are not 0 <= min <= max, finite'
    if not math.isfinite(range_m):
        return f'range {range_m:g} (REP-117: no distance measured)'
    if not (range_m > 0.0 and min_range_m <= range_m <= max_range_m):
        return f'range {range_m:g} m outside (0, max] and [{min_range_m:g}, {max_range_m:g}] m'
    if frame is not None and frame != want_frame:
        return f'frame "{frame}" (want "{want_frame}")'
    return None


class Planner:
    """Odometry, goals, altimeter readings and maps (as the mode's parts take them: a
    :class:`~uv_planning.grid_parts.GridMap` or the ``/voxel_map`` centres (N, 3) [m]) in; the
    navigator's :class:`NavOutput` s out, in the order they are due.  Times in seconds.
    """

    def __init__(self, p: dict[str, Any]) -> None:
        self.p = p
        self.nav = build_navigator(p)
        self.pose: Pose | None = None
        self.poses = PlanarPoseHistory()
        self.positions = SpatialPoseHistory()        # the depth at a map's stamp
        self.pending: StampQueue[Any] = StampQueue(MAX_PENDING_MAPS, p['pose_wait_s'])
        self.dropped_altitudes = 0
        self.mission: Mission | None = None
        self.mission_failure: str | None = None      # why the mission's waypoint was refused (None: it was not)

    def configure(self, p: dict[str, Any]) -> None:
        """New parameter values (already validated)."""
        self.p = p
        self.nav.configure(navigator_config(p), *part_configs(p))
        self.pending.max_wait_s = p['pose_wait_s']

    def odometry(self, o: OdomSample, now_s: float) -> list[NavOutput]:
        """A validated ``/odom`` sample taken at ``now_s``: the mission moves on past a waypoint
        reached (the next one planned at once), then the maps waiting for it are planned on.
        """
        self.pose = Pose(o.x, o.y, o.yaw, o.surge_mps, o.yaw_rate_radps, now_s, depth_m=-o.z)
        self.poses.add(o.t_s, o.x, o.y, o.yaw)
        self.positions.add(o.t_s, np.array([o.x, o.y, o.z]), _IDENTITY)
        passed = self._advance()
        return ([passed] if passed is not None else []) + self._take_maps(now_s)

    def _advance(self) -> NavOutput | None:
        """The vehicle within the tolerance of the waypoint headed for (not the last): the next one is
        the goal (a new plan); None when the mission does not move on.
        """
        m = self.mission
        if m is None or self.pose is None or self.mission_failure is not None:
            return None
        nxt = m.passed(self.pose.x, self.pose.y, self.nav.cfg.goal_tolerance_m)
        if nxt is None:
            return None
        out = self._head_for(nxt, 0.0)
        out.log('info', f'waypoint {m.index - 1} reached: heading for waypoint {m.index} of {m.total}')
        out.diagnostics = True
        return out

    def goal(self, x: float, y: float, z: float, stamp_s: float) -> NavOutput:
        """A goal (x, y, z) [m] in ``map`` stamped ``stamp_s``: a mission of one waypoint (``z`` exactly 0:
        keep the depth).  A goal the navigator refuses leaves the mission as it was.
        """
        at = (self.pose.x, self.pose.y, self.pose.depth_m) if self.pose is not None else None
        refused = self.nav.refused_goals
        out = self.nav.set_goal(x, y, stamp_s, at, z=z)
        if self.nav.refused_goals == refused:
            depth = None if z == 0.0 else -z
            if self.mission is None or not self.mission.same_as([Waypoint(x, y, depth)]):
                self.mission = Mission([Waypoint(x, y, depth)])
            self.mission_failure = None
        return out

    def start_mission(self, waypoints: list[Waypoint], stamp_s: float = 0.0) -> NavOutput:
        """A new mission (checked waypoints, at least one), replacing any other: its first waypoint
        becomes the goal.  Refused by the navigator: the vehicle stops (:attr:`mission_failure`).
        """
        self.mission = Mission(waypoints)
        self.mission_failure = None
        return self._head_for(self.mission.waypoints[0], stamp_s)

    def cancel(self) -> NavOutput:
        """Drop the mission: the vehicle stops and holds its depth (:meth:`Navigator.stop`)."""
        self.mission = None
        return self.nav.stop()

    def _head_for(self, w: Waypoint, stamp_s: float) -> NavOutput:
        """The waypoint as the navigator's goal; refused, the mission ends with the vehicle stopped."""
        at = (self.pose.x, self.pose.y, self.pose.depth_m) if self.pose is not None else None
        refused = self.nav.refused_goals
        out = self.nav.set_goal(w.x, w.y, stamp_s, at, z=w.z, tolerance_m=w.tolerance_m)
        if self.nav.refused_goals != refused:
            self.mission_failure = self.nav.goal_refused
            stop = self.nav.stop('mission stopped: a waypoint refused')
            out.events += stop.events
            out.plan, out.local, out.diagnostics = stop.plan, stop.local, True
        return out

    def altitude(self, range_m: float, min_range_m: float = 0.0, max_range_m: float = math.inf,
                 frame: str | None = None) -> str | None:
        """The altimeter's distance [m] to the seabed below the vehicle, with its message's limits [m]
        and frame: used if valid (:func:`altitude_problem`), else counted and the reason returned.
        """
        problem = altitude_problem(float(range_m), float(min_range_m), float(max_range_m), frame,
                                   self.p.get('altimeter_frame', 'base_link'))
        if problem is not None:
            self.dropped_altitudes += 1
            return problem
        if self.pose is not None:
            self.nav.observe_altitude(self.pose.depth_m, float(range_m))
        return None

    def map(self, stamp_s: float, world_map: Any, now_s: float) -> list[NavOutput]:
        """A map stamped ``stamp_s``: queued until odometry reaches its stamp, then planned on."""
        self.pending.push(stamp_s, world_map)
        if self.poses.latest_s is None:
            self.pending.keep_newest()                # no pose yet: only the newest matters
        return self._take_maps(now_s)

    def tracks(self, tracks: TrackSet, now_s: float) -> NavOutput:
        """The moving obstacles' tracks (``/obstacles``) taken at ``now_s`` [s] (stale ones ignored)."""
        at = (self.pose.x, self.pose.y, self.pose.depth_m) if self.pose is not None else None
        return self.nav.take_tracks(tracks, now_s, at)

    def step(self, now_s: float) -> NavOutput:
        """One control period of the navigator; the mission is done once its goal is reached."""
        out = self.nav.step(now_s, self.pose)
        m = self.mission
        if m is not None and m.on_last and self.nav.reached:
            m.finish()
        return out

    def status(self) -> PlannerStatus:
        """The navigator's status, the mission's progress and the altitude readings dropped (the node
        adds its own counters).
        """
        m = self.mission
        st = replace(self.nav.status(), dropped_altitudes=self.dropped_altitudes,
                     waypoint_index=m.index if m is not None else -1,
                     waypoints_total=m.total if m is not None else 0,
                     waypoints_reached=m.reached if m is not None else 0)
        if self.mission_failure is not None:
            where = m.index if m is not None else -1
            st = replace(st, message=f'mission stopped: waypoint {where} refused: {self.mission_failure}')
        return st

    def _take_maps(self, now_s: float) -> list[NavOutput]:
        """Plan on each queued map whose pose is known: interpolated at its stamp, or the latest one
        when the stamp is older than the odometry kept or far ahead of it (clocks that disagree, a
        map stamped 0).
        """
        outs = []
        for stamp_s, world_map, caught_up in self.pending.pop_ready(self.poses.latest_s):
            pose = self.poses.at(stamp_s, 0.0) if caught_up else None
            position = self.positions.at(stamp_s, 0.0) if caught_up else None
            xy = pose[:2] if pose is not None else (self.pose.x, self.pose.y)
            depth = -float(position[0][2]) if position is not None else self.pose.depth_m
            self.nav.take_map(stamp_s, world_map, now_s)
            outs.append(self.nav.replan(stamp_s, (xy[0], xy[1], depth)))
        return outs
