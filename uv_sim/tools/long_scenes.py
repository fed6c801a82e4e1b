"""Long missions (issue 26): seeded scene generators, the mission loader and the route check (no rclpy).

Four kinds, each a function of a seed (the same seed and options give the same scene) and written
with a comment saying why it exists (``config/scenes/long/``, ``python -m uv_sim.tools.long_scenes``):

* :func:`transit` — a ≥ 1 km transit through a corridor of obstacles (2-D), with waypoints;
* :func:`lawnmower` — a survey of lanes, waypoints at the lane ends, obstacles on the lanes (2-D);
* :func:`seabed_transit` — a 3-D transit over a seabed of many hills, with obstacles standing on it;
* :func:`wide` — a 2 km × 2 km area with ~200 obstacles (the memory figure's scene).

:func:`check_route` proves a mission feasible: on a grid over the bounds a cell is free when the
exact distance from its centre to every obstacle (and, in 3-D, a lower bound of the distance to the
seabed) is at least the passing distance plus half the cell's diagonal, so every point of a free cell
keeps the passing distance (distance is 1-Lipschitz), and so does the straight step between two
neighbouring free cells; the start, each waypoint and the goal must lie in free cells of one
connected component.  In 2-D the grid's A* (``uv_planning.astar``) then gives each leg's shortest
length, the reference a run's path is judged against.  The grid is rasterised obstacle by obstacle
(each marks only the cells near it), so a 2 km scene costs its cells, not cells × obstacles.

:func:`parse_mission` reads the ``waypoints`` of ``interfaces.md`` ("Missions") next to the scene;
until ``uv_sim.scene`` parses them itself it takes them out before :func:`uv_sim.scene.parse_scene`.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uv_sim.scene import Geometry, Scene, SceneError, distance, obstacle_geometry, parse_scene
from uv_sim.solids import Solids, signed_distance
from uv_sim.spatial import LocalSolids

PASSING_M = 2.0        # clearance every long scene must leave a route with [m]
KEEP_CLEAR_M = 6.0     # no obstacle this close [m] to the start, a waypoint or the goal
MIN_DEPTH_M = 1.0      # a 3-D route stays at least this deep [m] (the planner's min_depth_m)


# --------------------------------------------------------------------------------------------
# Missions: the scene and its waypoints
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Waypoint:
    """A point to pass [m] (map), its depth [m] (None: keep the depth) and tolerance [m] (None: the
    planner's goal tolerance).
    """

    x: float
    y: float
    depth: float | None = None
    tolerance_m: float | None = None


@dataclass(frozen=True)
class Mission:
    """A scene with its waypoints, visited in order, then the scene's goal."""

    scene: Scene
    waypoints: tuple[Waypoint, ...]

    def targets(self) -> list[tuple[float, float, float]]:
        """Start, each waypoint, goal as (x, y, depth) [m] (a waypoint without depth keeps the last)."""
        s, g = self.scene.start, self.scene.goal
        out = [(s.x, s.y, s.depth)]
        for w in self.waypoints:
            out.append((w.x, w.y, out[-1][2] if w.depth is None else w.depth))
        out.append((g.x, g.y, g.depth))
        return out


def _waypoints(raw: Any, scene: Scene, source: str) -> tuple[Waypoint, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise SceneError(f'{source}: waypoints: must be a list of {{x, y[, depth, tolerance_m]}}')
    out = []
    for i, w in enumerate(raw):
        where = f'{source}: waypoints[{i}]'
        if not isinstance(w, dict) or not {'x', 'y'} <= set(w) or set(w) - {'x', 'y', 'depth', 'tolerance_m'}:
            raise SceneError(f'{where}: must be a mapping {{x, y[, depth, tolerance_m]}}, got {w!r}')
        vals = {}
        for k, v in w.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SceneError(f'{where}.{k}: must be a finite number, got {v!r}')
            vals[k] = float(v)
        if vals.get('depth', 0.0) < 0.0 or vals.get('tolerance_m', 1.0) <= 0.0:
            raise SceneError(f'{where}: depth must be >= 0 and tolerance_m > 0')
        if not scene.bounds.contains(vals['x'], vals['y']):
            raise SceneError(f'{where}: ({vals["x"]:g}, {vals["y"]:g}) lies outside the bounds')
        out.append(Waypoint(vals['x'], vals['y'], vals.get('depth'), vals.get('tolerance_m')))
    return tuple(out)


def parse_mission(data: dict[str, Any], source: str = '<memory>') -> Mission:
    """A scene mapping with ``waypoints`` (interfaces.md, "Missions") as a :class:`Mission`.

    Raises:
        SceneError: the scene or a waypoint is malformed (one line naming it).
    """
    if not isinstance(data, dict):
        raise SceneError(f'{source}: scene: the file must hold a mapping')
    try:
        scene = parse_scene(data, source)                       # a scene.py that knows waypoints
    except SceneError as exc:
        if 'waypoints' not in data or "'waypoints'" not in str(exc):
            raise
        scene = parse_scene({k: v for k, v in data.items() if k != 'waypoints'}, source)
    return Mission(scene, _waypoints(data.get('waypoints'), scene, source))


def load_mission(path: str | Path) -> Mission:
    """Read a scene file with its waypoints.

    Raises:
        SceneError: unreadable or malformed (one line).
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise SceneError(f'{path}: cannot read a scene: {" ".join(str(exc).split())}') from None
    return parse_mission(data, str(path))


# --------------------------------------------------------------------------------------------
# The route check
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RouteCheck:
    """Whether the start, waypoints and goal are joined by cells keeping ``passing_m`` [m] on a grid of
    ``resolution_m`` [m]; each leg's shortest length on it [m] (2-D; empty in 3-D); why not.
    """

    feasible: bool
    resolution_m: float
    passing_m: float
    legs_m: tuple[float, ...] = ()
    reason: str = ''

    @property
    def length_m(self) -> float | None:
        """The whole route's shortest length [m] on the grid (2-D), or None."""
        return float(sum(self.legs_m)) if self.feasible and self.legs_m else None


def _axis(lo: float, hi: float, res: float) -> np.ndarray:
    return np.arange(lo + res / 2.0, hi, res)


def _primitives(scene: Scene) -> list[Geometry]:
    """The static footprints of a 2-D scene, one primitive each."""
    g = scene.static_geometry
    return [Geometry(circles=c[None, :]) for c in g.circles] + [Geometry(polygons=[p]) for p in g.polygons]


def free_cells_2d(scene: Scene, res_m: float, passing_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(free (ny, nx) bool, xs, ys): cells whose every point keeps ``passing_m`` from every static obstacle."""
    b = scene.bounds
    xs, ys = _axis(b.x_min, b.x_max, res_m), _axis(b.y_min, b.y_max, res_m)
    free = np.ones((len(ys), len(xs)), bool)
    thr = passing_m + res_m * math.sqrt(2.0) / 2.0
    for prim in _primitives(scene):
        pts = prim.circles[:, :2] if len(prim.circles) else prim.polygons[0]
        r = prim.circles[0, 2] if len(prim.circles) else 0.0
        lo, hi = pts.min(axis=0) - r - thr, pts.max(axis=0) + r + thr
        i0, i1 = np.searchsorted(xs, lo[0]), np.searchsorted(xs, hi[0], side='right')
        j0, j1 = np.searchsorted(ys, lo[1]), np.searchsorted(ys, hi[1], side='right')
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1])
        d = distance(prim, np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
        free[j0:j1, i0:i1] &= d >= thr
    return free, xs, ys


def _cell(axes: list[np.ndarray], values: list[float], res: float) -> tuple[int, ...]:
    return tuple(int(np.clip(round((v - a[0]) / res), 0, len(a) - 1)) for a, v in zip(axes, values))


def check_route(mission: Mission, passing_m: float = PASSING_M, res_m: float | None = None) -> RouteCheck:
    """Prove (or not) that the mission's route exists with ``passing_m`` [m] of clearance (module
    docstring); ``res_m`` [m] by default: 0.25 m up to 1.6e6 cells in 2-D, coarser above (1 m in 3-D).
    """
    from scipy import ndimage
    scene = mission.scene
    b = scene.bounds
    area = (b.x_max - b.x_min) * (b.y_max - b.y_min)
    if scene.is_3d:
        res = res_m or 1.0
        return _check_3d(mission, passing_m, res)
    res = res_m or max(0.25, math.sqrt(area / 4.0e6))
    free, xs, ys = free_cells_2d(scene, res, passing_m)
    cells = [_cell([ys, xs], [y, x], res) for x, y, _ in mission.targets()]
    for k, c in enumerate(cells):
        if not free[c]:
            return RouteCheck(False, res, passing_m, reason=f'target {k} ({_name(k, len(cells))}) is closer '
                              f'than {passing_m:g} m to an obstacle')
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
    if len({int(labels[c]) for c in cells}) != 1:
        return RouteCheck(False, res, passing_m, reason='the targets are not all joined by clear cells')
    from uv_planning.astar import astar
    mult = np.where(free, 1.0, np.inf)
    legs = []
    for a, c in zip(cells[:-1], cells[1:]):
        if a == c:
            legs.append(0.0)
            continue
        path = astar(mult, a, c, allow_corner_cutting=True, max_expansions=2**31 - 1).cells
        legs.append(float(np.hypot(*np.diff(path, axis=0).T).sum()) * res)
    return RouteCheck(True, res, passing_m, tuple(legs))


def _name(k: int, n: int) -> str:
    return 'start' if k == 0 else 'goal' if k == n - 1 else f'waypoint {k - 1}'


def _check_3d(mission: Mission, passing_m: float, res: float) -> RouteCheck:
    """3-D: solids by their exact distance (only those near each cell); the seabed clear when its
    shallowest point within the clearance horizontally lies deeper than the clearance below the cell
    (the grid's floor less its steepest rise over a cell there).
    """
    from scipy import ndimage
    scene = mission.scene
    b = scene.bounds
    targets = mission.targets()
    xs, ys = _axis(b.x_min, b.x_max, res), _axis(b.y_min, b.y_max, res)
    deepest = max(t[2] for t in targets) + 5.0
    sb = scene.seabed
    if sb is not None:
        gx, gy = np.meshgrid(xs, ys, indexing='ij')
        floor = sb.depth_at(gx, gy)                                     # (nx, ny)
        deepest = max(deepest, float(floor.max()) + 1.0)
    zs = np.arange(MIN_DEPTH_M, deepest, res)
    thr = passing_m + res * math.sqrt(3.0) / 2.0
    free = np.ones((len(xs), len(ys), len(zs)), bool)
    if sb is not None:
        # every seabed point horizontally within thr lies more than thr below: the shallowest floor
        # over that disk (the grid's, less what the seabed can rise between samples)
        k = int(math.ceil(thr / res)) + 1
        disk = np.hypot(*np.mgrid[-k:k + 1, -k:k + 1]) <= k
        gx_, gy_ = np.gradient(floor, res)
        rise = ndimage.maximum_filter(np.hypot(gx_, gy_), footprint=disk) * res
        shallowest = ndimage.minimum_filter(floor, footprint=disk) - rise
        free &= (shallowest[:, :, None] - zs[None, None, :]) >= thr
    st = scene.static_solids
    local = LocalSolids(Solids(circles=st.circles, polygons=st.polygons, polygon_depths=st.polygon_depths,
                               boxes=st.boxes, spheres=st.spheres))     # the solids alone
    if local.index.radii.size:
        for i in range(len(xs)):                                        # a slab of x at a time
            gy, gz = np.meshgrid(ys, zs, indexing='ij')
            col = free[i]
            pts = np.column_stack([np.full(col.size, xs[i]), gy.ravel(), -gz.ravel()])[col.ravel()]
            if not len(pts):
                continue
            near = local.index.near_box(xs[i], float(ys[0]), xs[i], float(ys[-1]), thr)
            if not len(near):
                continue
            d = signed_distance(local.subset(near, None), pts, False)
            flat = col.ravel().copy()
            flat[np.flatnonzero(flat)] = d >= thr
            free[i] = flat.reshape(col.shape)
    cells = [_cell([xs, ys, zs], [x, y, d], res) for x, y, d in targets]
    for k, c in enumerate(cells):
        if not free[c]:
            return RouteCheck(False, res, passing_m, reason=f'target {k} ({_name(k, len(cells))}) is closer '
                              f'than {passing_m:g} m to an obstacle or the seabed')
    labels, _ = ndimage.label(free, structure=np.ones((3, 3, 3)))
    if len({int(labels[c]) for c in cells}) != 1:
        return RouteCheck(False, res, passing_m, reason='the targets are not all joined by clear cells')
    return RouteCheck(True, res, passing_m)


# --------------------------------------------------------------------------------------------
# Generators
# --------------------------------------------------------------------------------------------

def _round(v: Any) -> Any:
    if isinstance(v, float):
        return round(v, 3)
    if isinstance(v, list):
        return [_round(x) for x in v]
    if isinstance(v, dict):
        return {k: _round(x) for k, x in v.items()}
    return v


def _clear_of(ob: dict[str, Any], targets: list[tuple[float, float]], keep_m: float) -> bool:
    """True when the obstacle stays ``keep_m`` [m] from every target (x, y)."""
    g = obstacle_geometry(ob)
    return bool(distance(g, np.asarray(targets, float)).min() >= keep_m)


def _obstacle_2d(rng: np.random.Generator, c: list[float], size: float) -> dict[str, Any]:
    """A circle, wall, corner or open rectangle at ``c`` [m], about ``size`` [m] across."""
    kind = rng.random()
    if kind < 0.55:
        return {'type': 'circle', 'center': c, 'radius': float(rng.uniform(0.15, 0.5) * size)}
    a = float(rng.uniform(0.0, 2.0 * math.pi))
    if kind < 0.8:
        length = float(rng.uniform(0.5, 1.5) * size)
        return {'type': 'polyline', 'points': [c, [c[0] + length * math.cos(a), c[1] + length * math.sin(a)]],
                'thickness': 0.5}
    if kind < 0.9:
        return {'type': 'corner', 'vertex': c, 'leg_length': float(rng.uniform(0.4, 0.8) * size),
                'orientation_deg': math.degrees(a), 'thickness': 0.5}
    return {'type': 'half_rectangle', 'center': c, 'width': float(rng.uniform(0.5, 1.0) * size),
            'depth': float(rng.uniform(0.3, 0.6) * size), 'orientation_deg': math.degrees(a), 'thickness': 0.5}


def _field(rng: np.random.Generator, n: int, lo: list[float], hi: list[float], size: float,
           targets: list[tuple[float, float]]) -> list[dict[str, Any]]:
    """``n`` 2-D obstacles at random in the box [lo, hi], each kept clear of the targets."""
    out: list[dict[str, Any]] = []
    while len(out) < n:
        c = [float(v) for v in rng.uniform(lo, hi)]
        ob = _obstacle_2d(rng, c, float(rng.uniform(0.5, 1.0)) * size)
        if _clear_of(ob, targets, KEEP_CLEAR_M + PASSING_M):
            out.append(ob)
    return out


def _mission_data(name: str, bounds: list[float], points: list[tuple[float, ...]], obstacles: list,
                  **extra: Any) -> dict[str, Any]:
    """A scene's content: start = first point, waypoints between, goal = last."""
    (sx, sy, *sd), (gx, gy, *gd) = points[0], points[-1]
    yaw = math.atan2(points[1][1] - sy, points[1][0] - sx)
    data: dict[str, Any] = {
        'name': name,
        'bounds': dict(zip(('x_min', 'y_min', 'x_max', 'y_max'), bounds)),
        'start': {'x': sx, 'y': sy, 'yaw': yaw, 'depth': sd[0] if sd else 2.0},
        'goal': {'x': gx, 'y': gy, **({'depth': gd[0]} if gd else {})},
        **extra, 'obstacles': obstacles}
    if len(points) > 2:
        data['waypoints'] = [{'x': p[0], 'y': p[1], **({'depth': p[2]} if len(p) > 2 else {})} for p in points[1:-1]]
    return _round(data)


def _feasible(data: dict[str, Any], name: str) -> bool:
    return check_route(parse_mission(data, f'<generated {name}>')).feasible


def transit(seed: int, length_m: float = 1000.0, width_m: float = 60.0, obstacles: int = 150) -> dict[str, Any]:
    """A transit of ``length_m`` [m] east through a corridor ``width_m`` [m] wide holding
    ``obstacles`` obstacles, three waypoints on the way; feasible (redrawn until it is).
    """
    rng = np.random.default_rng(seed)
    for _ in range(20):
        pts = [(0.0, 0.0)] + [(length_m * f, float(rng.uniform(-width_m / 4, width_m / 4)))
                              for f in (0.25, 0.5, 0.75)] + [(length_m, 0.0)]
        obs = _field(rng, obstacles, [15.0, -width_m / 2 + 2.0], [length_m - 15.0, width_m / 2 - 2.0], 8.0, pts)
        data = _mission_data(f'transit{seed}', [-15.0, -width_m / 2 - 5.0, length_m + 15.0, width_m / 2 + 5.0],
                             pts, obs)
        if _feasible(data, data['name']):
            return data
    raise RuntimeError(f'transit {seed}: no feasible draw in 20 tries')


def lawnmower(seed: int, side_m: float = 400.0, lane_m: float = 50.0, per_lane: int = 5,
              scattered: int = 30) -> dict[str, Any]:
    """A survey of ``side_m`` × ``side_m`` [m] in lanes ``lane_m`` [m] apart, east and back west;
    waypoints at the lane ends; ``per_lane`` obstacles on each lane (circles, walls across it) and
    ``scattered`` between them; feasible (redrawn until it is).
    """
    rng = np.random.default_rng(seed)
    lanes = np.arange(0.0, side_m + 1e-9, lane_m)
    pts: list[tuple[float, float]] = []
    for k, y in enumerate(lanes):
        ends = [(0.0, float(y)), (side_m, float(y))]
        pts += ends if k % 2 == 0 else ends[::-1]
    for _ in range(20):
        obs: list[dict[str, Any]] = []
        for y in lanes:
            while sum(1 for o in obs if o.get('_lane') == y) < per_lane:
                x = float(rng.uniform(25.0, side_m - 25.0))
                if rng.random() < 0.5:
                    ob = {'type': 'circle', 'center': [x, float(y + rng.uniform(-1.0, 1.0))],
                          'radius': float(rng.uniform(1.0, 4.0))}
                else:                                             # a wall across the lane
                    half = float(rng.uniform(2.0, 8.0))
                    off = float(rng.uniform(-half / 2, half / 2))
                    ob = {'type': 'polyline', 'points': [[x, float(y - half + off)], [x, float(y + half + off)]],
                          'thickness': 0.5}
                if _clear_of(ob, pts, KEEP_CLEAR_M + PASSING_M):
                    obs.append({**ob, '_lane': y})
        obs = [{k: v for k, v in o.items() if k != '_lane'} for o in obs]
        obs += _field(rng, scattered, [10.0, 10.0], [side_m - 10.0, side_m - 10.0], 10.0, pts)
        data = _mission_data(f'lawnmower{seed}', [-20.0, -20.0, side_m + 20.0, side_m + 20.0], pts, obs)
        if _feasible(data, data['name']):
            return data
    raise RuntimeError(f'lawnmower {seed}: no feasible draw in 20 tries')


def seabed_transit(seed: int, length_m: float = 500.0, width_m: float = 80.0, hills: int = 30,
                   obstacles: int = 60) -> dict[str, Any]:
    """A 3-D transit of ``length_m`` [m] over a sloping seabed with ``hills`` hills (some rising above
    the cruise depth), ``obstacles`` spheres, boxes and posts or walls standing on the seabed, and two
    waypoints at other depths; feasible (redrawn until it is).
    """
    rng = np.random.default_rng(seed)
    base, slope = 32.0, 0.01
    cruise = 10.0
    for _ in range(20):
        pts = [(0.0, 0.0, cruise), (length_m / 3, float(rng.uniform(-width_m / 5, width_m / 5)), 7.0),
               (2 * length_m / 3, float(rng.uniform(-width_m / 5, width_m / 5)), 16.0), (length_m, 0.0, cruise)]
        xy = [p[:2] for p in pts]
        hl = []
        while len(hl) < hills:
            c = [float(v) for v in rng.uniform([0.0, -width_m / 2], [length_m, width_m / 2])]
            h = {'center': c, 'height': float(rng.uniform(6.0, 26.0)), 'radius': float(rng.uniform(6.0, 20.0))}
            sb = {'depth': base, 'slope_x': slope, 'hills': hl + [h]}
            if all(_seabed_depth(sb, p[0], p[1]) > p[2] + KEEP_CLEAR_M + PASSING_M for p in pts):
                hl.append(h)
        seabed = {'depth': base, 'slope_x': slope, 'hills': hl}
        obs: list[dict[str, Any]] = []
        while len(obs) < obstacles:
            c = [float(v) for v in rng.uniform([15.0, -width_m / 2 + 2.0], [length_m - 15.0, width_m / 2 - 2.0])]
            floor = _seabed_depth(seabed, c[0], c[1])
            if floor < 9.0:                                    # on a hill top: nothing stands there
                continue
            kind = rng.random()
            if kind < 0.35:
                ob = {'type': 'sphere', 'center': c + [float(rng.uniform(3.0, floor - 3.0))],
                      'radius': float(rng.uniform(1.0, 3.0))}
            elif kind < 0.6:
                ob = {'type': 'box', 'center': c + [float(rng.uniform(3.0, floor - 3.0))],
                      'size': [float(v) for v in rng.uniform(2.0, 8.0, 2)] + [float(rng.uniform(2.0, 5.0))],
                      'orientation_deg': float(rng.uniform(0.0, 360.0))}
            elif kind < 0.8:                                   # a post from the seabed up
                ob = {'type': 'circle', 'center': c, 'radius': float(rng.uniform(0.5, 2.0)),
                      'depth_range': [float(rng.uniform(2.0, floor - 2.0)), floor + 2.0]}
            else:                                              # a wall standing on the seabed
                a, length = float(rng.uniform(0, 2 * math.pi)), float(rng.uniform(5.0, 15.0))
                ob = {'type': 'polyline', 'points': [c, [c[0] + length * math.cos(a), c[1] + length * math.sin(a)]],
                      'thickness': 0.5, 'depth_range': [float(rng.uniform(4.0, floor - 2.0)), floor + 5.0]}
            if _clear_of(ob, xy, KEEP_CLEAR_M + PASSING_M):
                obs.append(ob)
        data = _mission_data(f'seabed_transit{seed}', [-15.0, -width_m / 2 - 5.0, length_m + 15.0, width_m / 2 + 5.0],
                             pts, obs, seabed=seabed)
        if _feasible(data, data['name']):
            return data
    raise RuntimeError(f'seabed_transit {seed}: no feasible draw in 20 tries')


def _seabed_depth(sb: dict[str, Any], x: float, y: float) -> float:
    d = sb['depth'] + sb.get('slope_x', 0.0) * x + sb.get('slope_y', 0.0) * y
    for h in sb.get('hills', []):
        (cx, cy), r = h['center'], h['radius']
        d -= h['height'] * math.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * r * r))
    return d


def wide(seed: int, side_m: float = 2000.0, obstacles: int = 200) -> dict[str, Any]:
    """``side_m`` × ``side_m`` [m] with ``obstacles`` obstacles up to 40 m across, from one corner to the
    opposite through the middle; feasible (redrawn until it is).
    """
    rng = np.random.default_rng(seed)
    m = 50.0
    pts = [(m, m), (side_m / 2, side_m / 2), (side_m - m, side_m - m)]
    for _ in range(20):
        obs = _field(rng, obstacles, [20.0, 20.0], [side_m - 20.0, side_m - 20.0], 40.0, pts)
        data = _mission_data(f'wide{seed}', [0.0, 0.0, side_m, side_m], pts, obs)
        if _feasible(data, data['name']):
            return data
    raise RuntimeError(f'wide {seed}: no feasible draw in 20 tries')


def field(seed: int, width_m: float = 56.0, length_m: float = 140.0, obstacles: int = 209) -> dict[str, Any]:
    """A ground-robot benchmark's obstacle field scaled up (measured.md): ``obstacles`` posts
    (circles 0.4–0.8 m) at least 4.5 m apart over ``width_m`` × ``length_m`` [m], crossed from the south
    edge to the north; feasible (redrawn until it is).
    """
    rng = np.random.default_rng(seed)
    pts = [(width_m / 2, 3.0), (width_m / 2, length_m - 3.0)]
    for _ in range(20):
        centers: list[np.ndarray] = []
        tries = 0
        while len(centers) < obstacles and tries < 50_000:
            tries += 1
            c = rng.uniform([1.0, 10.0], [width_m - 1.0, length_m - 10.0])
            if not centers or np.min(np.hypot(*(np.array(centers) - c).T)) >= 4.5:
                centers.append(c)
        obs = [{'type': 'circle', 'center': [float(c[0]), float(c[1])], 'radius': float(rng.uniform(0.4, 0.8))}
               for c in centers]
        data = _mission_data(f'field{seed}', [0.0, 0.0, width_m, length_m], pts, obs)
        if _feasible(data, data['name']):
            return data
    raise RuntimeError(f'field {seed}: no feasible draw in 20 tries')


KINDS = {'field': field, 'transit': transit, 'lawnmower': lawnmower, 'seabed_transit': seabed_transit, 'wide': wide}


def scene_text(data: dict[str, Any], comment: str) -> str:
    """The scene file: ``comment`` as leading ``#`` lines, then the YAML (one obstacle a line)."""
    head = ''.join(f'# {line}\n'.rstrip() + '\n' for line in comment.strip().splitlines())
    body = {k: v for k, v in data.items() if k not in ('obstacles', 'waypoints', 'seabed')}
    text = yaml.safe_dump(body, sort_keys=False, default_flow_style=None)
    for key in ('waypoints', 'seabed', 'obstacles'):
        if key not in data:
            continue
        if key == 'seabed':
            sb = {k: v for k, v in data['seabed'].items() if k != 'hills'}
            text += 'seabed:\n' + ''.join(f'  {k}: {v}\n' for k, v in sb.items())
            text += '  hills:\n' + ''.join(f'    - {_flow(h)}\n' for h in data['seabed'].get('hills', []))
        else:
            text += f'{key}:\n' + ''.join(f'  - {_flow(v)}\n' for v in data[key])
    return head + text


def _flow(v: Any) -> str:
    return yaml.safe_dump(v, default_flow_style=True, sort_keys=False, width=10**6).strip()


def main(argv: list[str] | None = None) -> None:
    """``python -m uv_sim.tools.long_scenes KIND --seed N --out FILE``: write a long scene, checked."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('kind', choices=sorted(KINDS))
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--obstacles', type=int, help='how many obstacles (each kind has its default)')
    ap.add_argument('--out', required=True, help='scene file to write')
    ap.add_argument('--comment', default='', help='why the scene exists (written at its top)')
    args = ap.parse_args(argv)
    kw = {} if args.obstacles is None else {'obstacles': args.obstacles}
    if args.kind == 'lawnmower' and 'obstacles' in kw:
        kw = {'scattered': kw['obstacles']}
    data = KINDS[args.kind](args.seed, **kw)
    check = check_route(parse_mission(data))
    comment = args.comment or f'{args.kind} scene, seed {args.seed} (uv_sim.tools.long_scenes)'
    comment += (f'\nRoute check: feasible with {check.passing_m:g} m clearance on a {check.resolution_m:g} m grid'
                + (f', shortest route {check.length_m:.0f} m' if check.length_m else '') + '.')
    Path(args.out).write_text(scene_text(data, comment), encoding='utf-8')
    n_wp = len(data.get('waypoints', []))
    print(f'{args.out}: {data["name"]}, {len(data["obstacles"])} obstacles, {n_wp} waypoints; '
          f'{comment.splitlines()[-1]}')


if __name__ == '__main__':
    main()
