"""Odometry as the nodes read it: one validated sample type from an ``nav_msgs/Odometry`` message
or its CDR bytes (no rclpy: the replay reads a bag's ``/odom`` with the same code).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any

from uv_common import cdr
from uv_common.frames import yaw_from_quaternion
from uv_common.transforms import stamp_to_sec


@dataclass(frozen=True)
class OdomSample:
    """What nodes read from ``/odom``: time [s], ENU position [m], yaw [rad], surge [m/s] and
    yaw rate [rad/s] in ``base_link``.
    """

    t_s: float
    x: float
    y: float
    z: float
    yaw: float
    surge_mps: float
    yaw_rate_radps: float
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)   # x, y, z, w, unit


class OdometryBytes(bytes):
    """The CDR bytes of an ``/odom`` handed to several readers in one process (``run_scenario``):
    :func:`read_odometry` reads them once and hands the next reader the same sample (it is frozen).
    """

    sample: OdomSample | None


def read_odometry(log: Any, msg: Any) -> OdomSample | None:
    """Validate an Odometry — a message, or the bytes of a ``raw=True`` subscription, read by
    :mod:`uv_common.cdr` (2 µs instead of rclpy's 40–80 µs) —: frame ``map``, all finite, a usable
    orientation (an unnormalised quaternion is normalised, with a warning); None, with a
    throttled warning on ``log`` (an rclpy logger, or anything with its ``warning``), if not.
    :class:`OdometryBytes` are read once, the first reader warns.
    """
    if type(msg) is OdometryBytes:
        try:
            return msg.sample
        except AttributeError:
            msg.sample = _read_odometry(log, msg)
            return msg.sample
    return _read_odometry(log, msg)


def _read_odometry(log: Any, msg: Any) -> OdomSample | None:
    """:func:`read_odometry` of a message or plain bytes."""
    if isinstance(msg, (bytes, memoryview)):
        try:
            f = cdr.read_odometry(msg)
        except (ValueError, struct.error) as exc:
            log.warning(f'dropping /odom: not a readable Odometry ({exc})', throttle_duration_sec=5.0)
            return None
        t_s, frame = f.sec + f.nanosec * 1e-9, f.frame_id
        (x, y, z, qx, qy, qz, qw), surge, yaw_rate = f.pose, f.twist[0], f.twist[5]
    else:
        p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        t_s, frame = stamp_to_sec(msg.header.stamp), msg.header.frame_id
        x, y, z, qx, qy, qz, qw = p.x, p.y, p.z, q.x, q.y, q.z, q.w
        surge, yaw_rate = tw.linear.x, tw.angular.z
    if frame != 'map':
        log.warning(f'dropping /odom: frame "{frame}", want "map"', throttle_duration_sec=5.0)
        return None
    if not all(math.isfinite(v) for v in (x, y, z, qx, qy, qz, qw, surge, yaw_rate)):
        log.warning('dropping /odom: non-finite position, orientation or twist', throttle_duration_sec=5.0)
        return None
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm < 1e-6:
        log.warning('dropping /odom: zero quaternion', throttle_duration_sec=5.0)
        return None
    if abs(norm - 1.0) > 1e-3:
        log.warning(f'/odom quaternion has norm {norm:.4g}: normalised', throttle_duration_sec=5.0)
    k = 1.0 / norm if abs(norm - 1.0) > 1e-9 else 1.0      # a unit quaternion is used as it is
    unit = (qx * k, qy * k, qz * k, qw * k)
    return OdomSample(t_s, x, y, z, yaw_from_quaternion(*unit), surge, yaw_rate, unit)
