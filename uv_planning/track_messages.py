"""Tracks (:class:`uv_planning.tracks.TrackSet`) to and from ``/obstacles`` messages
(``nav2_dynamic_msgs/msg/ObstacleArray``), no rclpy.

One obstacle per track: ``header`` (the estimate's stamp, frame ``map``), ``id`` (a UUID whose 16
bytes are the track's integer id, big-endian, so a reader gets the same id back), ``score`` (the
confidence ``1 - 0.5**hits``: 0.5 after one confirming reading, → 1), ``position`` [m] and
``velocity`` [m/s] in ``map`` (ENU, z up), ``size`` [m] (x, y: the diameter of the circle, in 3-D
sphere, that holds the track's returns, so ``radius = size.x / 2``; z: its vertical extent, 0 in
2-D), ``position_covariance`` [m²] and ``velocity_covariance`` [m²/s²] row-major 3 × 3.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from nav2_dynamic_msgs.msg import Obstacle, ObstacleArray

from uv_common.transforms import sec_to_stamp, stamp_to_sec
from uv_planning.tracks import Track, TrackSet

FRAME = 'map'
MAX_TRACKS = 10_000      # a message with more is refused (no tracker makes that many)
MAX_HITS = 60            # score → hits saturates here (0.5**60 is below float32's resolution)


def _uuid(track_id: int) -> np.ndarray:
    """The 16 UUID bytes of a track id (big-endian; ids are ≥ 0)."""
    return np.frombuffer(int(track_id).to_bytes(16, 'big'), dtype=np.uint8).copy()


def tracks_to_msg(tracks: TrackSet, frame_id: str = FRAME, stamp: Any = None) -> ObstacleArray:
    """The ``/obstacles`` message of ``tracks`` (``stamp``: a builtin_interfaces/Time, else
    ``tracks.stamp_s``).
    """
    msg = ObstacleArray()
    if stamp is None:
        sec_to_stamp(tracks.stamp_s, msg.header.stamp)
    else:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    for t in tracks.tracks:
        o = Obstacle()
        o.header = msg.header
        o.id.uuid = _uuid(t.id)
        o.score = float(1.0 - 0.5 ** min(t.hits, MAX_HITS))
        o.position.x, o.position.y, o.position.z = (float(v) for v in t.position_m)
        o.velocity.x, o.velocity.y, o.velocity.z = (float(v) for v in t.velocity_mps)
        o.size.x = o.size.y = 2.0 * float(t.radius_m)
        o.size.z = float(t.size_m[2])
        o.position_covariance = np.asarray(t.position_cov, dtype=float)
        o.velocity_covariance = np.asarray(t.velocity_cov, dtype=float)
        msg.obstacles.append(o)
    return msg


def _hits(score: float) -> int:
    """The confirming readings a score stands for (inverse of ``1 - 0.5**hits``)."""
    if score <= 0.0:
        return 0
    if score >= 1.0:
        return MAX_HITS
    return max(0, min(MAX_HITS, round(-math.log2(1.0 - score))))


def tracks_from_msg(msg: Any, frame_id: str = FRAME) -> TrackSet | str:
    """The :class:`TrackSet` of an ``/obstacles`` message, or why it is refused (wrong frame, too
    many obstacles, a non-finite or negative value, an id that is no track id).
    """
    if msg.header.frame_id != frame_id:
        return f'frame "{msg.header.frame_id}" is not "{frame_id}"'
    if len(msg.obstacles) > MAX_TRACKS:
        return f'{len(msg.obstacles)} obstacles (at most {MAX_TRACKS})'
    stamp_s = stamp_to_sec(msg.header.stamp)
    tracks = []
    for i, o in enumerate(msg.obstacles):
        values = (o.position.x, o.position.y, o.position.z, o.velocity.x, o.velocity.y, o.velocity.z,
                  o.size.x, o.size.y, o.size.z, o.score)
        if not all(math.isfinite(v) for v in values):
            return f'obstacle {i}: a non-finite position, velocity, size or score'
        if min(o.size.x, o.size.y, o.size.z) < 0.0:
            return f'obstacle {i}: a negative size'
        pos_cov = tuple(float(v) for v in o.position_covariance)
        vel_cov = tuple(float(v) for v in o.velocity_covariance)
        if not all(math.isfinite(v) for v in pos_cov + vel_cov):
            return f'obstacle {i}: a non-finite covariance'
        tracks.append(Track(
            id=int.from_bytes(bytes(bytearray(o.id.uuid)), 'big'),
            stamp_s=stamp_to_sec(o.header.stamp) if o.header.stamp.sec or o.header.stamp.nanosec else stamp_s,
            position_m=(o.position.x, o.position.y, o.position.z),
            velocity_mps=(o.velocity.x, o.velocity.y, o.velocity.z),
            radius_m=0.5 * max(o.size.x, o.size.y),
            size_m=(o.size.x, o.size.y, o.size.z),
            position_cov=pos_cov, velocity_cov=vel_cov, hits=_hits(o.score)))
    return TrackSet.of(stamp_s, tracks)
