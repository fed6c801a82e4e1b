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


def _put_string(buf: bytearray, s: str) -> None:
    """Append a CDR string (aligned to 4) to a message body."""
    buf.extend(b'\x00' * (-len(buf) % 4))
    raw = s.encode()
    buf.extend(_U32.pack(len(raw) + 1))
    buf.extend(raw)
    buf.extend(b'\x00')


def path_bytes(points_xyz: np.ndarray, frame_id: str, sec: int, nanosec: int) -> bytes:
    """The serialised nav_msgs/Path of ``uv_planning.conversions.path_to_msg``: poses at the
    (N, 3) points [m], each oriented along the path, every header the path's.
    """
    pts = np.asarray(points_xyz, float).reshape(-1, 3)
    n = len(pts)
    stamp = _STAMP.pack(int(sec), int(nanosec))
    body = bytearray(stamp)
    _put_string(body, frame_id)
    body.extend(b'\x00' * (-len(body) % 4))
    body.extend(_U32.pack(n))
    xs, ys = pts[:, 0].tolist(), pts[:, 1].tolist()
    for i, (x, y, z) in enumerate(pts.tolist()):
        j = min(i + 1, n - 1)
        k = j - 1 if j == i else i
        yaw = math.atan2(ys[j] - ys[k], xs[j] - xs[k]) if n > 1 else 0.0
        body.extend(b'\x00' * (-len(body) % 4))
        body.extend(stamp)
        _put_string(body, frame_id)
        body.extend(b'\x00' * (-len(body) % 8))
        body.extend(_POSE.pack(x, y, z, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
    return _HEADER_LE + bytes(body)


_COVARIANCE_ZERO = bytes(8 * 36)


def _pad(buf: bytearray, align: int) -> None:
    """Pad a message body to a multiple of ``align`` bytes."""
    buf.extend(b'\x00' * (-len(buf) % align))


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


_GRID_INFO = struct.Struct('<iIfII')


class OccupancyGridFields(NamedTuple):
    """A nav_msgs/OccupancyGrid: header, map metadata and the int8 cells (row-major)."""

    sec: int
    nanosec: int
    frame_id: str
    load_sec: int
    load_nanosec: int
    resolution: float             # [m/cell], a float32 widened
    width: int
    height: int
    origin: tuple[float, ...]     # position x, y, z [m], orientation x, y, z, w
    data: np.ndarray              # (width · height,) int8, a read-only view of the bytes


def occupancy_grid_bytes(sec: int, nanosec: int, frame_id: str, load_sec: int, load_nanosec: int,
                         resolution: float, width: int, height: int, origin: tuple[float, ...],
                         data: np.ndarray) -> bytes:
    """The serialised nav_msgs/OccupancyGrid of these fields (``data``: width · height int8)."""
    body = bytearray(_STAMP.pack(int(sec), int(nanosec)))
    _put_string(body, frame_id)
    _pad(body, 4)
    body.extend(_GRID_INFO.pack(int(load_sec), int(load_nanosec), float(resolution), int(width), int(height)))
    _pad(body, 8)
    body.extend(_POSE.pack(*origin))
    cells = np.ascontiguousarray(data, np.int8).ravel()
    body.extend(_U32.pack(cells.size))
    return _HEADER_LE + bytes(body) + cells.tobytes()


def read_occupancy_grid(data: bytes | memoryview) -> OccupancyGridFields:
    """The fields of a serialised nav_msgs/OccupancyGrid (the cells not copied).

    Raises:
        ValueError: not little-endian CDR, or the cells run past the end; struct.error: truncated.
    """
    b = _body(data)
    sec, nanosec = _STAMP.unpack_from(b, 0)
    frame_id, off = _string(b, 8)
    off = (off + 3) & ~3
    load_sec, load_nanosec, res, width, height = _GRID_INFO.unpack_from(b, off)
    off = (off + _GRID_INFO.size + 7) & ~7
    origin = _POSE.unpack_from(b, off)
    off += _POSE.size
    n = _U32.unpack_from(b, off)[0]
    off += 4
    if off + n > len(b):
        raise ValueError(f'{n} cells announced, {len(b) - off} bytes left')
    cells = np.frombuffer(b, np.int8, n, off)
    return OccupancyGridFields(sec, nanosec, frame_id, load_sec, load_nanosec, res, width, height, origin, cells)
