"""Grids to and from nav_msgs/OccupancyGrid (messages only, no rclpy); paths are in ``uv_common.messages``."""

from __future__ import annotations

import math
import struct

import numpy as np
from nav_msgs.msg import OccupancyGrid

from uv_common import cdr
from uv_planning.grid import GridSpec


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
