"""The planner node's behaviour without ROS: validated inputs in, the navigator's outputs out.

:class:`Planner` keeps what the node keeps around the :class:`~uv_planning.navigator.Navigator`
(the vehicle's pose, the pose history by stamp, the maps waiting for odometry to reach their
stamp) and turns each input into the navigator's calls.  The planner node feeds it from messages
and publishes what it returns; the replay (``uv_sim/replay.py``) feeds it straight from a bag, so
both run the same code.

A map is planned on at the pose interpolated at its stamp (a map waits up to ``pose_wait_s`` for
odometry to reach its stamp; with no pose yet only the newest is kept), with the replanning clock
read from those stamps: the plans are a function of the messages, not of when they arrive.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uv_common.frames import PlanarPoseHistory, SpatialPoseHistory
from uv_common.odometry import OdomSample
from uv_common.stamp_sync import StampQueue
from uv_common.status import PlannerStatus
from uv_planning.navigator import NavOutput, Pose
from uv_planning.planner_setup import build_navigator, navigator_config, part_configs

MAX_PENDING_MAPS = 50     # maps waiting for odometry
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])   # a quaternion: the history keeps positions only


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

    def configure(self, p: dict[str, Any]) -> None:
        """New parameter values (already validated)."""
        self.p = p
        self.nav.configure(navigator_config(p), *part_configs(p))
        self.pending.max_wait_s = p['pose_wait_s']

    def odometry(self, o: OdomSample, now_s: float) -> list[NavOutput]:
        """A validated ``/odom`` sample taken at ``now_s``; the maps waiting for it are planned on."""
        self.pose = Pose(o.x, o.y, o.yaw, o.surge_mps, o.yaw_rate_radps, now_s, depth_m=-o.z)
        self.poses.add(o.t_s, o.x, o.y, o.yaw)
        self.positions.add(o.t_s, np.array([o.x, o.y, o.z]), _IDENTITY)
        return self._take_maps(now_s)

    def goal(self, x: float, y: float, z: float, stamp_s: float) -> NavOutput:
        """A goal (x, y, z) [m] in ``map`` (finite x, y) stamped ``stamp_s``."""
        at = (self.pose.x, self.pose.y, self.pose.depth_m) if self.pose is not None else None
        return self.nav.set_goal(x, y, stamp_s, at, z=z)

    def altitude(self, range_m: float) -> None:
        """The altimeter's distance [m] to the seabed below the vehicle."""
        if self.pose is not None:
            self.nav.observe_altitude(self.pose.depth_m, float(range_m))

    def map(self, stamp_s: float, world_map: Any, now_s: float) -> list[NavOutput]:
        """A map stamped ``stamp_s``: queued until odometry reaches its stamp, then planned on."""
        self.pending.push(stamp_s, world_map)
        if self.poses.latest_s is None:
            self.pending.keep_newest()                # no pose yet: only the newest matters
        return self._take_maps(now_s)

    def step(self, now_s: float) -> NavOutput:
        """One control period of the navigator."""
        return self.nav.step(now_s, self.pose)

    def status(self) -> PlannerStatus:
        """The navigator's status (the node adds its own counters)."""
        return self.nav.status()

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
