"""Scene files: loading, validation and exact geometry.

A scene (see ``interfaces.md``) is a flat, bounded area in the ``map`` frame (ENU, metres) with a
start, a goal and obstacles of five types.  Every obstacle is reduced to two primitive kinds:

* circles ``(cx, cy, r)``;
* simple polygons (vertex lists).  A wall of a ``polyline``, ``corner`` or ``half_rectangle`` is a
  rectangle ``thickness`` wide around its centre line, extended by ``thickness / 2`` at both ends so
  that the walls of a bend meet without a notch.

:func:`distance` gives the exact signed distance [m] from points to that geometry (negative inside)
and :mod:`uv_sim.radar` casts rays against the same primitives, so collisions, clearance and radar
returns all agree.  No rclpy here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml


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
}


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

    def points(self, value: Any, where: str, minimum: int) -> list[list[float]]:
        if not isinstance(value, (list, tuple)) or len(value) < minimum:
            raise self.fail(where, f'must be a list of at least {minimum} points [x, y]')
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
        fw = f'{where}.{name}'
        if rule == 'point':
            out[name] = chk.point(ob[name], fw)
        elif rule == 'points2':
            out[name] = chk.points(ob[name], fw, 2)
        elif rule == 'points3':
            out[name] = chk.points(ob[name], fw, 3)
        elif rule == 'positive':
            out[name] = chk.positive(ob[name], fw)
        else:
            out[name] = chk.number(ob[name], fw)
    extra = set(ob) - set(_FIELDS[kind]) - {'type', 'name'}
    if extra:
        raise chk.fail(where, f'unknown field(s) {sorted(extra)} for type {kind}')
    return out


def parse_scene(data: Any, source: str = '<memory>') -> Scene:
    """Validate a scene mapping (as read from YAML) and build its geometry.

    Raises:
        SceneError: naming ``source``, the obstacle index and the field at fault.
    """
    chk = _Checker(source)
    if not isinstance(data, dict):
        raise chk.fail('scene', 'the file must hold a mapping')
    b = chk.mapping(data, 'bounds', 'scene')
    bounds = Bounds(*(chk.number(b.get(k), f'bounds.{k}') if k in b
                      else _missing(chk, 'bounds', k) for k in ('x_min', 'y_min', 'x_max', 'y_max')))
    if bounds.x_max <= bounds.x_min or bounds.y_max <= bounds.y_min:
        raise chk.fail('bounds', 'x_max must exceed x_min and y_max exceed y_min')
    poses = {}
    for key in ('start', 'goal'):
        p = chk.mapping(data, key, 'scene')
        vals = {k: chk.number(p[k], f'{key}.{k}') if k in p else _missing(chk, key, k)
                for k in ('x', 'y')}
        for opt in ('yaw', 'depth'):
            vals[opt] = chk.number(p.get(opt, 0.0), f'{key}.{opt}')
        if vals['depth'] < 0.0:
            raise chk.fail(f'{key}.depth', f'must be >= 0 (positive down), got {vals["depth"]:g}')
        poses[key] = Pose2D(**vals)
        if not bounds.contains(vals['x'], vals['y']):
            raise chk.fail(key, f'({vals["x"]:g}, {vals["y"]:g}) lies outside the bounds')
    raw = data.get('obstacles', [])
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise chk.fail('obstacles', 'must be a list')
    obstacles = [_check_obstacle(chk, i, ob) for i, ob in enumerate(raw)]
    parts = [obstacle_geometry(ob) for ob in obstacles]
    for i, g in enumerate(parts):
        for key in ('start', 'goal'):
            p = poses[key]
            if distance(g, np.array([[p.x, p.y]]))[0] <= 0.0:
                raise chk.fail(f'obstacles[{i}]', f'contains the {key} ({p.x:g}, {p.y:g})')
    name = data.get('name', Path(source).stem)
    if not isinstance(name, str) or not name:
        raise chk.fail('name', 'must be a non-empty string')
    return Scene(name=name, bounds=bounds, start=poses['start'], goal=poses['goal'],
                 obstacles=obstacles, geometry=merge(parts), obstacle_geometry=parts,
                 source=source)


def _missing(chk: _Checker, where: str, key: str) -> float:
    raise chk.fail(where, f'missing field "{key}"')


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene YAML file.

    Raises:
        SceneError: the file is unreadable, not YAML, or malformed (the message says where).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise SceneError(f'{path}: cannot read: {exc.strerror or exc}') from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SceneError(f'{path}: not valid YAML: {exc}') from exc
    return parse_scene(data, str(path))
