"""Scene files: loading, validation and exact geometry.

A scene (see ``interfaces.md``) is a flat, bounded area in the ``map`` frame (ENU, metres) with a
start, a goal and obstacles of five types.  Every obstacle is reduced to two primitive kinds:

* circles ``(cx, cy, r)``;
* simple polygons (vertex lists).  A wall of a ``polyline``, ``corner`` or ``half_rectangle`` is a
  rectangle ``thickness`` wide around its centre line, extended by ``thickness / 2`` at both ends so
  that the walls of a bend meet without a notch.

:func:`distance` gives the exact signed distance [m] from points to that geometry (negative inside)
and :mod:`uv_sim.radar` casts rays against the same primitives, so collisions, clearance and radar
returns all agree.

Three dimensions (``interfaces.md``, "Three dimensions"): an obstacle may carry ``depth_range``, the
types ``box`` and ``sphere`` and a ``seabed`` are added.  :attr:`Scene.solids` holds them as 3-D solids
(:mod:`uv_sim.solids`); :attr:`Scene.geometry` stays the 2-D footprint of every obstacle (for a 2-D
scene exactly what it always was).  No rclpy here.

Missions (``interfaces.md``, "Missions"): ``waypoints``, a list of ``{x, y, depth?, tolerance_m?}``
visited in order, then ``goal`` last if given (a scene with waypoints may leave ``goal`` out: its goal
is then the last waypoint).  :attr:`Scene.mission` is the whole list as
:class:`uv_planning.mission.Waypoint` s, the one type the planner flies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uv_planning.mission import Waypoint
from uv_sim.motion import Motion, parse_motion, rotate_about, to_body, uses_depth
from uv_sim.solids import Seabed, Solids, box_corners_xy, merge_solids, signed_distance

#: Largest area [m²] of the bounds: 2 km × 2 km (interfaces.md, "Missions"); the simulator's cost does
#: not grow with it (uv_sim.spatial), a mapper with a fixed grid refuses what it cannot hold.
MAX_BOUNDS_AREA_M2 = 4.0e6
#: Largest scene file [bytes]: 10 000 obstacles written out take under 1 MB.
MAX_FILE_BYTES = 8 * 1024 * 1024
#: Most YAML nodes a scene may hold once its aliases are expanded (a "billion laughs" file is refused).
MAX_YAML_NODES = 500_000
#: Most obstacles in a scene, and most points of one polygon or polyline.
MAX_OBSTACLES = 5000
MAX_POINTS_PER_OBSTACLE = 2000


class SceneError(ValueError):
    """A scene file is malformed; the message names the file, the place and the field."""


@dataclass(frozen=True)
class Bounds:
    """Axis-aligned scene bounds [m] in ``map``; outside is impassable."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def contains(self, x: float, y: float) -> bool:
        """True when (x, y) [m] lies inside the bounds (edges included)."""
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


@dataclass(frozen=True)
class Pose2D:
    """A start or goal: position [m], yaw [rad] (ENU, from +x), depth [m] (positive down)."""

    x: float
    y: float
    yaw: float = 0.0
    depth: float = 0.0


@dataclass
class Geometry:
    """Obstacles as primitives: ``circles`` (N, 3) = cx, cy, r [m]; ``polygons`` list of (K, 2)."""

    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    polygons: list[np.ndarray] = field(default_factory=list)

    @property
    def edges(self) -> np.ndarray:
        """All polygon edges as (E, 4) = x1, y1, x2, y2 [m]."""
        if not self.polygons:
            return np.zeros((0, 4))
        return np.concatenate(self.polygon_edges)

    @cached_property
    def polygon_edges(self) -> list[np.ndarray]:
        """Each polygon's edges (K, 4) = x1, y1, x2, y2 [m], computed once."""
        return [np.hstack([p, np.roll(p, -1, axis=0)]) for p in self.polygons]

    def is_empty(self) -> bool:
        """True when there is no obstacle at all."""
        return len(self.circles) == 0 and not self.polygons


@dataclass
class Scene:
    """A loaded, validated scene."""

    name: str
    bounds: Bounds
    start: Pose2D
    goal: Pose2D
    obstacles: list[dict[str, Any]]
    geometry: Geometry
    obstacle_geometry: list[Geometry]
    source: str = '<memory>'
    solids: Solids = field(default_factory=Solids)
    obstacle_solids: list[Solids] = field(default_factory=list)
    motions: list[Motion | None] = field(default_factory=list)    # per obstacle; None: static
    mission: list[Waypoint] = field(default_factory=list)     # the waypoints, then the goal (if given)
    waypoints_given: bool = False                              # the file has waypoints (else the goal alone)

    @property
    def moving_indices(self) -> list[int]:
        """Indices of the obstacles that carry a ``motion``."""
        return [i for i, m in enumerate(self.motions) if m is not None]

    @property
    def has_moving(self) -> bool:
        """True when some obstacle moves."""
        return any(m is not None for m in self.motions)

    @property
    def has_static(self) -> bool:
        """True when some obstacle (or, in 3-D, the seabed) stands still."""
        return len(self.moving_indices) < len(self.obstacles) or self.seabed is not None

    @cached_property
    def static_geometry(self) -> Geometry:
        """The 2-D footprints of the obstacles that do not move."""
        return merge([g for g, m in zip(self.obstacle_geometry, self.motions_or_none()) if m is None])

    @cached_property
    def static_solids(self) -> Solids:
        """The solids that do not move, and the seabed."""
        return merge_solids([s for s, m in zip(self.obstacle_solids, self.motions_or_none()) if m is None],
                            self.seabed)

    def motions_or_none(self) -> list[Motion | None]:
        """One motion (or None) per obstacle, also for a scene built without ``motions``."""
        return self.motions if len(self.motions) == len(self.obstacles) else [None] * len(self.obstacles)

    def at(self, t_s: float) -> Scene:
        """The scene as it stands at sim time ``t_s`` [s]: every moving obstacle's geometry and solid
        where its motion puts it (this scene itself when nothing moves: no rebuild).  Call it on the
        scene as loaded (a snapshot keeps the motions of the original).
        """
        if not self.has_moving:
            return self
        geo, sol = list(self.obstacle_geometry), list(self.obstacle_solids)
        for i in self.moving_indices:
            m = self.motions[i]
            off = m.offsets(t_s)[0]
            geo[i] = moved_geometry(geo[i], m.origin, off)
            sol[i] = moved_solids(sol[i], m.origin, off)
        moved = [geo[i] for i in self.moving_indices]
        return replace(self, geometry=merge([self.static_geometry, *moved]), obstacle_geometry=geo,
                       solids=merge_solids([self.static_solids, *(sol[i] for i in self.moving_indices)],
                                           self.seabed),
                       obstacle_solids=sol)

    def clearances(self, t_s: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances [m] from each point at its own time to the static obstacles (and, in 3-D,
        the seabed) and to the moving ones at that instant: two (N,) arrays, ``+inf`` for none.

        ``points`` are (N, 2) x, y in 2-D, (N, 3) ENU x, y, z in 3-D; ``t_s`` (N,) [s].  Exact: each
        point is carried back by the inverse of each moving obstacle's motion at its time.
        """
        pts = np.atleast_2d(np.asarray(points, float))
        t = np.broadcast_to(np.asarray(t_s, float), (len(pts),))
        if self.is_3d:
            static = signed_distance(self.static_solids, pts)
        else:
            static = distance(self.static_geometry, pts[:, :2])
        moving = np.full(len(pts), np.inf)
        for i in self.moving_indices:
            moving = np.minimum(moving, self.obstacle_clearance(i, t, pts))
        return static, moving

    def obstacle_clearance(self, i: int, t_s: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Signed distances [m] from each point (as in :meth:`clearances`) to obstacle ``i`` where it
        is at that point's time ``t_s`` (N,) [s].
        """
        pts = np.atleast_2d(np.asarray(points, float))
        m = self.motions_or_none()[i]
        off = m.offsets(np.broadcast_to(np.asarray(t_s, float), (len(pts),))) if m is not None \
            else np.zeros((len(pts), 4))
        pivot = m.origin[:2] if m is not None else np.zeros(2)
        local = to_body(pts[:, :2], pivot, off)
        if self.is_3d:
            local3 = np.column_stack([local, pts[:, 2] + off[:, 2]])      # z = -depth: a sinking one is lower
            return signed_distance(self.obstacle_solids[i], local3, False)
        return distance(self.obstacle_geometry[i], local)

    @property
    def seabed(self) -> Seabed | None:
        """The seabed, or None."""
        return self.solids.seabed

    @property
    def is_3d(self) -> bool:
        """True when the scene uses any 3-D field (depth_range, box, sphere, seabed)."""
        return self.seabed is not None or any(
            ob['type'] in ('box', 'sphere') or 'depth_range' in ob for ob in self.obstacles)

    def distance_3d(self, points_xyz: np.ndarray, with_seabed: bool = True) -> np.ndarray:
        """Signed 3-D distance [m] from ENU points (N, 3) to every solid and the seabed."""
        return signed_distance(self.solids, points_xyz, with_seabed)


# --------------------------------------------------------------------------------------------
# Geometry of the obstacle types
# --------------------------------------------------------------------------------------------

def wall_polygon(p0: np.ndarray, p1: np.ndarray, thickness_m: float) -> np.ndarray:
    """Rectangle of a straight wall from p0 to p1 [m], ``thickness_m`` wide, square ends."""
    d = np.asarray(p1, float) - np.asarray(p0, float)
    length = float(np.hypot(*d))
    u = d / length
    n = np.array([-u[1], u[0]]) * thickness_m / 2.0
    a = np.asarray(p0, float) - u * thickness_m / 2.0
    b = np.asarray(p1, float) + u * thickness_m / 2.0
    return np.array([a - n, b - n, b + n, a + n])


def _rot(deg: float) -> tuple[np.ndarray, np.ndarray]:
    th = math.radians(deg)
    u = np.array([math.cos(th), math.sin(th)])
    return u, np.array([-u[1], u[0]])


def corner_walls(vertex: np.ndarray, leg_length_m: float, orientation_deg: float) -> list:
    """The paper's type 2 "⌐": two legs from ``vertex``, along ``orientation_deg`` and +90°."""
    u, n = _rot(orientation_deg)
    v = np.asarray(vertex, float)
    return [(v, v + u * leg_length_m), (v, v + n * leg_length_m)]


def half_rectangle_walls(center: np.ndarray, width_m: float, depth_m: float,
                         orientation_deg: float) -> list:
    """The paper's type 3 "⊓": back wall of ``width_m`` centred on ``center``, side walls of
    ``depth_m``; the U opens toward ``orientation_deg``.
    """
    u, n = _rot(orientation_deg)
    c = np.asarray(center, float)
    a, b = c + n * width_m / 2.0, c - n * width_m / 2.0
    return [(a, b), (a, a + u * depth_m), (b, b + u * depth_m)]


def obstacle_geometry(ob: dict[str, Any]) -> Geometry:
    """Primitives of one validated obstacle description."""
    kind = ob['type']
    if kind == 'circle':
        return Geometry(circles=np.array([[*map(float, ob['center']), float(ob['radius'])]]))
    if kind == 'sphere':
        return Geometry(circles=np.array([[*map(float, ob['center'][:2]), float(ob['radius'])]]))
    if kind == 'box':
        return Geometry(polygons=[box_corners_xy(box_row(ob))])
    if kind == 'polygon':
        return Geometry(polygons=[np.asarray(ob['points'], float)])
    t = float(ob['thickness'])
    if kind == 'polyline':
        pts = np.asarray(ob['points'], float)
        walls = list(zip(pts[:-1], pts[1:]))
    elif kind == 'corner':
        walls = corner_walls(ob['vertex'], float(ob['leg_length']), float(ob['orientation_deg']))
    else:
        walls = half_rectangle_walls(ob['center'], float(ob['width']), float(ob['depth']),
                                     float(ob['orientation_deg']))
    return Geometry(polygons=[wall_polygon(a, b, t) for a, b in walls])


def box_row(ob: dict[str, Any]) -> np.ndarray:
    """A validated box as (cx, cy, depth, half length, half width, half height, yaw [rad])."""
    c, size = ob['center'], ob['size']
    return np.array([c[0], c[1], c[2], size[0] / 2.0, size[1] / 2.0, size[2] / 2.0,
                     math.radians(ob.get('orientation_deg', 0.0))])


def obstacle_solids(ob: dict[str, Any], footprint: Geometry) -> Solids:
    """The 3-D solid of one validated obstacle; a 2-D type is its footprint over ``depth_range``
    (the whole water column without one).
    """
    if ob['type'] == 'box':
        return Solids(boxes=box_row(ob)[None, :])
    if ob['type'] == 'sphere':
        return Solids(spheres=np.array([[*ob['center'], ob['radius']]], float))
    top, bottom = ob.get('depth_range', (-math.inf, math.inf))
    circles = np.hstack([footprint.circles, np.tile([top, bottom], (len(footprint.circles), 1))])
    return Solids(circles=circles, polygons=list(footprint.polygons),
                  polygon_depths=np.tile([top, bottom], (len(footprint.polygons), 1)).astype(float))


def moved_geometry(g: Geometry, pivot: np.ndarray, offset: np.ndarray) -> Geometry:
    """``g`` turned by ``offset[3]`` [rad] about ``pivot`` (x, y [m]) and moved by ``offset[:2]`` [m]."""
    p, shift, turn = np.asarray(pivot[:2], float), offset[:2], float(offset[3])
    circles = g.circles.copy()
    if len(circles):
        circles[:, :2] = rotate_about(circles[:, :2], p, turn, shift)
    return Geometry(circles=circles, polygons=[rotate_about(q, p, turn, shift) for q in g.polygons])


def moved_solids(s: Solids, pivot: np.ndarray, offset: np.ndarray) -> Solids:
    """``s`` turned by ``offset[3]`` [rad] about ``pivot`` (x, y [m]), moved by ``offset[:2]`` [m] and
    sunk by ``offset[2]`` [m] (a prism over the whole water column stays so).
    """
    p, shift, turn, sink = np.asarray(pivot[:2], float), offset[:2], float(offset[3]), float(offset[2])
    circles, boxes, spheres = s.circles.copy(), s.boxes.copy(), s.spheres.copy()
    if len(circles):
        circles[:, :2] = rotate_about(circles[:, :2], p, turn, shift)
        circles[:, 3:5] += sink
    if len(boxes):
        boxes[:, :2] = rotate_about(boxes[:, :2], p, turn, shift)
        boxes[:, 2] += sink
        boxes[:, 6] += turn
    if len(spheres):
        spheres[:, :2] = rotate_about(spheres[:, :2], p, turn, shift)
        spheres[:, 2] += sink
    return Solids(circles=circles, polygons=[rotate_about(q, p, turn, shift) for q in s.polygons],
                  polygon_depths=s.polygon_depths + sink, boxes=boxes, spheres=spheres, seabed=s.seabed)


def merge(parts: list[Geometry]) -> Geometry:
    """One geometry holding every primitive of ``parts``."""
    circles = [g.circles for g in parts if len(g.circles)]
    return Geometry(circles=np.concatenate(circles) if circles else np.zeros((0, 3)),
                    polygons=[p for g in parts for p in g.polygons])


# --------------------------------------------------------------------------------------------
# Exact distance
# --------------------------------------------------------------------------------------------

def _segment_distance(pts: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(N, E) distances [m] from points (N, 2) to segments (E, 4)."""
    a = edges[None, :, 0:2]
    d = edges[None, :, 2:4] - a
    w = pts[:, None, :] - a
    dd = np.maximum(np.einsum('nek,nek->ne', d, d), 1e-18)
    t = np.clip(np.einsum('nek,nek->ne', w, d) / dd, 0.0, 1.0)
    diff = w - t[..., None] * d
    return np.sqrt(np.einsum('nek,nek->ne', diff, diff))


def _inside_polygon(pts: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test against a polygon's edges (K, 4), (N,) booleans."""
    x, y = pts[:, 0:1], pts[:, 1:2]
    x1, y1, x2, y2 = (edges[None, :, i] for i in range(4))
    crosses = (y1 > y) != (y2 > y)
    with np.errstate(divide='ignore', invalid='ignore'):
        xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return (np.count_nonzero(crosses & (x < xi), axis=1) % 2) == 1


def distance(geometry: Geometry, points: np.ndarray) -> np.ndarray:
    """Signed distance [m], shape (N,), from points (N, 2) or (2,) to the nearest surface.

    Negative inside an obstacle, ``+inf`` when the scene has no obstacle.
    """
    pts = np.atleast_2d(np.asarray(points, float))
    best = np.full(len(pts), np.inf)
    if len(geometry.circles):
        c = geometry.circles
        dc = np.hypot(pts[:, None, 0] - c[None, :, 0], pts[:, None, 1] - c[None, :, 1]) - c[None, :, 2]
        best = np.minimum(best, dc.min(axis=1))
    for edges in geometry.polygon_edges:
        d = _segment_distance(pts, edges).min(axis=1)
        d = np.where(_inside_polygon(pts, edges), -d, d)
        best = np.minimum(best, d)
    return best


# --------------------------------------------------------------------------------------------
# Loading and validation
# --------------------------------------------------------------------------------------------

_FIELDS: dict[str, dict[str, str]] = {
    'circle': {'center': 'point', 'radius': 'positive'},
    'polyline': {'points': 'points2', 'thickness': 'positive'},
    'polygon': {'points': 'points3'},
    'corner': {'vertex': 'point', 'leg_length': 'positive', 'orientation_deg': 'number',
               'thickness': 'positive'},
    'half_rectangle': {'center': 'point', 'width': 'positive', 'depth': 'positive',
                       'orientation_deg': 'number', 'thickness': 'positive'},
    'box': {'center': 'point3', 'size': 'size3'},
    'sphere': {'center': 'point3', 'radius': 'positive'},
}
#: Optional fields per type, with their rule; every 2-D type may be limited to a depth range.
_OPTIONAL: dict[str, dict[str, str]] = {
    **{k: {'depth_range': 'depth_range'} for k in ('circle', 'polyline', 'polygon', 'corner', 'half_rectangle')},
    'box': {'orientation_deg': 'number'},
    'sphere': {},
}
_TOP_LEVEL = {'name', 'bounds', 'start', 'goal', 'obstacles', 'seabed', 'waypoints'}
_WAYPOINT_FIELDS = ('x', 'y', 'depth', 'tolerance_m')
#: Most waypoints in a scene.
MAX_WAYPOINTS = 10_000
_POSE_FIELDS = {'x', 'y', 'yaw', 'depth'}
_BOUNDS_FIELDS = ('x_min', 'y_min', 'x_max', 'y_max')


class _Checker:
    """Builds error messages that name the file, the place and the field."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, msg: str) -> SceneError:
        return SceneError(f'{self.source}: {where}: {msg}')

    def number(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(where, f'must be a finite number, got {value!r}')
        return float(value)

    def positive(self, value: Any, where: str) -> float:
        v = self.number(value, where)
        if v <= 0.0:
            raise self.fail(where, f'must be > 0, got {v:g}')
        return v

    def point(self, value: Any, where: str) -> list[float]:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(where, f'must be a point [x, y], got {value!r}')
        return [self.number(v, f'{where}[{i}]') for i, v in enumerate(value)]

    def point3(self, value: Any, where: str) -> list[float]:
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise self.fail(where, f'must be a point [x, y, depth], got {value!r}')
        return [self.number(v, f'{where}[{i}]') for i, v in enumerate(value)]

    def size3(self, value: Any, where: str) -> list[float]:
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise self.fail(where, f'must be [length, width, height], got {value!r}')
        return [self.positive(v, f'{where}[{i}]') for i, v in enumerate(value)]

    def depth_range(self, value: Any, where: str) -> list[float]:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(where, f'must be [top, bottom] depths, got {value!r}')
        top, bottom = (self.number(v, f'{where}[{i}]') for i, v in enumerate(value))
        if top < 0.0:
            raise self.fail(where, f'top must be >= 0 (depth, positive down), got {top:g}')
        if bottom <= top:
            raise self.fail(where, f'must be ordered [top, bottom] with top < bottom, got [{top:g}, {bottom:g}]')
        return [top, bottom]

    def points(self, value: Any, where: str, minimum: int) -> list[list[float]]:
        if not isinstance(value, (list, tuple)) or len(value) < minimum:
            raise self.fail(where, f'must be a list of at least {minimum} points [x, y]')
        if len(value) > MAX_POINTS_PER_OBSTACLE:
            raise self.fail(where, f'has {len(value)} points; at most {MAX_POINTS_PER_OBSTACLE} per obstacle '
                            '(split it into several obstacles)')
        pts = [self.point(p, f'{where}[{i}]') for i, p in enumerate(value)]
        for i in range(1, len(pts)):
            if pts[i] == pts[i - 1]:
                raise self.fail(f'{where}[{i}]', 'repeats the previous point')
        return pts

    def mapping(self, data: dict, key: str, where: str) -> dict:
        if key not in data:
            raise self.fail(where, f'missing field "{key}"')
        if not isinstance(data[key], dict):
            raise self.fail(f'{where}.{key}' if where != 'scene' else key, 'must be a mapping')
        return data[key]

    def known(self, data: dict, allowed: set[str] | tuple, where: str) -> None:
        extra = set(data) - set(allowed)
        if extra:
            raise self.fail(where, f'unknown field(s) {sorted(map(str, extra))}; expected some of {sorted(allowed)}')

    def value(self, rule: str, value: Any, where: str) -> Any:
        if rule == 'points2':
            return self.points(value, where, 2)
        if rule == 'points3':
            return self.points(value, where, 3)
        return getattr(self, rule)(value, where)


def _segments_cross(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    """True when segments p1p2 and q1q2 [m] intersect or touch."""
    def orient(a, b, c) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    def on(a, b, c) -> bool:
        return min(a[0], b[0]) - 1e-12 <= c[0] <= max(a[0], b[0]) + 1e-12 and \
            min(a[1], b[1]) - 1e-12 <= c[1] <= max(a[1], b[1]) + 1e-12
    d1, d2, d3, d4 = orient(q1, q2, p1), orient(q1, q2, p2), orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True
    return any(abs(d) <= 1e-12 and on(a, b, c) for d, a, b, c in
               ((d1, q1, q2, p1), (d2, q1, q2, p2), (d3, p1, p2, q1), (d4, p1, p2, q2)))


def _check_polygon(chk: _Checker, where: str, pts: list[list[float]]) -> None:
    """Refuse a zero-area or self-intersecting polygon (the radar would miss it)."""
    p = np.asarray(pts, float)
    q = np.roll(p, -1, axis=0)
    area = 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
    scale = float(np.ptp(p, axis=0).max()) ** 2
    if abs(area) <= 1e-9 * max(scale, 1e-12):
        raise chk.fail(where, 'has zero area (collinear or repeated points)')
    n = len(p)
    lo, hi = np.minimum(p, q) - 1e-12, np.maximum(p, q) + 1e-12
    # only edge pairs whose bounding boxes overlap can meet: the exact test runs on those alone
    overlap = np.triu((lo[:, None, 0] <= hi[None, :, 0]) & (lo[None, :, 0] <= hi[:, None, 0])
                      & (lo[:, None, 1] <= hi[None, :, 1]) & (lo[None, :, 1] <= hi[:, None, 1]), k=2)
    overlap[0, n - 1] = False                                   # adjacent through the closing edge
    for i, j in zip(*np.nonzero(overlap)):
        if _segments_cross(p[i], q[i], p[j], q[j]):
            raise chk.fail(where, f'is self-intersecting (edges {i} and {j} meet)')


def _check_obstacle(chk: _Checker, i: int, ob: Any) -> dict[str, Any]:
    where = f'obstacles[{i}]'
    if not isinstance(ob, dict):
        raise chk.fail(where, 'must be a mapping with a "type"')
    kind = ob.get('type')
    if kind not in _FIELDS:
        raise chk.fail(f'{where}.type', f'unknown type {kind!r}; expected one of {sorted(_FIELDS)}')
    out: dict[str, Any] = {'type': kind}
    for name, rule in _FIELDS[kind].items():
        if name not in ob:
            raise chk.fail(where, f'missing field "{name}" for type {kind}')
        out[name] = chk.value(rule, ob[name], f'{where}.{name}')
    for name, rule in _OPTIONAL[kind].items():
        if name in ob:
            out[name] = chk.value(rule, ob[name], f'{where}.{name}')
    extra = set(ob) - set(_FIELDS[kind]) - set(_OPTIONAL[kind]) - {'type', 'name', 'motion'}
    if extra:
        raise chk.fail(where, f'unknown field(s) {sorted(map(str, extra))} for type {kind}')
    if kind == 'polygon':
        _check_polygon(chk, f'{where}.points', out['points'])
    if 'motion' in ob:
        out['motion'] = ob['motion']
    return out


def reference_point(ob: dict[str, Any]) -> list[float]:
    """The point a validated obstacle's motion moves [x, y, depth]: its ``center``, ``vertex`` or
    first point; the depth of a box's or sphere's centre, of the top of a ``depth_range``, else 0.
    """
    xy = ob.get('center', ob.get('vertex', ob['points'][0] if 'points' in ob else None))
    if ob['type'] in ('box', 'sphere'):
        return [float(v) for v in xy]
    return [float(xy[0]), float(xy[1]), float(ob['depth_range'][0]) if 'depth_range' in ob else 0.0]


def _check_motions(chk: _Checker, obstacles: list[dict[str, Any]], is_3d: bool) -> list[Motion | None]:
    """Each obstacle's validated motion (None without one)."""
    out: list[Motion | None] = []
    for i, ob in enumerate(obstacles):
        if 'motion' not in ob:
            out.append(None)
            continue
        where = f'obstacles[{i}].motion'
        m = parse_motion(ob['motion'], where, reference_point(ob), chk.fail, chk.number)
        if not is_3d and uses_depth(ob['motion']):
            raise chk.fail(where, 'a depth (a third value) in a 2-D scene; give [x, y] values')
        out.append(m)
    return out


def _check_seabed(chk: _Checker, raw: Any) -> Seabed:
    if not isinstance(raw, dict):
        raise chk.fail('seabed', 'must be a mapping')
    chk.known(raw, {'depth', 'slope_x', 'slope_y', 'hills'}, 'seabed')
    if 'depth' not in raw:
        raise chk.fail('seabed', 'missing field "depth"')
    depth = chk.positive(raw['depth'], 'seabed.depth')
    slopes = [chk.number(raw.get(k, 0.0), f'seabed.{k}') for k in ('slope_x', 'slope_y')]
    hills_raw = raw.get('hills') or []
    if not isinstance(hills_raw, list):
        raise chk.fail('seabed.hills', 'must be a list')
    hills = []
    for j, h in enumerate(hills_raw):
        w = f'seabed.hills[{j}]'
        if not isinstance(h, dict):
            raise chk.fail(w, 'must be a mapping {center, height, radius}')
        chk.known(h, {'center', 'height', 'radius'}, w)
        for k in ('center', 'height', 'radius'):
            if k not in h:
                raise chk.fail(w, f'missing field "{k}"')
        hills.append([*chk.point(h['center'], f'{w}.center'), chk.number(h['height'], f'{w}.height'),
                      chk.positive(h['radius'], f'{w}.radius')])
    return Seabed(depth, slopes[0], slopes[1], np.array(hills, float).reshape(-1, 4))


def parse_scene(data: Any, source: str = '<memory>') -> Scene:
    """Validate a scene mapping (as read from YAML) and build its geometry (2-D and 3-D).

    Raises:
        SceneError: naming ``source``, the obstacle index and the field at fault.
    """
    chk = _Checker(source)
    if not isinstance(data, dict):
        raise chk.fail('scene', 'the file must hold a mapping')
    chk.known(data, _TOP_LEVEL, 'scene')
    b = chk.mapping(data, 'bounds', 'scene')
    bounds = Bounds(*(chk.number(b.get(k), f'bounds.{k}') if k in b
                      else _missing(chk, 'bounds', k) for k in _BOUNDS_FIELDS))
    chk.known(b, _BOUNDS_FIELDS, 'bounds')
    if bounds.x_max <= bounds.x_min or bounds.y_max <= bounds.y_min:
        raise chk.fail('bounds', 'x_max must exceed x_min and y_max exceed y_min')
    w, h = bounds.x_max - bounds.x_min, bounds.y_max - bounds.y_min
    if w * h > MAX_BOUNDS_AREA_M2:
        raise chk.fail('bounds', f'{w:g} m x {h:g} m is {w * h / 0.01:.3g} cells of a 0.1 m grid '
                       f'(about {w * h / 0.01 * 10 / 1e9:.3g} GB in the mapper); make the area at most '
                       f'{MAX_BOUNDS_AREA_M2:g} m², or coarsen the mapper resolution and split the scene')
    poses = {}
    raw_wps = data.get('waypoints')
    if raw_wps is not None and (not isinstance(raw_wps, list) or len(raw_wps) > MAX_WAYPOINTS):
        raise chk.fail('waypoints', f'must be a list of at most {MAX_WAYPOINTS} waypoints '
                       '{x, y, depth?, tolerance_m?}')
    raw_wps = raw_wps or []
    keys = ('start', 'goal') if 'goal' in data or not raw_wps else ('start',)
    for key in keys:
        p = chk.mapping(data, key, 'scene')
        chk.known(p, _POSE_FIELDS, key)
        vals = {k: chk.number(p[k], f'{key}.{k}') if k in p else _missing(chk, key, k)
                for k in ('x', 'y')}
        vals['yaw'] = chk.number(p.get('yaw', 0.0), f'{key}.yaw')
        default_depth = poses['start'].depth if key == 'goal' else 0.0     # goal: the start's depth
        vals['depth'] = chk.number(p.get('depth', default_depth), f'{key}.depth')
        if vals['depth'] < 0.0:
            raise chk.fail(f'{key}.depth', f'must be >= 0 (positive down), got {vals["depth"]:g}')
        poses[key] = Pose2D(**vals)
        if not bounds.contains(vals['x'], vals['y']):
            raise chk.fail(key, f'({vals["x"]:g}, {vals["y"]:g}) lies outside the bounds')
    waypoints = [_check_waypoint(chk, i, w, bounds) for i, w in enumerate(raw_wps)]
    if 'goal' not in poses:                              # the last waypoint is the goal
        last = waypoints[-1]
        poses['goal'] = Pose2D(last.x, last.y, 0.0, last.depth_m if last.depth_m is not None else poses['start'].depth)
    checked = dict(poses) if 'goal' in data or not waypoints else {'start': poses['start']}
    for i, w in enumerate(waypoints):
        checked[f'waypoints[{i}]'] = Pose2D(w.x, w.y, 0.0, w.depth_m if w.depth_m is not None else poses['start'].depth)
    raw = data.get('obstacles', [])
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise chk.fail('obstacles', 'must be a list')
    if len(raw) > MAX_OBSTACLES:
        raise chk.fail('obstacles', f'{len(raw)} obstacles; at most {MAX_OBSTACLES} per scene')
    obstacles = [_check_obstacle(chk, i, ob) for i, ob in enumerate(raw)]
    seabed = _check_seabed(chk, data['seabed']) if data.get('seabed') is not None else None
    motions = _check_motions(chk, obstacles, seabed is not None or any(
        ob['type'] in ('box', 'sphere') or 'depth_range' in ob for ob in obstacles))
    parts = [obstacle_geometry(ob) for ob in obstacles]
    solid_parts = [obstacle_solids(ob, g) for ob, g in zip(obstacles, parts)]
    for i, (ob, g, sol) in enumerate(zip(obstacles, parts, solid_parts)):
        for key in checked:
            p = checked[key]
            if ob['type'] in ('box', 'sphere') or 'depth_range' in ob:
                inside = signed_distance(sol, [p.x, p.y, -p.depth], False)[0] <= 0.0
            else:
                inside = distance(g, np.array([[p.x, p.y]]))[0] <= 0.0
            if inside:
                raise chk.fail(f'obstacles[{i}]', f'contains the {key} ({p.x:g}, {p.y:g}, depth {p.depth:g})'
                               if 'depth_range' in ob or ob['type'] in ('box', 'sphere')
                               else f'contains the {key} ({p.x:g}, {p.y:g})')
    if seabed is not None:
        for key in checked:
            p = checked[key]
            floor = float(seabed.depth_at(p.x, p.y))
            if p.depth >= floor:
                raise chk.fail(f'{key}.depth', f'{p.depth:g} m is not above the seabed there ({floor:.3g} m)')
    name = data.get('name', Path(source).stem)
    if not isinstance(name, str) or not name:
        raise chk.fail('name', 'must be a non-empty string')
    scene = Scene(name=name, bounds=bounds, start=poses['start'], goal=poses['goal'],
                  obstacles=obstacles, geometry=merge(parts), obstacle_geometry=parts,
                  source=source, solids=merge_solids(solid_parts, seabed), obstacle_solids=solid_parts,
                  motions=motions, waypoints_given=bool(waypoints))
    if scene.is_3d:
        for key in checked:
            if checked[key].depth <= 0.0:
                raise chk.fail(f'{key}.depth', 'must be > 0 in a 3-D scene (below the surface)')
    goal = poses['goal']
    scene.mission = waypoints + ([Waypoint(goal.x, goal.y, goal.depth if scene.is_3d else None)]
                                 if 'goal' in data or not waypoints else [])
    return scene


def _check_waypoint(chk: _Checker, i: int, raw: Any, bounds: Bounds) -> Waypoint:
    """A scene's ``waypoints[i]``: a mapping of x, y [m] (inside the bounds), depth [m] (>= 0,
    positive down) and tolerance_m [m] (> 0), both optional.
    """
    where = f'waypoints[{i}]'
    if not isinstance(raw, dict):
        raise chk.fail(where, f'must be a mapping {{x, y, depth?, tolerance_m?}}, got {raw!r}')
    chk.known(raw, _WAYPOINT_FIELDS, where)
    x, y = (chk.number(raw[k], f'{where}.{k}') if k in raw else _missing(chk, where, k) for k in ('x', 'y'))
    depth = chk.number(raw['depth'], f'{where}.depth') if 'depth' in raw else None
    if depth is not None and depth < 0.0:
        raise chk.fail(f'{where}.depth', f'must be >= 0 (positive down), got {depth:g}')
    tol = chk.positive(raw['tolerance_m'], f'{where}.tolerance_m') if 'tolerance_m' in raw else None
    if not bounds.contains(x, y):
        raise chk.fail(where, f'({x:g}, {y:g}) lies outside the bounds')
    return Waypoint(x, y, depth, tol)


def check_start_clearance(scene: Scene, hull_radius_m: float) -> None:
    """Refuse a scene whose start is closer than the hull radius [m] to an obstacle (or the seabed).

    Raises:
        SceneError: naming the obstacle (or the seabed) and the distance.
    """
    s = scene.start
    for i, (g, sol) in enumerate(zip(scene.obstacle_geometry, scene.obstacle_solids)):
        d = (float(signed_distance(sol, [s.x, s.y, -s.depth], False)[0]) if scene.is_3d
             else float(distance(g, [s.x, s.y])[0]))
        if d < hull_radius_m:
            raise SceneError(f'{scene.source}: obstacles[{i}]: {d:.3g} m from the start, closer than the '
                             f'hull radius {hull_radius_m:g} m')
    if scene.seabed is not None:
        alt = float(scene.seabed.depth_at(s.x, s.y)) - s.depth
        if alt < hull_radius_m:
            raise SceneError(f'{scene.source}: start.depth: {alt:.3g} m above the seabed, less than the '
                             f'hull radius {hull_radius_m:g} m')


def _missing(chk: _Checker, where: str, key: str) -> float:
    raise chk.fail(where, f'missing field "{key}"')


class _UniqueKeyLoader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):   # libyaml's parser where built
    """A SafeLoader that refuses a mapping holding the same key twice."""


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f'duplicate key {key!r} (line {key_node.start_mark.line + 1}; first on line '
                f'{seen[key].start_mark.line + 1})', key_node.start_mark)
        seen[key] = key_node
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def _check_expanded_size(root: yaml.Node, path: Path) -> None:
    """Refuse a YAML document whose aliases expand past :data:`MAX_YAML_NODES` nodes, or loop."""
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()

    def size(node: yaml.Node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in open_nodes:
            raise SceneError(f'{path}: a YAML alias refers to a node that contains it (a recursive document)')
        open_nodes.add(key)
        if isinstance(node, yaml.SequenceNode):
            n = 1 + sum(size(c) for c in node.value)
        elif isinstance(node, yaml.MappingNode):
            n = 1 + sum(size(k) + size(v) for k, v in node.value)
        else:
            n = 1
        open_nodes.discard(key)
        if n > MAX_YAML_NODES:
            raise SceneError(f'{path}: its YAML aliases expand to more than {MAX_YAML_NODES} values '
                             '(a scene needs a few thousand)')
        sizes[key] = n
        return n

    size(root)


def _check_obstacle_count(root: yaml.Node, path: Path) -> None:
    """Refuse more than :data:`MAX_OBSTACLES` obstacles before building any of them."""
    if not isinstance(root, yaml.MappingNode):
        return
    for k, v in root.value:
        if isinstance(k, yaml.ScalarNode) and k.value == 'obstacles' and isinstance(v, yaml.SequenceNode) \
                and len(v.value) > MAX_OBSTACLES:
            raise SceneError(f'{path}: obstacles: {len(v.value)} obstacles; at most {MAX_OBSTACLES} per scene')


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene YAML file.

    Raises:
        SceneError: the file is unreadable, not UTF-8 text, not YAML (or holds a key twice), or
        malformed (the message says where).
    """
    path = Path(path)
    try:
        with path.open('rb') as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise SceneError(f'{path}: cannot read: {exc.strerror or exc}') from exc
    if len(raw) > MAX_FILE_BYTES:
        raise SceneError(f'{path}: larger than {MAX_FILE_BYTES // (1024 * 1024)} MiB; a scene file is '
                         'a few kB (10 000 obstacles take under 1 MB)')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise SceneError(f'{path}: not UTF-8 text (byte {exc.start}); a scene is a YAML text file') from exc
    if '\x00' in text:
        raise SceneError(f'{path}: holds NUL bytes: a binary file, not a YAML scene')
    try:
        loader = _UniqueKeyLoader(text)
        try:
            node = loader.get_single_node()
            if node is not None:
                _check_expanded_size(node, path)
                _check_obstacle_count(node, path)
                data = loader.construct_document(node)
            else:
                data = None
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        raise SceneError(f'{path}: not valid YAML: {" ".join(str(exc).split())}') from exc
    except RecursionError:
        raise SceneError(f'{path}: YAML nested too deeply for a scene') from None
    return parse_scene(data, str(path))
