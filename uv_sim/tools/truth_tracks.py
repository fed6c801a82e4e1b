"""Tracks from a scene's truth (no rclpy): what a perfect tracker would publish on ``/obstacles``.

For the planner's tests and for a run that takes the tracker out of the loop (the runner's
``truth_tracks`` option): each moving obstacle at sim time t as one :class:`uv_planning.tracks.Track`
— its id the obstacle's index, its centre the middle of the bounding box of its shape where it is
then, its radius the distance from that centre to the farthest point of the shape (a circle in 2-D,
a sphere in 3-D that holds it), its velocity the centre's by a central difference.  In 3-D a
footprint over ``depth_range`` has its centre halfway down the range (a column without one: at the
surface, its sphere as wide as the footprint's circle).
"""

from __future__ import annotations

import math

import numpy as np

from uv_planning.tracks import Track, TrackSet
from uv_sim.scene import Scene

VELOCITY_DT_S = 0.05          # half the central difference's span [s]


def _points(scene: Scene, i: int) -> np.ndarray:
    """(N, 3) points (x, y, z = −depth) [m] whose bounding sphere holds obstacle ``i`` as it stands."""
    if scene.is_3d:
        s = scene.obstacle_solids[i]
        pts = []
        for cx, cy, depth, hl, hw, hh, yaw in s.boxes:
            c, sn = math.cos(yaw), math.sin(yaw)
            for a in (-hl, hl):
                for b in (-hw, hw):
                    for h in (-hh, hh):
                        pts.append([cx + c * a - sn * b, cy + sn * a + c * b, -(depth + h)])
        for cx, cy, depth, r in s.spheres:
            pts += [[cx + dx, cy + dy, -depth + dz] for dx, dy, dz in
                    ((r, 0, 0), (-r, 0, 0), (0, r, 0), (0, -r, 0), (0, 0, r), (0, 0, -r))]
        for (cx, cy, r, top, bottom) in s.circles:
            z = -(top + bottom) / 2.0 if math.isfinite(top) and math.isfinite(bottom) else 0.0
            half = (bottom - top) / 2.0 if math.isfinite(top) and math.isfinite(bottom) else 0.0
            pts += [[cx + r, cy, z - half], [cx - r, cy, z + half], [cx, cy + r, z], [cx, cy - r, z]]
        for poly, (top, bottom) in zip(s.polygons, s.polygon_depths):
            finite = math.isfinite(top) and math.isfinite(bottom)
            for zz in ((-top, -bottom) if finite else (0.0,)):
                pts += [[x, y, zz] for x, y in poly]
        return np.asarray(pts, float).reshape(-1, 3)
    g = scene.obstacle_geometry[i]
    pts = [[x + dx, y + dy, 0.0] for x, y, r in g.circles for dx, dy in ((r, 0), (-r, 0), (0, r), (0, -r))]
    for poly in g.polygons:
        pts += [[x, y, 0.0] for x, y in poly]
    return np.asarray(pts, float).reshape(-1, 3)


def _centre_radius(scene: Scene, i: int) -> tuple[np.ndarray, float]:
    """The bounding box's centre [m] and the radius [m] that holds the shape about it."""
    pts = _points(scene, i)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    g = scene.obstacle_solids[i] if scene.is_3d else scene.obstacle_geometry[i]
    radius = float(np.linalg.norm(pts - centre, axis=1).max())
    if not scene.is_3d and len(g.circles):            # a circle's own points are on its rim
        radius = max(radius, float(max(np.hypot(x - centre[0], y - centre[1]) + r for x, y, r in g.circles)))
    return centre, radius


def truth_tracks(scene: Scene, t_s: float) -> TrackSet:
    """The moving obstacles of ``scene`` (as loaded) at sim time ``t_s`` [s] as tracks stamped ``t_s``."""
    now, before, after = scene.at(t_s), scene.at(t_s - VELOCITY_DT_S), scene.at(t_s + VELOCITY_DT_S)
    tracks = []
    for i in scene.moving_indices:
        c, r = _centre_radius(now, i)
        v = (_centre_radius(after, i)[0] - _centre_radius(before, i)[0]) / (2.0 * VELOCITY_DT_S)
        tracks.append(Track(i, float(t_s), tuple(map(float, c)), tuple(map(float, v)), r, hits=10))
    return TrackSet.of(float(t_s), tracks)
