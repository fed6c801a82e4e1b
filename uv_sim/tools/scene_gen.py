"""Seeded random scenes (2-D and 3-D, optionally with moving obstacles), each checked solvable.

A 2-D scene is ``size_m`` × ``size_m`` (30 m by default) with ``obstacles`` (4–11) obstacles of
every type at random (circles, walls, corners, open rectangles at any orientation), start and goal
in opposite corners.  A 3-D one adds a seabed (flat or with a hill), spheres, boxes and walls or
posts with a depth range.  ``moving`` obstacles (circles in 2-D, spheres in 3-D) get a ``motion``
(a velocity, or a back-and-forth path).  The same seed and options give the same scene.

Solvable means: on a grid of the true distance field (0.1 m in 2-D, 0.5 m in 3-D, where the seabed
counts and the planner's ``min_depth_m`` bounds the top) the start and the goal are joined by
cells at least ``passing_m`` from every obstacle that stands still (a moving one can be waited
for); the same grid gives the shortest such way, ``optimal_length_m``, the reference a run's time
and path are judged against.  No rclpy here.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from uv_sim.scene import Scene, distance, parse_scene

PASSING_M = 2.0          # the passing distance a generated scene must leave a way for [m]
MIN_DEPTH_M = 1.0        # the 3-D planner's min_depth_m: the way stays at least this deep [m]


@dataclass(frozen=True)
class GenOptions:
    """What a generated scene is made of (units in the names)."""

    dim: int = 2                                   # 2 or 3
    size_m: float = 30.0                           # side of the square area [m]
    obstacles: tuple[int, int] = (4, 11)           # fewest, most static obstacles (inclusive)
    moving: int = 0                                # moving obstacles added
    moving_speed_mps: tuple[float, float] = (0.2, 0.6)
    current_mps: tuple[float, float] = (0.0, 0.0)  # ocean current east, north [m/s] (a parameter)
    noise_n: float = 0.0                           # force disturbance σ [N] (a parameter)
    passing_m: float = PASSING_M

    def __post_init__(self) -> None:
        lo, hi = self.obstacles
        if self.dim not in (2, 3):
            raise ValueError(f'dim {self.dim}: want 2 or 3')
        if not (0 <= lo <= hi <= 200):
            raise ValueError(f'obstacles {lo}-{hi}: want 0 <= fewest <= most <= 200')
        if not (0 <= self.moving <= 20):
            raise ValueError(f'moving {self.moving}: want 0 .. 20')
        if not (10.0 <= self.size_m <= 500.0):
            raise ValueError(f'size {self.size_m} m: want 10 .. 500 m')
        if self.noise_n < 0.0 or not all(math.isfinite(v) for v in self.current_mps):
            raise ValueError('noise must be >= 0 N and the current finite')

    def overrides(self) -> dict[str, dict[str, Any]]:
        """The simulator parameters these options set (current, force noise), for every run."""
        if self.current_mps == (0.0, 0.0) and self.noise_n == 0.0:
            return {}
        return {'vehicle_sim': {'current_x_mps': float(self.current_mps[0]),
                                'current_y_mps': float(self.current_mps[1]),
                                'force_noise_sigma_n': float(self.noise_n)}}


@dataclass(frozen=True)
class GeneratedScene:
    """One generated scene: its file content, whether a clear way exists and how long it is."""

    seed: int
    data: dict[str, Any] = field(repr=False)
    solvable: bool
    optimal_length_m: float | None      # None when unsolvable

    @property
    def name(self) -> str:
        return str(self.data['name'])

    def text(self) -> str:
        """The scene file's YAML text."""
        return yaml.safe_dump(self.data, sort_keys=False)


def generate(seed: int, options: GenOptions = GenOptions()) -> GeneratedScene:
    """The scene for ``seed`` with ``options``, checked (see the module docstring)."""
    data = random_scene(seed, options)
    parse_scene(data, f'<generated {data["name"]}>')            # valid as a whole (motions too)
    length = optimal_length_m(parse_scene(static_part(data), f'<generated {data["name"]}>'), options.passing_m)
    return GeneratedScene(seed, data, length is not None, length)


def static_part(data: dict[str, Any]) -> dict[str, Any]:
    """A scene's content without its moving obstacles (what the solvability check sees)."""
    return {**data, 'obstacles': [ob for ob in data.get('obstacles') or [] if 'motion' not in ob]}


def random_scene(seed: int, options: GenOptions = GenOptions()) -> dict[str, Any]:
    """A scene file's content for ``seed`` (2-D with the default options: ``random_scenes.py``'s)."""
    rng = np.random.default_rng(seed)
    size = options.size_m
    lo, hi = options.obstacles
    three = options.dim == 3
    seabed = float(rng.uniform(14.0, 20.0)) if three else 0.0
    obstacles: list[dict[str, Any]] = []
    for _ in range(rng.integers(lo, hi + 1)):
        c = [float(v) for v in rng.uniform(3.0, size - 3.0, 2)]
        kind = rng.random()
        ob = _obstacle_3d(rng, c, kind, seabed) if three else _obstacle_2d(rng, c, kind)
        obstacles.append(ob)
    start, goal = ([1.0, 1.0], [size - 2.0, size - 2.0]) if seed % 2 == 0 else \
        ([1.0, size - 2.0], [size - 2.0, 1.0])
    yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
    name = f'random{"3d" if three else ""}{seed}'
    if options.moving:
        name += f'_m{options.moving}'
    data: dict[str, Any] = {
        'name': name,
        'bounds': {'x_min': -2.5, 'y_min': -2.5, 'x_max': size + 0.5, 'y_max': size + 0.5},
        'start': {'x': start[0], 'y': start[1], 'yaw': yaw, 'depth': 2.0},
        'goal': {'x': goal[0], 'y': goal[1]}, 'obstacles': obstacles}
    if three:
        depth = float(rng.uniform(4.0, min(10.0, seabed - 4.0)))
        data['seabed'] = {'depth': seabed}
        if rng.random() < 0.5:
            data['seabed']['hills'] = [{'center': [float(v) for v in rng.uniform(8.0, size - 8.0, 2)],
                                        'height': float(rng.uniform(3.0, seabed - depth)),
                                        'radius': float(rng.uniform(2.0, 5.0))}]
        data['start']['depth'] = depth
        data['goal']['depth'] = float(rng.uniform(4.0, min(10.0, seabed - 4.0)))
    for _ in range(options.moving):
        data['obstacles'].append(_moving(rng, options, start, goal, data))
    return data


def _obstacle_2d(rng: np.random.Generator, c: list[float], kind: float) -> dict[str, Any]:
    if kind < 0.5:
        return {'type': 'circle', 'center': c, 'radius': float(rng.uniform(0.3, 1.5))}
    if kind < 0.75:
        a, length = rng.uniform(0.0, 2 * math.pi), rng.uniform(2.0, 7.0)
        end = [c[0] + length * math.cos(a), c[1] + length * math.sin(a)]
        return {'type': 'polyline', 'points': [c, end], 'thickness': 0.4}
    if kind < 0.9:
        return {'type': 'half_rectangle', 'center': c, 'width': float(rng.uniform(4.0, 9.0)),
                'depth': float(rng.uniform(3.0, 6.0)), 'orientation_deg': float(rng.uniform(0.0, 360.0)),
                'thickness': 0.5}
    return {'type': 'corner', 'vertex': c, 'leg_length': float(rng.uniform(3.0, 6.0)),
            'orientation_deg': float(rng.uniform(0.0, 360.0)), 'thickness': 0.5}


def _obstacle_3d(rng: np.random.Generator, c: list[float], kind: float, seabed_m: float) -> dict[str, Any]:
    if kind < 0.35:
        return {'type': 'sphere', 'center': c + [float(rng.uniform(2.0, seabed_m - 2.0))],
                'radius': float(rng.uniform(0.8, 2.5))}
    if kind < 0.65:
        return {'type': 'box', 'center': c + [float(rng.uniform(2.0, seabed_m - 2.0))],
                'size': [float(v) for v in rng.uniform(1.5, 6.0, 2)] + [float(rng.uniform(1.5, 5.0))],
                'orientation_deg': float(rng.uniform(0.0, 360.0))}
    top = float(rng.uniform(0.0, seabed_m - 4.0))
    if kind < 0.85:                   # a wall standing on the seabed (or hanging from the surface)
        a, length = rng.uniform(0.0, 2 * math.pi), rng.uniform(3.0, 9.0)
        end = [c[0] + length * math.cos(a), c[1] + length * math.sin(a)]
        rng_ = [top, seabed_m + 1.0] if rng.random() < 0.7 else [0.0, float(rng.uniform(3.0, seabed_m - 3.0))]
        return {'type': 'polyline', 'points': [c, end], 'thickness': 0.5, 'depth_range': rng_}
    return {'type': 'circle', 'center': c, 'radius': float(rng.uniform(0.5, 1.5)),
            'depth_range': [top, seabed_m + 1.0]}


def _moving(rng: np.random.Generator, options: GenOptions, start: list[float], goal: list[float],
            data: dict[str, Any]) -> dict[str, Any]:
    """A moving circle (sphere in 3-D) crossing the start–goal line somewhere in the middle."""
    size = options.size_m
    f = float(rng.uniform(0.35, 0.75))
    cross = [start[0] + f * (goal[0] - start[0]), start[1] + f * (goal[1] - start[1])]
    side = float(rng.uniform(6.0, 12.0)) * (1 if rng.random() < 0.5 else -1)
    n = np.array([-(goal[1] - start[1]), goal[0] - start[0]]) / math.hypot(goal[0] - start[0], goal[1] - start[1])
    c = np.clip(np.array(cross) + side * n, 1.0, size - 1.0)
    speed = float(rng.uniform(*options.moving_speed_mps))
    radius = float(rng.uniform(0.4, 1.2))
    if options.dim == 3:
        depth = float(data['start']['depth'])
        ob: dict[str, Any] = {'type': 'sphere', 'center': [float(c[0]), float(c[1]), depth], 'radius': radius}
    else:
        ob = {'type': 'circle', 'center': [float(c[0]), float(c[1])], 'radius': radius}
    if rng.random() < 0.5:
        d = (np.array(cross) - c) / max(float(np.linalg.norm(np.array(cross) - c)), 1e-9)
        vel = [float(v) for v in d * speed]
        ob['motion'] = {'velocity': vel + ([0.0] if options.dim == 3 else [])}
    else:
        far = np.clip(np.array(cross) - side * n, 1.0, size - 1.0)
        point = [float(far[0]), float(far[1])] + ([float(data['start']['depth'])] if options.dim == 3 else [])
        ob['motion'] = {'path': [point], 'speed': speed, 'repeat': 'reverse'}
    return ob


def scene_hash(text: str | bytes) -> str:
    """A stable short hash [hex] of a scene file's content."""
    raw = text.encode() if isinstance(text, str) else text
    return hashlib.sha256(raw).hexdigest()[:16]


def optimal_length_m(scene: Scene, passing_m: float = PASSING_M) -> float | None:
    """Length [m] of the shortest way from start to goal keeping ``passing_m`` from every obstacle
    in ``scene`` (give it :func:`static_part` of a scene with moving ones), on a grid: 0.1 m
    8-connected in 2-D, 0.5 m 26-connected in 3-D; None
    when no such way exists (the start's and the goal's own cells must be clear too).
    """
    if scene.is_3d:
        return _optimal_3d(scene, passing_m)
    res = 0.1
    b = scene.bounds
    xs = np.arange(b.x_min + res / 2, b.x_max, res)
    ys = np.arange(b.y_min + res / 2, b.y_max, res)
    gx, gy = np.meshgrid(xs, ys)
    d = distance(scene.geometry, np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
    free = d >= passing_m
    ij_s = (int(round((scene.start.y - ys[0]) / res)), int(round((scene.start.x - xs[0]) / res)))
    ij_g = (int(round((scene.goal.y - ys[0]) / res)), int(round((scene.goal.x - xs[0]) / res)))
    return _shortest(free, ij_s, ij_g, res)


def _shortest(free: np.ndarray, start: tuple[int, ...], goal: tuple[int, ...], res: float) -> float | None:
    """Shortest path length [m] through ``free`` cells (2-D 8- or 3-D 26-connected) between the
    cells ``start`` and ``goal``; None when either is not free or they are apart.
    """
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra
    structure = np.ones((3,) * free.ndim)
    labels, _ = ndimage.label(free, structure=structure)
    a, b = _near_label(labels, start), _near_label(labels, goal)
    if a == 0 or a != b:
        return None
    cells = labels == a
    index = -np.ones(free.shape, dtype=np.int64)
    index[cells] = np.arange(int(cells.sum()))
    rows, cols, weights = [], [], []
    for off in np.ndindex(*(3,) * free.ndim):
        step = np.array(off) - 1
        if not step.any() or tuple(step) < (0,) * free.ndim:
            continue
        src = tuple(slice(max(0, -s), free.shape[k] - max(0, s)) for k, s in enumerate(step))
        dst = tuple(slice(max(0, s), free.shape[k] - max(0, -s)) for k, s in enumerate(step))
        ok = cells[src] & cells[dst]
        rows.append(index[src][ok])
        cols.append(index[dst][ok])
        weights.append(np.full(int(ok.sum()), res * float(np.linalg.norm(step))))
    n = int(cells.sum())
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    s, g = _nearest_cell(cells, start), _nearest_cell(cells, goal)
    dist = dijkstra(graph.tocsr(), directed=False, indices=int(index[s]))
    length = float(dist[int(index[g])])
    # from the start to its first clear cell, and from the last to the goal
    length += res * (float(np.linalg.norm(np.subtract(s, start))) + float(np.linalg.norm(np.subtract(g, goal))))
    return length if math.isfinite(length) else None


def _near_label(labels: np.ndarray, cell: tuple[int, ...], reach: int = 0) -> int:
    """The label of the clear cells nearest ``cell`` (within ``reach`` cells), 0 if none."""
    near = _nearest_cell(labels > 0, cell, reach)
    return 0 if near is None else int(labels[near])


def _nearest_cell(mask: np.ndarray, cell: tuple[int, ...], reach: int = 0) -> tuple[int, ...] | None:
    cell = tuple(int(np.clip(c, 0, n - 1)) for c, n in zip(cell, mask.shape))
    if mask[cell]:
        return cell
    box = tuple(slice(max(0, c - reach), min(n, c + reach + 1)) for c, n in zip(cell, mask.shape))
    found = np.argwhere(mask[box])
    if not len(found):
        return None
    found += np.array([s.start for s in box])
    best = found[np.argmin(np.linalg.norm(found - np.array(cell), axis=1))]
    return tuple(int(v) for v in best)


def _optimal_3d(scene: Scene, passing_m: float) -> float | None:
    res = 0.5
    b = scene.bounds
    deepest = max(scene.start.depth, scene.goal.depth) + 5.0
    if scene.seabed is not None:
        x, y = np.meshgrid(np.linspace(b.x_min, b.x_max, 64), np.linspace(b.y_min, b.y_max, 64))
        deepest = max(deepest, float(np.max(scene.seabed.depth_at(x, y))) + 1.0)
    xs = np.arange(b.x_min + res / 2, b.x_max, res)
    ys = np.arange(b.y_min + res / 2, b.y_max, res)
    zs = np.arange(MIN_DEPTH_M, deepest, res)
    gx, gy, gz = np.meshgrid(xs, ys, zs, indexing='ij')
    pts = np.stack([gx.ravel(), gy.ravel(), -gz.ravel()], axis=1)
    d = scene.distance_3d(pts).reshape(gx.shape)
    free = d >= passing_m

    def cell(p: Any) -> tuple[int, ...]:
        return (int(round((p.x - xs[0]) / res)), int(round((p.y - ys[0]) / res)),
                int(round((p.depth - zs[0]) / res)))
    return _shortest(free, cell(scene.start), cell(scene.goal), res)
