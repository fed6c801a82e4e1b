"""3-D imaging sonar and altimeter: ray casting against :class:`uv_sim.solids.Solids` (no rclpy).

Every beam is a ray from the sensor; its range is the distance to the first solid surface or the
seabed, ``+inf`` when nothing is hit within the range limit or before the ray leaves the water
through the surface (depth 0).  The casts are exact for prisms (side faces and depth caps), boxes
(slabs) and spheres; against the seabed the ray is marched with steps a bound of the height field's slope
near the ray makes safe, then the crossing is refined to 1e-7 m.  One numba loop over beams.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from uv_common.frames import rotation_matrix_from_rpy
from uv_sim.solids import Solids, lipschitz, polygon_signed_distance_2d, seabed_depth_kernel

_EPS = 1e-12
#: Side [m] of the cells over which a fan's seabed depth is bounded (:func:`seabed_floor_cells`).
FLOOR_CELL_M = 2.0
#: Fans of at least this many beams, reaching at most this far [m], use the cells.
FLOOR_CELLS_MIN_BEAMS = 16
FLOOR_CELLS_MAX_REACH_M = 100.0


@njit(cache=True)
def _ray_prism_circle(ox, oy, od, dx, dy, dd, cx, cy, r, top, bottom) -> float:
    """Entry distance of a ray into a vertical cylinder over [top, bottom] depths; inf if none."""
    rx, ry = ox - cx, oy - cy
    c = rx * rx + ry * ry - r * r
    if c <= 0.0 and top <= od <= bottom:
        return 0.0
    best = math.inf
    a = dx * dx + dy * dy
    if c > 0.0 and a > _EPS:
        b = rx * dx + ry * dy
        disc = b * b - a * c
        if disc >= 0.0:
            t = (-b - math.sqrt(disc)) / a
            if t >= 0.0 and top <= od + t * dd <= bottom:
                best = t
    if abs(dd) > _EPS:
        for cap in (top, bottom):
            if math.isfinite(cap):
                t = (cap - od) / dd
                if 0.0 <= t < best:
                    hx, hy = rx + t * dx, ry + t * dy
                    if hx * hx + hy * hy <= r * r:
                        best = t
    return best


@njit(cache=True)
def _ray_prism_polygon(ox, oy, od, dx, dy, dd, edges, first, count, top, bottom) -> float:
    """Entry distance of a ray into a polygon extruded over [top, bottom] depths; inf if none."""
    inside_xy = polygon_signed_distance_2d(edges, first, count, ox, oy) <= 0.0
    if inside_xy and top <= od <= bottom:
        return 0.0
    best = math.inf
    for k in range(first, first + count):
        ax, ay = edges[k, 0], edges[k, 1]
        ex, ey = edges[k, 2] - ax, edges[k, 3] - ay
        den = dx * ey - dy * ex
        if abs(den) <= _EPS:
            continue
        aox, aoy = ax - ox, ay - oy
        t = (aox * ey - aoy * ex) / den
        s = (aox * dy - aoy * dx) / den
        if 0.0 <= t < best and 0.0 <= s <= 1.0 and top <= od + t * dd <= bottom:
            best = t
    if abs(dd) > _EPS:
        for cap in (top, bottom):
            if math.isfinite(cap):
                t = (cap - od) / dd
                if 0.0 <= t < best and \
                        polygon_signed_distance_2d(edges, first, count, ox + t * dx, oy + t * dy) <= 0.0:
                    best = t
    return best


@njit(cache=True)
def _ray_box(ox, oy, od, dx, dy, dd, box) -> float:
    """Entry distance of a ray into an oriented box (slab method); inf if none, 0 from inside."""
    c, s = math.cos(box[6]), math.sin(box[6])
    px, py = ox - box[0], oy - box[1]
    lo = (c * px + s * py, -s * px + c * py, od - box[2])
    ld = (c * dx + s * dy, -s * dx + c * dy, dd)
    half = (box[3], box[4], box[5])
    tmin, tmax = -math.inf, math.inf
    for i in range(3):
        if abs(ld[i]) <= _EPS:
            if abs(lo[i]) > half[i]:
                return math.inf
        else:
            t1, t2 = (-half[i] - lo[i]) / ld[i], (half[i] - lo[i]) / ld[i]
            tmin, tmax = max(tmin, min(t1, t2)), min(tmax, max(t1, t2))
    if tmax < max(tmin, 0.0):
        return math.inf
    return max(tmin, 0.0)


@njit(cache=True)
def _ray_sphere(ox, oy, od, dx, dy, dd, sp) -> float:
    """Entry distance of a unit-direction ray into a sphere; inf if none, 0 from inside."""
    rx, ry, rz = ox - sp[0], oy - sp[1], od - sp[2]
    c = rx * rx + ry * ry + rz * rz - sp[3] * sp[3]
    if c <= 0.0:
        return 0.0
    b = rx * dx + ry * dy + rz * dd
    disc = b * b - c
    if disc < 0.0 or b > 0.0:
        return math.inf
    return -b - math.sqrt(disc)


@njit(cache=True)
def _march_seabed(ox, oy, od, dx, dy, dd, params, hills, lip, t0, gap0, t1) -> tuple:
    """(first crossing in [t0, t1] or inf, the gap at t1) of the ray, the gap at t0 being ``gap0`` > 0.

    ``gap(t) = seabed depth − ray depth`` falls at most at ``lip·|d_xy| + d_depth`` per metre, so a
    step of gap / rate cannot pass the surface (with a 2 cm floor); the crossing is then refined.
    """
    rate = lip * math.sqrt(dx * dx + dy * dy) + dd
    t, gap = t0, gap0
    for _ in range(100000):
        if t >= t1:
            break
        t_new = min(t + max(gap / rate, 0.02), t1) if rate > _EPS else t1
        g_new = seabed_depth_kernel(params, hills, ox + t_new * dx, oy + t_new * dy) - (od + t_new * dd)
        if g_new <= 0.0:
            return _refine_crossing(ox, oy, od, dx, dy, dd, params, hills, t, gap, t_new, g_new), g_new
        t, gap = t_new, g_new
    return math.inf, gap


@njit(cache=True)
def _refine_crossing(ox, oy, od, dx, dy, dd, params, hills, lo, g_lo, hi, g_hi) -> float:
    """The crossing in [lo, hi] (gap > 0 at lo, ≤ 0 at hi) to 1e-7 m (false position, Illinois)."""
    side = 0
    for _k in range(100):
        if hi - lo < 1e-7 or g_hi == 0.0:
            break
        m = hi - g_hi * (hi - lo) / (g_hi - g_lo)
        if not lo < m < hi:
            m = 0.5 * (lo + hi)
        gm = seabed_depth_kernel(params, hills, ox + m * dx, oy + m * dy) - (od + m * dd)
        if abs(gm) < 1e-10:
            return m
        if gm > 0.0:
            lo, g_lo = m, gm
            if side == -1:
                g_hi *= 0.5
            side = -1
        else:
            hi, g_hi = m, gm
            if side == 1:
                g_lo *= 0.5
            side = 1
    return hi


@njit(cache=True)
def _ray_seabed(ox, oy, od, dx, dy, dd, params, hills, lip, t_max) -> float:
    """First distance ≤ t_max at which the ray reaches the seabed; inf if none (:func:`_march_seabed`)."""
    gap = seabed_depth_kernel(params, hills, ox, oy) - od
    if gap <= 0.0:
        return 0.0
    return _march_seabed(ox, oy, od, dx, dy, dd, params, hills, lip, 0.0, gap, t_max)[0]


@njit(cache=True)
def seabed_floor_cells(params, hills, x0, y0, cell_m, n) -> np.ndarray:
    """(n, n, 2) per square cell [x0 + i·c, x0 + (i+1)·c] × [y0 + j·c, …] (index [i, j]): a lower
    bound [m] of the seabed's depth over it and a bound G of |∇depth| over it (the slope plus each
    hill's |h|/r·u·exp(−u²/2) at the u = ρ/r of the cell nearest 1, where it peaks).  The depth
    bound is the larger of two: the plane's least there less each hill's most (its height at the
    cell's point nearest its centre; a pit's, h < 0, least, at the farthest corner), and Taylor's at
    the centre, ``depth − |∇depth|·ρ − K·ρ²/2`` (ρ half the diagonal, K a bound of the Hessian's
    norm over the cell); G is also at most ``|∇depth| + K·ρ``.  Each Gaussian factor is separable in x and y:
    per hill, n exponentials per axis, not n².
    """
    out = np.empty((n, n, 2))
    slope = math.hypot(params[1], params[2])
    h_count = hills.shape[0]
    # every term is separable in x and y: per hill and column (row), the nearest and farthest
    # offsets and their Gaussian factors
    near_x, far_x, gn_x, gf_x, gc_x = np.empty((h_count, n)), np.empty((h_count, n)), np.empty((h_count, n)), \
        np.empty((h_count, n)), np.empty((h_count, n))
    near_y, far_y, gn_y, gf_y, gc_y = np.empty((h_count, n)), np.empty((h_count, n)), np.empty((h_count, n)), \
        np.empty((h_count, n)), np.empty((h_count, n))
    for k in range(h_count):
        cx, cy, r = hills[k, 0], hills[k, 1], hills[k, 3]
        w = -0.5 / (r * r)
        for i in range(n):
            a, b = x0 + i * cell_m - cx, x0 + (i + 1) * cell_m - cx
            near_x[k, i], far_x[k, i] = max(a, -b, 0.0), max(abs(a), abs(b))
            gn_x[k, i], gf_x[k, i] = math.exp(w * near_x[k, i] ** 2), math.exp(w * far_x[k, i] ** 2)
            gc_x[k, i] = math.exp(w * (0.5 * (a + b)) ** 2)
            a, b = y0 + i * cell_m - cy, y0 + (i + 1) * cell_m - cy
            near_y[k, i], far_y[k, i] = max(a, -b, 0.0), max(abs(a), abs(b))
            gn_y[k, i], gf_y[k, i] = math.exp(w * near_y[k, i] ** 2), math.exp(w * far_y[k, i] ** 2)
            gc_y[k, i] = math.exp(w * (0.5 * (a + b)) ** 2)
    half_diagonal = cell_m * math.sqrt(0.5)
    for i in range(n):
        xa = x0 + i * cell_m
        xb = xa + cell_m
        for j in range(n):
            ya = y0 + j * cell_m
            yb = ya + cell_m
            d = params[0] + min(params[1] * xa, params[1] * xb) + min(params[2] * ya, params[2] * yb)
            xc, yc = 0.5 * (xa + xb), 0.5 * (ya + yb)
            centre = params[0] + params[1] * xc + params[2] * yc
            gcx, gcy = params[1], params[2]              # the gradient at the centre
            g = slope
            curv = 0.0                                   # a bound of the Hessian's norm over the cell
            for k in range(h_count):
                h, r = hills[k, 2], hills[k, 3]
                e0, e1 = gn_x[k, i] * gn_y[k, j], gf_x[k, i] * gf_y[k, j]
                d -= h * (e0 if h > 0.0 else e1)
                ec = h * gc_x[k, i] * gc_y[k, j]
                centre -= ec
                gcx += ec * (xc - hills[k, 0]) / (r * r)
                gcy += ec * (yc - hills[k, 1]) / (r * r)
                u0 = math.sqrt(near_x[k, i] ** 2 + near_y[k, j] ** 2) / r
                if u0 >= 1.0:
                    g += abs(h) / r * u0 * e0
                else:
                    u1 = math.sqrt(far_x[k, i] ** 2 + far_y[k, j] ** 2) / r
                    g += abs(h) / r * (u1 * e1 if u1 <= 1.0 else 0.6065306597126334)   # e^(−1/2)
                # the Hessian's eigenvalues are h/r²·e·(1 − u²) and h/r²·e: at most |h|/r²·max(1, u²−1)·e,
                # which falls for u ≥ √3
                curv += abs(h) / (r * r) * ((u0 * u0 - 1.0) * e0 if u0 >= 1.7320508075688772 else 1.0)
            grad_c = math.hypot(gcx, gcy)
            g = min(g, grad_c + curv * half_diagonal)
            taylor = centre - grad_c * half_diagonal - 0.5 * curv * half_diagonal * half_diagonal
            out[i, j, 0] = max(d, taylor)
            out[i, j, 1] = g
    return out


@njit(cache=True)
def _dda_axis(f: float, i: int, d: float, cell_m: float) -> tuple[float, int, float]:
    """One axis of a 2-D DDA from cell coordinate ``f`` (in cell ``i``) along direction component
    ``d``: the ray length [m] to the first cell border, the cell step (±1, 0) and the length per cell [m].
    """
    if d > _EPS:
        return (i + 1 - f) * cell_m / d, 1, cell_m / d
    if d < -_EPS:
        return (f - i) * cell_m / -d, -1, cell_m / -d
    return math.inf, 0, math.inf


@njit(cache=True)
def _ray_seabed_cells(ox, oy, od, dx, dy, dd, params, hills, lip, t_max, gap, floor, x0, y0, cell_m) -> float:
    """:func:`_ray_seabed` (``gap``: the seabed's depth less the origin's) marching only through the
    cells of ``floor`` (:func:`seabed_floor_cells`) where the ray gets as deep as the cell's bound,
    with the cell's slope bound; the others are crossed in one step (2-D DDA).
    """
    if gap <= 0.0:
        return 0.0
    n = floor.shape[0]
    fx, fy = (ox - x0) / cell_m, (oy - y0) / cell_m
    i, j = int(math.floor(fx)), int(math.floor(fy))
    tx, sx, ddx = _dda_axis(fx, i, dx, cell_m)
    ty, sy, ddy = _dda_axis(fy, j, dy, cell_m)
    t_in, t_known, gap_known = 0.0, 0.0, gap
    while t_in < t_max:
        t_out = min(tx, ty, t_max)
        deepest = od + dd * (t_out if dd > 0.0 else t_in)
        if not (0 <= i < n and 0 <= j < n) or deepest >= floor[i, j, 0]:
            if t_known != t_in:
                gap_known = seabed_depth_kernel(params, hills, ox + t_in * dx, oy + t_in * dy) - (od + t_in * dd)
                if gap_known <= 0.0:
                    return t_in
            bound = min(lip, floor[i, j, 1]) if 0 <= i < n and 0 <= j < n else lip
            hit, gap_known = _march_seabed(ox, oy, od, dx, dy, dd, params, hills, bound, t_in, gap_known, t_out)
            if hit < math.inf:
                return hit
            t_known = t_out
        t_in = t_out
        if tx <= ty:
            i += sx
            tx += ddx
        else:
            j += sy
            ty += ddy
    return math.inf


@njit(cache=True, parallel=False)
def cast_kernel(circles, edges, poly_index, poly_depths, boxes, spheres, sb_params, hills, has_seabed,
                origin_xyz, dirs_xyz, range_max_m, with_solids, with_seabed) -> np.ndarray:
    """(B,) first-hit distances [m] of unit rays (B, 3) from an ENU origin; inf: no hit in range."""
    n = dirs_xyz.shape[0]
    out = np.empty(n)
    ox, oy, od = origin_xyz[0], origin_xyz[1], -origin_xyz[2]
    lip = lipschitz(sb_params, hills) if has_seabed else 0.0
    # a fan over hills: the bounds of the seabed's depth on cells round the sensor, shared by its beams
    cells = has_seabed and with_seabed and hills.shape[0] > 0 and n >= FLOOR_CELLS_MIN_BEAMS \
        and range_max_m <= FLOOR_CELLS_MAX_REACH_M
    c = FLOOR_CELL_M
    m = int(math.ceil(2.0 * range_max_m / c)) + 2 if cells else 0
    x0, y0 = ox - range_max_m - c, oy - range_max_m - c
    floor = seabed_floor_cells(sb_params, hills, x0, y0, c, m)
    gap0 = seabed_depth_kernel(sb_params, hills, ox, oy) - od if cells else 0.0
    for i in prange(n):
        dx, dy, dd = dirs_xyz[i, 0], dirs_xyz[i, 1], -dirs_xyz[i, 2]
        t_max = range_max_m
        if dd < -_EPS:                                   # going up: the surface ends the water
            t_max = min(t_max, max(od, 0.0) / -dd)
        best = math.inf
        if with_solids:
            for k in range(circles.shape[0]):
                best = min(best, _ray_prism_circle(ox, oy, od, dx, dy, dd, circles[k, 0], circles[k, 1],
                                                   circles[k, 2], circles[k, 3], circles[k, 4]))
            for p in range(poly_index.shape[0]):
                best = min(best, _ray_prism_polygon(ox, oy, od, dx, dy, dd, edges, poly_index[p, 0],
                                                    poly_index[p, 1], poly_depths[p, 0], poly_depths[p, 1]))
            for b in range(boxes.shape[0]):
                best = min(best, _ray_box(ox, oy, od, dx, dy, dd, boxes[b]))
            for s in range(spheres.shape[0]):
                best = min(best, _ray_sphere(ox, oy, od, dx, dy, dd, spheres[s]))
        if has_seabed and with_seabed:
            t_sb = min(best, t_max)
            best = min(best, _ray_seabed_cells(ox, oy, od, dx, dy, dd, sb_params, hills, lip, t_sb, gap0, floor, x0, y0,
                                         c)
                       if cells else _ray_seabed(ox, oy, od, dx, dy, dd, sb_params, hills, lip, t_sb))
        out[i] = best if best <= t_max else math.inf
    return out


def cast_rays_3d(solids: Solids, origin_xyz: np.ndarray, dirs_xyz: np.ndarray, range_max_m: float = math.inf,
                 with_solids: bool = True, with_seabed: bool = True) -> np.ndarray:
    """Distance [m] along each unit ray (B, 3) (ENU) from ``origin_xyz`` (ENU) to the first solid or
    seabed surface; ``+inf`` where nothing is hit within ``range_max_m`` or before the surface.
    An origin inside a solid gives 0.
    """
    d = np.ascontiguousarray(np.asarray(dirs_xyz, float).reshape(-1, 3))
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return cast_kernel(*solids.packed(), np.asarray(origin_xyz, float).reshape(3), d, float(range_max_m),
                       with_solids, with_seabed)


@dataclass
class SonarConfig:
    """Imaging sonar: fields of view [rad], beams across each, tilt of the fan's centre [rad]
    (positive up), range limits [m], range noise σ [m] and its seed.
    """

    h_fov_rad: float = math.radians(120.0)
    v_fov_rad: float = math.radians(60.0)
    h_beams: int = 64
    v_beams: int = 16
    tilt_rad: float = 0.0
    range_min_m: float = 0.3
    range_max_m: float = 20.0
    noise_sigma_m: float = 0.0
    seed: int = 0


def _fan(fov_rad: float, n: int) -> np.ndarray:
    """Angles [rad], n of them, evenly across a field of view, centred on 0 (one beam: straight ahead)."""
    if n == 1:
        return np.zeros(1)
    return np.linspace(-fov_rad / 2.0, fov_rad / 2.0, n)


class Sonar:
    """A 3-D imaging sonar: ``h_beams × v_beams`` rays from the origin of its own frame (``sonar_link``,
    x along the boresight), which sits in ``base_link`` where its mount says (default: at the origin).
    """

    def __init__(self, config: SonarConfig) -> None:
        self.config = config
        self._rng = np.random.default_rng(config.seed)
        az = _fan(config.h_fov_rad, config.h_beams)
        el = _fan(config.v_fov_rad, config.v_beams) + config.tilt_rad
        a, e = np.meshgrid(az, el, indexing='xy')
        self.azimuth_rad, self.elevation_rad = a.ravel(), e.ravel()
        self.body_dirs = np.stack([np.cos(self.elevation_rad) * np.cos(self.azimuth_rad),
                                   np.cos(self.elevation_rad) * np.sin(self.azimuth_rad),
                                   np.sin(self.elevation_rad)], axis=1)     # (B, 3) in the sonar's frame (FLU)

    def ranges(self, solids: Solids, position_xyz: np.ndarray, rpy: np.ndarray,
               mount: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """(B,) measured ranges [m] from the vehicle's ``map`` pose; ``nan`` for a beam with no return
        in range.  ``mount``: the sonar's (offset [m], 3×3 rotation) in ``base_link``; None = at the origin.
        """
        cfg = self.config
        rot = rotation_matrix_from_rpy(*map(float, rpy))
        origin = np.asarray(position_xyz, float)
        if mount is not None:
            offset, mount_rot = mount
            origin = origin + rot @ np.asarray(offset, float)
            rot = rot @ np.asarray(mount_rot, float)
        world = self.body_dirs @ rot.T
        r = cast_rays_3d(solids, origin, world, cfg.range_max_m)
        if cfg.noise_sigma_m > 0.0:
            r = r + self._rng.normal(0.0, cfg.noise_sigma_m, r.shape)
        return np.where((r >= cfg.range_min_m) & (r <= cfg.range_max_m), r, np.nan)

    def points(self, solids: Solids, position_xyz: np.ndarray, rpy: np.ndarray,
               mount: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """(M, 4) float32 x, y, z [m] in the sonar's frame and range [m] of the beams that returned."""
        r = self.ranges(solids, position_xyz, rpy, mount)
        ok = np.isfinite(r)
        xyz = self.body_dirs[ok] * r[ok, None]
        return np.hstack([xyz, r[ok, None]]).astype(np.float32)


def altitude(solids: Solids, position_xyz: np.ndarray, rpy: np.ndarray, range_max_m: float) -> float:
    """Altimeter: distance [m] along ``base_link``'s −z to the seabed; ``+inf`` without one in range."""
    if solids.seabed is None:
        return math.inf
    down = rotation_matrix_from_rpy(*map(float, rpy)) @ np.array([0.0, 0.0, -1.0])
    return float(cast_rays_3d(solids, position_xyz, down[None, :], range_max_m, with_solids=False)[0])
