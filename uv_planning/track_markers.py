"""``/obstacles/markers``: a ``visualization_msgs/MarkerArray`` view of the tracks (no rclpy).

Per track (namespace ``tracks``, marker ids ``4·id + k``): ``k = 0`` a cylinder (2-D) or sphere
(3-D) at its position with its radius, ``1`` an arrow of its velocity (where it will be in 1 s),
``2`` a line strip of its predicted path over ``horizon_s`` (constant velocity), ``3`` a text with
its id.  Every array starts with a ``DELETEALL``, so tracks that ended disappear.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from uv_planning.tracks import TrackSet

NAMESPACE = 'tracks'
PATH_STEP_S = 0.5         # spacing of the predicted path's points [s]
ARROW_S = 1.0             # the arrow ends where the track will be after this long [s]
RGBA = (1.0, 0.4, 0.0, 0.8)


def _point(xyz: Any) -> Point:
    p = Point()
    p.x, p.y, p.z = (float(v) for v in xyz)
    return p


def _marker(stamp: Any, frame_id: str, mid: int, kind: int) -> Marker:
    m = Marker()
    m.header.stamp, m.header.frame_id = stamp, frame_id
    m.ns, m.id, m.type, m.action = NAMESPACE, mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b, m.color.a = RGBA
    return m


def tracks_to_markers(tracks: TrackSet, stamp: Any, frame_id: str = 'map', spheres: bool = False,
                      horizon_s: float = 5.0) -> MarkerArray:
    """The marker view of ``tracks`` (module docstring); ``spheres``: 3-D (else cylinders)."""
    arr = MarkerArray()
    clear = Marker()
    clear.header.stamp, clear.header.frame_id = stamp, frame_id
    clear.ns, clear.action = NAMESPACE, Marker.DELETEALL
    arr.markers.append(clear)
    times = tracks.stamp_s + np.arange(0.0, horizon_s + 1e-9, PATH_STEP_S)
    for t in tracks.tracks:
        p = np.asarray(t.position_m, float)
        body = _marker(stamp, frame_id, 4 * t.id, Marker.SPHERE if spheres else Marker.CYLINDER)
        body.pose.position = _point(p)
        d = 2.0 * max(float(t.radius_m), 0.05)
        body.scale.x = body.scale.y = d
        body.scale.z = d if spheres else max(float(t.size_m[2]), 0.5)
        arrow = _marker(stamp, frame_id, 4 * t.id + 1, Marker.ARROW)
        arrow.points = [_point(p), _point(t.position_at(tracks.stamp_s + ARROW_S))]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.1, 0.2, 0.2
        path = _marker(stamp, frame_id, 4 * t.id + 2, Marker.LINE_STRIP)
        path.points = [_point(t.position_at(s)) for s in times]
        path.scale.x = 0.05
        text = _marker(stamp, frame_id, 4 * t.id + 3, Marker.TEXT_VIEW_FACING)
        text.pose.position = _point(p + np.array([0.0, 0.0, d]))
        text.scale.z = 0.5
        text.text = f'{t.id}: {t.speed_mps:.2f} m/s'
        arr.markers += [body, arrow, path, text]
    return arr
