"""The few ROS 2 messages the hot paths exchange, read from and written to their serialised form.

rclpy turns every received message into Python objects (a nav_msgs/Path of 31 poses: 0.55 ms;
an Odometry, with its two 36-double covariances: 0.08 ms) and builds every sent one from them.
These functions read the fields the nodes use straight from the bytes of a ``raw=True``
subscription, and write a Path as bytes for ``Publisher.publish(bytes)``, in XCDR1 little endian
(what rmw_fastrtps and rmw_cyclonedds put on the wire): alignment counted from after the 4-byte
encapsulation header, strings as uint32 length (with the NUL) + bytes + NUL.  No rclpy here.
"""

from __future__ import annotations

import math
import struct
from typing import NamedTuple

import numpy as np

_HEADER_LE = b'\x00\x01\x00\x00'        # CDR_LE encapsulation, options 0
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_POSE = struct.Struct('<7d')
_TWIST = struct.Struct('<6d')


class OdometryFields(NamedTuple):
    """What the nodes read of a nav_msgs/Odometry: stamp, frames, pose, body twist."""

    sec: int
    nanosec: int
    frame_id: str
    child_frame_id: str
    pose: tuple[float, ...]       # position x, y, z [m], orientation x, y, z, w
    twist: tuple[float, ...]      # linear x, y, z [m/s], angular x, y, z [rad/s]


class PathFields(NamedTuple):
    """A nav_msgs/Path: header stamp and frame, poses as arrays."""

    sec: int
    nanosec: int
    frame_id: str
    positions: np.ndarray         # (N, 3) [m]
    orientations: np.ndarray      # (N, 4) x, y, z, w


def _body(data: bytes | memoryview) -> memoryview:
    """The serialised message after its encapsulation header (little endian only)."""
    if len(data) < 4 or data[1] != 1:
        raise ValueError('not a little-endian CDR message')
    return memoryview(data)[4:]


def _string(b: memoryview, off: int) -> tuple[str, int]:
    """A CDR string at ``off`` (aligned to 4 here); the string and the offset after it."""
    off = (off + 3) & ~3
    n = _U32.unpack_from(b, off)[0]
    if n == 0:
        return '', off + 4
    return bytes(b[off + 4:off + 3 + n]).decode(), off + 4 + n


def read_odometry(data: bytes | memoryview) -> OdometryFields:
    """The fields of a serialised nav_msgs/Odometry (covariances skipped).

    Raises:
        ValueError: not little-endian CDR; struct.error: truncated.
    """
    b = _body(data)
    sec, nanosec = _STAMP.unpack_from(b, 0)
    frame_id, off = _string(b, 8)
    child, off = _string(b, off)
    off = (off + 7) & ~7
    pose = _POSE.unpack_from(b, off)
    twist = _TWIST.unpack_from(b, off + 8 * (7 + 36))
    return OdometryFields(sec, nanosec, frame_id, child, pose, twist)


def read_path(data: bytes | memoryview) -> PathFields:
    """The header and poses of a serialised nav_msgs/Path (the poses' own headers skipped).

    Raises:
        ValueError: not little-endian CDR; struct.error: truncated.
    """
    b = _body(data)
    sec, nanosec = _STAMP.unpack_from(b, 0)
    frame_id, off = _string(b, 8)
    off = (off + 3) & ~3
    n = _U32.unpack_from(b, off)[0]
    off += 4
    out = np.empty((n, 7))
    for i in range(n):
        off = (off + 3) & ~3
        flen = _U32.unpack_from(b, off + 8)[0]     # skip the pose's stamp and frame_id
        off = (off + 12 + flen + 7) & ~7
        out[i] = _POSE.unpack_from(b, off)
        off += 56
    return PathFields(sec, nanosec, frame_id, out[:, :3], out[:, 3:])


def _pad(buf: bytearray, align: int) -> None:
    """Pad a message body to a multiple of ``align`` bytes."""
    buf.extend(b'\x00' * (-len(buf) % align))


def _put_string(buf: bytearray, s: str) -> None:
    """Append a CDR string (aligned to 4) to a message body."""
    _pad(buf, 4)
    raw = s.encode()
    buf.extend(_U32.pack(len(raw) + 1))
    buf.extend(raw)
    buf.extend(b'\x00')


def path_bytes(points_xyz: np.ndarray, frame_id: str, sec: int, nanosec: int) -> bytes:
    """The serialised nav_msgs/Path of ``uv_planning.conversions.path_to_msg``: poses at the
    (N, 3) points [m], each oriented along the path, every header the path's.  The poses after the
    first are laid out alike (each starts 8-aligned), so they are written as one array.
    """
    pts = np.asarray(points_xyz, float).reshape(-1, 3)
    n = len(pts)
    stamp = _STAMP.pack(int(sec), int(nanosec))
    body = bytearray(stamp)
    _put_string(body, frame_id)
    _pad(body, 4)
    body.extend(_U32.pack(n))
    if n == 0:
        return _HEADER_LE + bytes(body)
    poses = np.zeros((n, 7))
    poses[:, :3] = pts
    xs, ys = pts[:, 0].tolist(), pts[:, 1].tolist()
    for i in range(n):                 # math's atan2/sin/cos, point by point, as path_to_msg does
        j = min(i + 1, n - 1)
        k = j - 1 if j == i else i
        yaw = math.atan2(ys[j] - ys[k], xs[j] - xs[k]) if n > 1 else 0.0
        poses[i, 5], poses[i, 6] = math.sin(yaw / 2), math.cos(yaw / 2)
    raw = frame_id.encode()
    head = stamp + _U32.pack(len(raw) + 1) + raw + b'\x00'      # a pose's header, 4-aligned
    body.extend(head)
    _pad(body, 8)
    body.extend(poses[0].tobytes())
    if n > 1:                                                    # the rest: records of equal layout
        pad = -len(head) % 8
        rec = np.zeros((n - 1, len(head) + pad + 56), np.uint8)
        rec[:, :len(head)] = np.frombuffer(head, np.uint8)
        rec[:, len(head) + pad:] = np.ascontiguousarray(poses[1:], '<f8').view(np.uint8).reshape(n - 1, 56)
        body.extend(rec.tobytes())
    return _HEADER_LE + bytes(body)


def float64_multi_array_bytes(values: list[float], label: str) -> bytes:
    """A serialised std_msgs/Float64MultiArray: one dimension ``label`` of len(values), offset 0."""
    body = bytearray(_U32.pack(1))
    _put_string(body, label)
    _pad(body, 4)
    body.extend(struct.pack('<III', len(values), len(values), 0))     # size, stride, data_offset
    body.extend(_U32.pack(len(values)))
    _pad(body, 8)
    body.extend(struct.pack(f'<{len(values)}d', *values))
    return _HEADER_LE + bytes(body)


class GridFields(NamedTuple):
    """A nav_msgs/OccupancyGrid: header stamp and frame, map metadata, the cells (a view, int8)."""

    sec: int
    nanosec: int
    frame_id: str
    resolution: float              # [m/cell] (float32 on the wire)
    width: int
    height: int
    origin: tuple[float, ...]      # position x, y, z [m], orientation x, y, z, w
    data: np.ndarray               # (N,) int8, row-major; N is what the message says, not width × height


_GRID_INFO = struct.Struct('<iIfII')       # map_load_time sec, nanosec; resolution; width; height


def read_occupancy_grid(data: bytes | memoryview) -> GridFields:
    """The fields of a serialised nav_msgs/OccupancyGrid (its cells not copied).

    Raises:
        ValueError: not little-endian CDR, or the cells run past the end; struct.error: truncated.
    """
    b = _body(data)
    sec, nanosec = _STAMP.unpack_from(b, 0)
    frame_id, off = _string(b, 8)
    off = (off + 3) & ~3
    _, _, resolution, width, height = _GRID_INFO.unpack_from(b, off)
    off = (off + _GRID_INFO.size + 7) & ~7
    origin = _POSE.unpack_from(b, off)
    off += _POSE.size
    n = _U32.unpack_from(b, off)[0]
    off += 4
    if off + n > len(b):
        raise ValueError(f'{n} cells announced, {len(b) - off} bytes left')
    return GridFields(sec, nanosec, frame_id, resolution, width, height, origin,
                      np.frombuffer(b, np.int8, n, off))


def occupancy_grid_bytes(cells: np.ndarray, resolution: float, origin_x: float, origin_y: float,
                         frame_id: str, sec: int, nanosec: int) -> bytes:
    """A serialised nav_msgs/OccupancyGrid of int8 ``cells`` (H, W), row-major, origin at the
    lower-left corner (unrotated), ``map_load_time`` = the header stamp.
    """
    h, w = cells.shape
    stamp = _STAMP.pack(int(sec), int(nanosec))
    body = bytearray(stamp)
    _put_string(body, frame_id)
    _pad(body, 4)
    body.extend(stamp)
    body.extend(struct.pack('<fII', resolution, w, h))
    _pad(body, 8)
    body.extend(_POSE.pack(origin_x, origin_y, 0.0, 0.0, 0.0, 0.0, 1.0))
    body.extend(_U32.pack(h * w))
    body.extend(np.ascontiguousarray(cells, np.int8).tobytes())
    return _HEADER_LE + bytes(body)


def header_stamp_ns(data: bytes | memoryview) -> int:
    """The header stamp [ns] of a serialised message that starts with a std_msgs/Header.

    Raises:
        ValueError: not little-endian CDR; struct.error: truncated.
    """
    sec, nanosec = _STAMP.unpack_from(_body(data), 0)
    return sec * 1_000_000_000 + nanosec


_COVARIANCE_ZERO = bytes(8 * 36)


def odometry_bytes(sec: int, nanosec: int, frame_id: str, child_frame_id: str,
                   pose: tuple[float, ...], twist: tuple[float, ...]) -> bytes:
    """The serialised nav_msgs/Odometry with this stamp and frames, pose (position x, y, z [m],
    orientation x, y, z, w) and body twist (linear x, y, z [m/s], angular x, y, z [rad/s]);
    both covariances zero.
    """
    body = bytearray(_STAMP.pack(int(sec), int(nanosec)))
    _put_string(body, frame_id)
    _put_string(body, child_frame_id)
    _pad(body, 8)
    body.extend(_POSE.pack(*pose))
    body.extend(_COVARIANCE_ZERO)
    body.extend(_TWIST.pack(*twist))
    body.extend(_COVARIANCE_ZERO)
    return _HEADER_LE + bytes(body)


class TransformFields(NamedTuple):
    """One geometry_msgs/TransformStamped: stamp, parent and child frames, translation [m],
    rotation (x, y, z, w).
    """

    sec: int
    nanosec: int
    frame_id: str
    child_frame_id: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def tf_message_bytes(transforms: list[TransformFields] | tuple[TransformFields, ...]) -> bytes:
    """The serialised tf2_msgs/TFMessage of these transforms."""
    body = bytearray(_U32.pack(len(transforms)))
    for t in transforms:
        _pad(body, 4)
        body.extend(_STAMP.pack(int(t.sec), int(t.nanosec)))
        _put_string(body, t.frame_id)
        _put_string(body, t.child_frame_id)
        _pad(body, 8)
        body.extend(_POSE.pack(*t.translation, *t.rotation))
    return _HEADER_LE + bytes(body)


def clock_bytes(sec: int, nanosec: int) -> bytes:
    """The serialised rosgraph_msgs/Clock of this time."""
    return _HEADER_LE + _STAMP.pack(int(sec), int(nanosec))


def laser_scan_bytes(sec: int, nanosec: int, frame_id: str, angle_min: float, angle_max: float,
                     angle_increment: float, time_increment: float, scan_time: float, range_min: float,
                     range_max: float, ranges: np.ndarray, intensities: np.ndarray | None = None) -> bytes:
    """The serialised sensor_msgs/LaserScan: angles [rad], times [s], ranges [m] (float32 each)."""
    body = bytearray(_STAMP.pack(int(sec), int(nanosec)))
    _put_string(body, frame_id)
    _pad(body, 4)
    body.extend(struct.pack('<7f', angle_min, angle_max, angle_increment, time_increment, scan_time,
                            range_min, range_max))
    for values in (ranges, () if intensities is None else intensities):
        a = np.ascontiguousarray(values, '<f4')
        body.extend(_U32.pack(a.size))
        body.extend(a.tobytes())
    return _HEADER_LE + bytes(body)


_FLOAT32 = 7          # sensor_msgs/PointField FLOAT32


def point_cloud_bytes(sec: int, nanosec: int, frame_id: str, points: np.ndarray,
                      names: tuple[str, ...]) -> bytes:
    """The serialised unorganised sensor_msgs/PointCloud2 of float32 fields ``names`` from an
    (M, len(names)) array: height 1, little endian, dense.
    """
    pts = np.ascontiguousarray(points, '<f4').reshape(-1, len(names))
    body = bytearray(_STAMP.pack(int(sec), int(nanosec)))
    _put_string(body, frame_id)
    _pad(body, 4)
    body.extend(struct.pack('<III', 1, len(pts), len(names)))
    for i, name in enumerate(names):
        _pad(body, 4)
        _put_string(body, name)
        _pad(body, 4)
        body.extend(struct.pack('<IB', 4 * i, _FLOAT32))
        _pad(body, 4)
        body.extend(_U32.pack(1))
    step = 4 * len(names)
    body.extend(struct.pack('<?', False))
    _pad(body, 4)
    body.extend(struct.pack('<III', step, step * len(pts), pts.nbytes))
    body.extend(pts.tobytes())
    body.extend(struct.pack('<?', True))
    return _HEADER_LE + bytes(body)
