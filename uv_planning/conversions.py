"""Messages to and from arrays (messages only, no rclpy): grids and nav_msgs/OccupancyGrid, LaserScan
and PointCloud2 into the mapper's readings; paths are in ``uv_common.messages``.

The readers take an rclpy message or a bag's (``rosbags``) alike: the same field names.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2, PointField

from uv_common import cdr
from uv_planning.grid import GridSpec
from uv_planning.mapping import Scan
from uv_planning.voxel import Cloud


def grid_to_msg(values: np.ndarray, spec: GridSpec, frame_id: str, stamp) -> OccupancyGrid:
    """An OccupancyGrid of int8 ``values`` (H, W), row-major, origin at the lower-left corner."""
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.info.map_load_time = stamp
    msg.info.resolution = float(spec.resolution)
    msg.info.width, msg.info.height = spec.width, spec.height
    msg.info.origin.position.x = float(spec.origin_x)
    msg.info.origin.position.y = float(spec.origin_y)
    msg.info.origin.orientation.w = 1.0
    msg.data = np.ascontiguousarray(values, np.int8).ravel().tobytes()
    return msg


def grid_bytes(values: np.ndarray, spec: GridSpec, frame_id: str, stamp) -> bytes:
    """:func:`grid_to_msg` serialised (for ``Publisher.publish(bytes)``: no message objects)."""
    return cdr.occupancy_grid_bytes(values, spec.resolution, spec.origin_x, spec.origin_y, frame_id,
                                    stamp.sec, stamp.nanosec)


def read_grid(msg: OccupancyGrid | bytes) -> tuple[str, float, np.ndarray, GridSpec]:
    """Header frame, stamp [s], values (H, W) int8 and grid geometry of an OccupancyGrid — a
    message, or the bytes of a ``raw=True`` subscription (rotated origins are refused).

    Raises:
        ValueError: unreadable bytes, resolution not finite and positive, origin not finite, the
            origin rotated, or the data size not width × height.
    """
    if isinstance(msg, (bytes, memoryview)):
        try:
            f = cdr.read_occupancy_grid(msg)
        except struct.error as exc:
            raise ValueError(f'not a readable OccupancyGrid ({exc})') from exc
        frame, stamp_s = f.frame_id, f.sec + f.nanosec * 1e-9
        resolution, width, height, origin, data = f.resolution, f.width, f.height, f.origin, f.data
    else:
        info, o, q = msg.info, msg.info.origin.position, msg.info.origin.orientation
        frame, stamp_s = msg.header.frame_id, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        resolution, width, height = info.resolution, info.width, info.height
        origin = (o.x, o.y, o.z, q.x, q.y, q.z, q.w)
        data = np.asarray(msg.data, np.int8).ravel()
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise ValueError(f'resolution {resolution} m is not finite and positive')
    x, y, z, qx, qy, qz, _ = origin
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f'origin ({x}, {y}, {z}) is not finite')
    if not (abs(qx) <= 1e-6 and abs(qy) <= 1e-6 and abs(qz) <= 1e-6):   # NaN too
        raise ValueError('rotated grid origins are not supported')
    if data.size != width * height:
        raise ValueError(f'data has {data.size} cells, width × height = {width * height}')
    return frame, stamp_s, data.reshape(height, width).copy(), GridSpec(x, y, resolution, width, height)


def msg_to_grid(msg: OccupancyGrid | bytes) -> tuple[np.ndarray, GridSpec]:
    """Values (H, W) int8 and grid geometry of an OccupancyGrid or its bytes (see :func:`read_grid`)."""
    return read_grid(msg)[2:]


# ---- sensor readings -------------------------------------------------------------------------------

def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def scan_problem(msg: Any) -> str | None:
    """Why a LaserScan cannot be integrated (no frame, angles, range limits), or None.  Whether its
    frame has a mount is the mapper's question.
    """
    if not msg.header.frame_id:
        return 'empty frame_id'
    if len(msg.ranges) == 0:
        return 'no ranges'
    if not _finite(msg.angle_min, msg.angle_increment) or msg.angle_increment == 0.0:
        return f'angle_min {msg.angle_min} / angle_increment {msg.angle_increment} not finite and non-zero'
    if not (math.isfinite(msg.range_max) and msg.range_max > 0.0) or not math.isfinite(msg.range_min) \
            or msg.range_min > msg.range_max:
        return f'range limits [{msg.range_min}, {msg.range_max}] not finite and ordered'
    return None


def read_scan(msg: Any) -> Scan | str:
    """The :class:`~uv_planning.mapping.Scan` of a LaserScan (beam i at ``angle_min + i ·
    angle_increment`` for every i < len(ranges), as laser_geometry reads it), or why it is unusable.
    """
    problem = scan_problem(msg)
    if problem is not None:
        return problem
    st = msg.header.stamp
    return Scan(msg.header.frame_id, (int(st.sec), int(st.nanosec)), msg.angle_min, msg.angle_increment,
                np.asarray(msg.ranges, float), msg.range_min, msg.range_max)


def read_cloud(msg: Any, range_max_m: float) -> Cloud | str:
    """The :class:`~uv_planning.voxel.Cloud` of a PointCloud2 (returns beyond ``range_max_m`` [m]
    clear up to it), or why it is unusable.

    Points with a NaN or infinite coordinate (no return, or garbage) are left out before any
    arithmetic and counted in the cloud's ``dropped_points``; a cloud with points but none finite
    is unusable.
    """
    if not msg.header.frame_id:
        return 'empty frame_id'
    try:
        points = cloud_xyz(msg)
    except ValueError as exc:
        return str(exc)
    finite = np.isfinite(points).all(axis=1)
    bad = len(points) - int(finite.sum())
    if bad and bad == len(points):
        return f'all {bad} points non-finite'
    st = msg.header.stamp
    return Cloud(msg.header.frame_id, (int(st.sec), int(st.nanosec)), points[finite] if bad else points,
                 float(range_max_m), bad)


def cloud_xyz(msg: Any) -> np.ndarray:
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
