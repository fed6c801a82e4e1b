"""3-D solids of a scene and their exact signed distance (no rclpy).

Coordinates: points are given in ``map`` (ENU, metres, ``z = −depth``); internally the kernels work
in (x, y, depth) with depth positive down, as the scene file writes it.  The solids are

* prisms: a 2-D primitive (circle or simple polygon) extruded over ``[top, bottom]`` depths
  (``−inf, +inf`` for an obstacle without ``depth_range``: the whole water column);
* boxes: ``center`` (x, y, depth), half sizes (length along ``yaw``, width across, height), yaw;
* spheres: ``center`` (x, y, depth), radius;
* an optional seabed, a height field of depth (see :class:`Seabed`); below it is solid.

:func:`signed_distance` is exact for every solid (the extrusion of an exact 2-D distance, the box
and sphere distances in closed form) and, for the seabed, the distance to the nearest surface point
found by a bounded search and Newton refinement (:func:`seabed_distance`).  Negative inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Seabed:
    """Seabed depth [m] at (x, y): ``depth + slope_x·x + slope_y·y − Σ h·exp(−ρ²/(2 r²))``.

    ``hills`` (H, 4) = cx [m], cy [m], height [m], radius [m].
    """

    depth_m: float
    slope_x: float = 0.0
    slope_y: float = 0.0
    hills: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    #: A bound of |∇depth| valid where this seabed is used (``uv_sim.spatial.seabed_near``: a region
    #: around a sensor), < 0 for none (then :func:`lipschitz`'s, valid everywhere).
    gradient_bound: float = -1.0

    @property
    def params(self) -> np.ndarray:
        """[depth, slope_x, slope_y, gradient bound (< 0: none)] for the kernels."""
        return np.array([self.depth_m, self.slope_x, self.slope_y, self.gradient_bound], float)

    def depth_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Seabed depth [m] (positive down) at map positions x, y [m] (any matching shapes)."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        d = self.depth_m + self.slope_x * x + self.slope_y * y
        for cx, cy, h, r in self.hills:
            d = d - h * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * r * r))
        return d

    def max_gradient(self) -> float:
        """An upper bound of |∇depth| (dimensionless): the slope plus each hill's steepest."""
        return lipschitz(self.params, np.asarray(self.hills, float).reshape(-1, 4))


@dataclass
class Solids:
    """Every 3-D solid of a scene as arrays the kernels read (see the module docstring).

    ``circles`` (C, 5) = cx, cy, r, top, bottom; ``polygons`` list of (K, 2) with ``polygon_depths``
    (P, 2) = top, bottom; ``boxes`` (B, 7) = cx, cy, depth, half length, half width, half height,
    yaw [rad]; ``spheres`` (S, 4) = cx, cy, depth, r.  Depths in metres, positive down.
    """

    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    polygons: list[np.ndarray] = field(default_factory=list)
    polygon_depths: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    spheres: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    seabed: Seabed | None = None
    _packed: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def count(self) -> int:
        """Number of primitives (the seabed not counted)."""
        return len(self.circles) + len(self.polygons) + len(self.boxes) + len(self.spheres)

    def packed(self) -> tuple:
        """The arrays of :func:`signed_distance_kernel` and :func:`uv_sim.sonar.cast_kernel` (cached)."""
        if self._packed is None:
            self._packed = pack(self)
        return self._packed


def merge_solids(parts: list[Solids], seabed: Seabed | None = None) -> Solids:
    """One :class:`Solids` holding every primitive of ``parts`` (and ``seabed``)."""
    def cat(arrs: list[np.ndarray], width: int) -> np.ndarray:
        arrs = [a for a in arrs if len(a)]
        return np.concatenate(arrs).astype(float) if arrs else np.zeros((0, width))
    return Solids(circles=cat([p.circles for p in parts], 5),
                  polygons=[q for p in parts for q in p.polygons],
                  polygon_depths=cat([p.polygon_depths for p in parts], 2),
                  boxes=cat([p.boxes for p in parts], 7), spheres=cat([p.spheres for p in parts], 4),
                  seabed=seabed)


def box_corners_xy(box: np.ndarray) -> np.ndarray:
    """The (4, 2) footprint corners [m] of a box row (cx, cy, depth, hl, hw, hh, yaw)."""
    cx, cy, _, hl, hw, _, yaw = box
    u = np.array([math.cos(yaw), math.sin(yaw)])
    n = np.array([-u[1], u[0]])
    c = np.array([cx, cy])
    return np.array([c - u * hl - n * hw, c + u * hl - n * hw, c + u * hl + n * hw, c - u * hl + n * hw])


def pack(s: Solids) -> tuple:
    """Flatten :class:`Solids` into contiguous float arrays for the numba kernels.

    Returns (circles, edges (E, 4), poly_index (P, 2) = first edge, edge count, poly_depths,
    boxes, spheres, seabed_params (3,), hills (H, 4), has_seabed).
    """
    edges = [np.hstack([p, np.roll(p, -1, axis=0)]) for p in s.polygons]
    counts = [len(e) for e in edges]
    starts = np.cumsum([0] + counts[:-1]) if counts else np.zeros(0)
    index = np.stack([starts, counts], axis=1).astype(np.int64) if counts else np.zeros((0, 2), np.int64)
    sb = s.seabed
    return (np.ascontiguousarray(s.circles, float).reshape(-1, 5),
            np.ascontiguousarray(np.concatenate(edges) if edges else np.zeros((0, 4)), float),
            index, np.ascontiguousarray(s.polygon_depths, float).reshape(-1, 2),
            np.ascontiguousarray(s.boxes, float).reshape(-1, 7),
            np.ascontiguousarray(s.spheres, float).reshape(-1, 4),
            sb.params if sb is not None else np.array([0.0, 0.0, 0.0, -1.0]),
            np.ascontiguousarray(sb.hills, float).reshape(-1, 4) if sb is not None else np.zeros((0, 4)),
            sb is not None)


# --------------------------------------------------------------------------------------------
# Seabed kernels
# --------------------------------------------------------------------------------------------

@njit(cache=True)
def seabed_depth_kernel(params: np.ndarray, hills: np.ndarray, x: float, y: float) -> float:
    """Seabed depth [m] at (x, y) [m]."""
    d = params[0] + params[1] * x + params[2] * y
    for k in range(hills.shape[0]):
        dx, dy, r = x - hills[k, 0], y - hills[k, 1], hills[k, 3]
        d -= hills[k, 2] * math.exp(-(dx * dx + dy * dy) / (2.0 * r * r))
    return d


@njit(cache=True)
def _seabed_derivatives(params: np.ndarray, hills: np.ndarray, x: float, y: float) -> tuple:
    """Depth, its gradient and Hessian at (x, y): (h, hx, hy, hxx, hxy, hyy)."""
    h = params[0] + params[1] * x + params[2] * y
    hx, hy, hxx, hxy, hyy = params[1], params[2], 0.0, 0.0, 0.0
    for k in range(hills.shape[0]):
        dx, dy, r2 = x - hills[k, 0], y - hills[k, 1], hills[k, 3] ** 2
        ae = hills[k, 2] * math.exp(-(dx * dx + dy * dy) / (2.0 * r2))
        h -= ae
        hx += ae * dx / r2
        hy += ae * dy / r2
        hxx += ae * (1.0 / r2 - dx * dx / (r2 * r2))
        hyy += ae * (1.0 / r2 - dy * dy / (r2 * r2))
        hxy -= ae * dx * dy / (r2 * r2)
    return h, hx, hy, hxx, hxy, hyy


@njit(cache=True)
def lipschitz(params: np.ndarray, hills: np.ndarray) -> float:
    """Upper bound of |∇ seabed depth|: the regional bound ``params[3]`` when given (>= 0), else
    |slope| + Σ height·e^{−1/2}/radius.
    """
    if params.shape[0] > 3 and params[3] >= 0.0:
        return params[3]
    g = math.hypot(params[1], params[2])
    for k in range(hills.shape[0]):
        g += abs(hills[k, 2]) * math.exp(-0.5) / hills[k, 3]
    return g


@njit(cache=True)
def seabed_distance_kernel(params: np.ndarray, hills: np.ndarray, x: float, y: float, d: float) -> float:
    """Signed Euclidean distance [m] from (x, y, depth d) to the seabed surface; negative below it.

    The nearest surface point lies within the vertical gap horizontally (the point straight below or
    above is that far), so a 13 × 13 grid over that square finds its basin and Newton's method on
    |p − s(u, v)|² (with a decreasing-step safeguard) refines it to 1e-9 m.
    """
    gap = seabed_depth_kernel(params, hills, x, y) - d
    if gap == 0.0:
        return 0.0
    rad = abs(gap)
    best_u, best_v, best_f = x, y, gap * gap
    n = 13
    for i in range(n):
        for j in range(n):
            u = x + rad * (2.0 * i / (n - 1) - 1.0)
            v = y + rad * (2.0 * j / (n - 1) - 1.0)
            hh = seabed_depth_kernel(params, hills, u, v) - d
            f = (u - x) ** 2 + (v - y) ** 2 + hh * hh
            if f < best_f:
                best_u, best_v, best_f = u, v, f
    u, v, f = best_u, best_v, best_f
    for _ in range(40):
        h, hx, hy, hxx, hxy, hyy = _seabed_derivatives(params, hills, u, v)
        e = h - d
        gu = 2.0 * (u - x) + 2.0 * e * hx
        gv = 2.0 * (v - y) + 2.0 * e * hy
        huu = 2.0 + 2.0 * (hx * hx + e * hxx)
        huv = 2.0 * (hx * hy + e * hxy)
        hvv = 2.0 + 2.0 * (hy * hy + e * hyy)
        det = huu * hvv - huv * huv
        if huu > 0.0 and det > 0.0:
            su, sv = -(hvv * gu - huv * gv) / det, -(huu * gv - huv * gu) / det
        else:
            su, sv = -0.25 * gu, -0.25 * gv
        step = 1.0
        improved = False
        for _k in range(30):
            nu_, nv_ = u + step * su, v + step * sv
            ee = seabed_depth_kernel(params, hills, nu_, nv_) - d
            fn = (nu_ - x) ** 2 + (nv_ - y) ** 2 + ee * ee
            if fn <= f:
                improved = True
                break
            step *= 0.5
        if not improved:
            break
        moved = step * math.hypot(su, sv)
        u, v, f = nu_, nv_, fn
        if moved < 1e-10:
            break
    dist = math.sqrt(f)
    return dist if gap > 0.0 else -dist


# --------------------------------------------------------------------------------------------
# Solid kernels
# --------------------------------------------------------------------------------------------

@njit(cache=True)
def _extrude(d2: float, d: float, top: float, bottom: float) -> float:
    """Exact signed distance of a 2-D shape (signed distance ``d2``) extruded over [top, bottom]."""
    dz = max(top - d, d - bottom)
    if d2 <= 0.0 and dz <= 0.0:
        return max(d2, dz)
    a, b = max(d2, 0.0), max(dz, 0.0)
    return math.sqrt(a * a + b * b)


@njit(cache=True)
def polygon_signed_distance_2d(edges: np.ndarray, first: int, count: int, x: float, y: float) -> float:
    """Signed 2-D distance [m] from (x, y) to one polygon (its ``count`` edges from ``first``)."""
    best = math.inf
    inside = False
    for k in range(first, first + count):
        x1, y1, x2, y2 = edges[k, 0], edges[k, 1], edges[k, 2], edges[k, 3]
        ex, ey = x2 - x1, y2 - y1
        wx, wy = x - x1, y - y1
        ee = max(ex * ex + ey * ey, 1e-18)
        t = min(max((wx * ex + wy * ey) / ee, 0.0), 1.0)
        dx, dy = wx - t * ex, wy - t * ey
        best = min(best, math.sqrt(dx * dx + dy * dy))
        if (y1 > y) != (y2 > y):
            xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if x < xi:
                inside = not inside
    return -best if inside else best


@njit(cache=True)
def solid_distance_kernel(circles, edges, poly_index, poly_depths, boxes, spheres,
                          x: float, y: float, d: float) -> float:
    """Signed distance [m] from (x, y, depth d) to the nearest solid (seabed excluded); +inf if none."""
    best = math.inf
    for i in range(circles.shape[0]):
        d2 = math.hypot(x - circles[i, 0], y - circles[i, 1]) - circles[i, 2]
        best = min(best, _extrude(d2, d, circles[i, 3], circles[i, 4]))
    for p in range(poly_index.shape[0]):
        d2 = polygon_signed_distance_2d(edges, poly_index[p, 0], poly_index[p, 1], x, y)
        best = min(best, _extrude(d2, d, poly_depths[p, 0], poly_depths[p, 1]))
    for b in range(boxes.shape[0]):
        c, s = math.cos(boxes[b, 6]), math.sin(boxes[b, 6])
        dx, dy = x - boxes[b, 0], y - boxes[b, 1]
        qx = abs(c * dx + s * dy) - boxes[b, 3]
        qy = abs(-s * dx + c * dy) - boxes[b, 4]
        qz = abs(d - boxes[b, 2]) - boxes[b, 5]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        best = min(best, math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0))
    for k in range(spheres.shape[0]):
        dx, dy, dz = x - spheres[k, 0], y - spheres[k, 1], d - spheres[k, 2]
        best = min(best, math.sqrt(dx * dx + dy * dy + dz * dz) - spheres[k, 3])
    return best


@njit(cache=True)
def signed_distance_kernel(circles, edges, poly_index, poly_depths, boxes, spheres, sb_params, hills,
                           has_seabed: bool, pts_xyz: np.ndarray, with_seabed: bool) -> np.ndarray:
    """(N,) signed distances [m] from ENU points (N, 3) to the solids (and the seabed)."""
    n = pts_xyz.shape[0]
    out = np.empty(n)
    for i in range(n):
        x, y, d = pts_xyz[i, 0], pts_xyz[i, 1], -pts_xyz[i, 2]
        v = solid_distance_kernel(circles, edges, poly_index, poly_depths, boxes, spheres, x, y, d)
        if has_seabed and with_seabed:
            v = min(v, seabed_distance_kernel(sb_params, hills, x, y, d))
        out[i] = v
    return out


def signed_distance(solids: Solids, points_xyz: np.ndarray, with_seabed: bool = True) -> np.ndarray:
    """Signed 3-D distance [m], shape (N,), from ENU points (N, 3) or (3,) to the nearest solid.

    The seabed counts when ``with_seabed``; the surface (depth 0) is not a solid.  Negative inside,
    ``+inf`` when there is nothing at all.
    """
    pts = np.ascontiguousarray(np.atleast_2d(np.asarray(points_xyz, float)).reshape(-1, 3))
    return signed_distance_kernel(*solids.packed(), pts, with_seabed)


def seabed_distance(seabed: Seabed, points_xyz: np.ndarray) -> np.ndarray:
    """Signed distance [m], shape (N,), from ENU points (N, 3) to the seabed surface (negative below)."""
    pts = np.atleast_2d(np.asarray(points_xyz, float)).reshape(-1, 3)
    hills = np.ascontiguousarray(seabed.hills, float).reshape(-1, 4)
    return np.array([seabed_distance_kernel(seabed.params, hills, p[0], p[1], -p[2]) for p in pts])
