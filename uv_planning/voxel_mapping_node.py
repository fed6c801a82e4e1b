"""The mapper's 3-D mode (``mode: 3d``): the voxel map from ``/sonar/points``.

:class:`VoxelMapping` is held by :class:`uv_planning.mapper_node.MapperNode` in 3-D mode.  It
subscribes ``/sonar/points`` (sensor-data QoS) and publishes ``/voxel_map`` (PointCloud2 in ``map``,
centres of the occupied voxels, float32 x, y, z; reliable, transient local, depth 1) and, as the
slice at the vehicle's depth, the 2-D ``/map`` and ``/costmap`` that 2-D consumers read.

As the 2-D mapper does for scans: a cloud waits until odometry has caught up with its stamp and is
integrated at the pose interpolated there (position with z, and the orientation, from
:class:`PoseHistory3D`); column entries are counted from the odometry up to that stamp; the maps are
published after every cloud that changes the occupancy and otherwise after the cloud whose stamp is
at least ``1 / publish_rate_hz`` after the last publication, stamped with that cloud's stamp — so a
bag's ``/sonar/points`` and ``/odom`` replayed through a fresh mapper give the same ``/voxel_map``.

Free space: a ping's cloud holds only the beams that returned; the ray to each return is cleared
(3-D DDA), beams without a return clear nothing (see :mod:`uv_planning.voxel`).
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

from uv_common import ros as rc
from uv_common.stamp_sync import StampQueue
from uv_planning.conversions import grid_bytes, grid_to_msg
from uv_planning.mapping import MapperConfig
from uv_planning.voxel import LogOddsVoxelMap, VoxelSpec, points_to_map

MAX_PENDING_CLOUDS = 25       # clouds waiting for odometry (5 s at 5 Hz)


def quaternion_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (body → map)."""
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class PoseHistory3D:
    """Recent (t [s], position (3,) [m], unit quaternion (4,) x, y, z, w) samples from ``/odom``."""

    def __init__(self, horizon_s: float = 2.0) -> None:
        self.horizon_s = horizon_s
        self._t: deque[float] = deque()
        self._p: deque[np.ndarray] = deque()
        self._q: deque[np.ndarray] = deque()

    @property
    def latest_s(self) -> float | None:
        """Time [s] of the newest sample, None when empty."""
        return self._t[-1] if self._t else None

    def add(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> None:
        """Append a sample (out-of-order ones ignored); forget those older than the horizon."""
        if self._t and t_s <= self._t[-1]:
            return
        self._t.append(t_s)
        self._p.append(np.asarray(position, float))
        self._q.append(np.asarray(quaternion, float))
        while self._t and self._t[0] < t_s - self.horizon_s:
            self._t.popleft()
            self._p.popleft()
            self._q.popleft()

    def at(self, t_s: float, tolerance_s: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(position (3,), rotation (3, 3) body → map) at ``t_s``: position linear, orientation by
        normalised linear quaternion interpolation; the nearest sample within ``tolerance_s``
        outside the history; None when none is that close.
        """
        if not self._t:
            return None
        ts = np.fromiter(self._t, float, len(self._t))
        i = int(np.searchsorted(ts, t_s))
        if 0 < i < len(ts):
            a = (t_s - ts[i - 1]) / (ts[i] - ts[i - 1])
            p = self._p[i - 1] + a * (self._p[i] - self._p[i - 1])
            q0, q1 = self._q[i - 1], self._q[i]
            if np.dot(q0, q1) < 0:
                q1 = -q1
            q = q0 + a * (q1 - q0)
            return p, quaternion_to_matrix(*(q / np.linalg.norm(q)))
        j = 0 if i == 0 else len(ts) - 1
        if abs(ts[j] - t_s) > tolerance_s:
            return None
        return self._p[j], quaternion_to_matrix(*self._q[j])


def cloud_xyz(msg: PointCloud2) -> np.ndarray:
    """The (N, 3) float x, y, z of a PointCloud2 with float32 fields x, y, z (any offsets, little-endian).

    Raises:
        ValueError: missing or non-float32 x/y/z fields, big-endian data, or a buffer too short.
    """
    fields = {f.name: f for f in msg.fields}
    if any(n not in fields or fields[n].datatype != PointField.FLOAT32 for n in 'xyz'):
        raise ValueError('want float32 fields x, y, z')
    if msg.is_bigendian:
        raise ValueError('big-endian clouds are not supported')
    n = msg.width * msg.height
    step = msg.point_step
    if n == 0:
        return np.zeros((0, 3))
    if len(msg.data) < n * step or step < 4:
        raise ValueError(f'{len(msg.data)} bytes for {n} points of {step} bytes')
    raw = np.frombuffer(bytes(msg.data), np.uint8)[:n * step].reshape(n, step)
    out = np.empty((n, 3))
    for i, name in enumerate('xyz'):
        off = fields[name].offset
        out[:, i] = raw[:, off:off + 4].copy().view('<f4').ravel()
    return out


def xyz_cloud(points: np.ndarray, stamp: Any, frame_id: str) -> PointCloud2:
    """An unorganised PointCloud2 of float32 x, y, z from (N, 3) points [m]."""
    pts = np.ascontiguousarray(points, np.float32).reshape(-1, 3)
    msg = PointCloud2()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = 1, len(pts)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate('xyz')]
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * len(pts)
    msg.is_dense = True
    msg.data = pts.tobytes()
    return msg


def voxel_spec_from_parameters(p: dict[str, Any]) -> VoxelSpec:
    """The mapper's (and the 3-D planner's) voxel grid: the scene bounds, depths [0, depth_max_m], resolution_m."""
    return VoxelSpec.from_bounds(p['x_min'], p['y_min'], p['x_max'], p['y_max'], p['depth_max_m'],
                                 p['resolution_m'])


class VoxelMapping:
    """The 3-D part of the mapper node (see the module docstring)."""

    def __init__(self, node: Any, p: dict[str, Any], config: MapperConfig) -> None:
        self.node = node
        self.p = p
        self.spec = voxel_spec_from_parameters(p)
        self.voxels = LogOddsVoxelMap(self.spec, config)
        self.poses = PoseHistory3D()
        self.depth_m = 0.0
        self.clouds = 0
        self.dropped = 0
        self.pending: StampQueue[PointCloud2] = StampQueue(MAX_PENDING_CLOUDS, p['max_scan_lead_s'])
        self.pending_visits: deque[tuple[float, float, float]] = deque()
        self.last_publish_s = -math.inf
        self.update_ms: list[float] = []
        self.voxel_pub = node.create_publisher(PointCloud2, '/voxel_map', rc.LATCHED)
        node.create_subscription(PointCloud2, '/sonar/points', self.on_cloud, rc.SENSOR)
        node.get_logger().info(
            f'3-D: {self.spec.nx}×{self.spec.ny}×{self.spec.nz} voxels of {self.spec.resolution:g} m to '
            f'{self.spec.depth_max:g} m depth ({self.voxels.memory_bytes / 1e6:.1f} MB)')

    def reset(self) -> None:
        """Odometry time went back: forget poses, queued clouds and visits."""
        self.poses = PoseHistory3D()
        self.pending.clear()
        self.pending_visits.clear()

    def on_odom(self, o: rc.OdomSample) -> None:
        """A validated ``/odom``: pose history, visits, clouds now ready."""
        t_s = o.t_s
        self.poses.add(t_s, np.array([o.x, o.y, o.z]), np.array(o.quaternion, float))
        self.depth_m = -o.z
        self.pending_visits.append((t_s, o.x, o.y))
        if len(self.pending_visits) > 10_000:
            self.count_visits_until(self.pending_visits[-1][0] - 1.0)
        self.release(t_s)

    def count_visits_until(self, t_s: float) -> None:
        """Count the column entries of the odometry up to ``t_s`` [s]."""
        while self.pending_visits and self.pending_visits[0][0] <= t_s:
            _, x, y = self.pending_visits.popleft()
            self.voxels.update_pose(x, y)

    def on_cloud(self, msg: PointCloud2) -> None:
        """Queue a cloud until odometry reaches its stamp."""
        self.node.take_odom()
        if self.node.mounts.lookup(msg.header.frame_id) is None:
            self.drop(f'frame "{msg.header.frame_id}" has no mount in base_link (not on /tf_static)')
            return
        if self.pending.push(rc.stamp_to_sec(msg.header.stamp), msg) is not None:
            self.drop('no odometry up to its stamp')
        self.release(self.poses.latest_s)

    def release(self, latest_s: float | None) -> None:
        """Integrate the queued clouds odometry up to ``latest_s`` [s] has caught up with."""
        for stamp_s, cloud, caught_up in self.pending.pop_ready(latest_s):
            if caught_up:
                self.integrate(cloud, stamp_s)
            else:
                self.drop(f'stamped {stamp_s - latest_s:.3g} s after the newest odometry')

    def drop(self, reason: str) -> None:
        """Count a dropped cloud and say why (throttled)."""
        self.dropped += 1
        self.node.get_logger().warning(f'dropping /sonar/points: {reason}', throttle_duration_sec=5.0)

    def integrate(self, msg: PointCloud2, stamp_s: float) -> None:
        """Integrate a cloud at the pose interpolated at its stamp; publish if due."""
        pose = self.poses.at(stamp_s, self.p['pose_tolerance_s'])
        if pose is None:
            self.drop('no odometry near its stamp')
            return
        try:
            pts = cloud_xyz(msg)
        except ValueError as exc:
            self.drop(str(exc))
            return
        t0 = time.perf_counter()
        self.count_visits_until(stamp_s)
        position, rot = pose
        mount = self.node.mounts.lookup(msg.header.frame_id)      # the sensor frame in base_link
        mount_r, mount_t = mount.rotation_matrix(), mount.translation()
        origin = position + rot @ mount_t
        world = points_to_map(pts, origin, rot @ mount_r)
        changed = self.voxels.insert_cloud(world, origin, self.p['sonar_range_max_m'])
        self.update_ms = (self.update_ms + [(time.perf_counter() - t0) * 1e3])[-100:]
        self.clouds += 1
        if changed or stamp_s - self.last_publish_s >= 1.0 / self.p['publish_rate_hz'] - 1e-3:
            self.last_publish_s = stamp_s
            self.publish(msg.header.stamp, float(-position[2]))

    def publish(self, stamp: Any, depth_m: float) -> None:
        """``/voxel_map``, and ``/map`` and ``/costmap`` as the layer at ``depth_m`` [m]."""
        node, grid = self.node, self.spec.grid
        self.voxel_pub.publish(xyz_cloud(self.voxels.occupied_centres(), stamp, 'map'))
        if node.map_pub.get_subscription_count():          # /map is for people: built only when watched
            node.map_pub.publish(grid_to_msg(self.voxels.occupancy_at_depth(depth_m), grid, 'map', stamp))
        node.cost_pub.publish(grid_bytes(self.voxels.costmap_at_depth(depth_m), grid, 'map', stamp))

    def diagnostics(self) -> dict[str, Any]:
        """Key/values for the mapper's ``/diagnostics``."""
        ms = self.update_ms
        return {'clouds': self.clouds, 'dropped_clouds': self.dropped,
                'occupied_voxels': int(self.voxels.occupied.sum()),
                'cloud_ms_median': float(np.median(ms)) if ms else 0.0, 'cloud_ms_max': max(ms) if ms else 0.0}
