"""3-D imaging sonar and altimeter: ray casting against :class:`uv_sim.solids.Solids` (no rclpy).

Every beam is a ray from the sensor; its range is the distance to the first solid surface or the
seabed, ``+inf`` when nothing is hit within the range limit or before the ray leaves the water
through the surface (depth 0).  The casts are exact for prisms (side faces and depth caps), boxes
(slabs) and spheres; against the seabed the ray is marched with steps the height field's Lipschitz
bound makes safe, then the crossing is bisected to 1e-6 m.  One numba loop over beams.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from uv_common.frames import rotation_matrix_from_rpy
from uv_sim.solids import Solids, lipschitz, polygon_signed_distance_2d, seabed_depth_kernel

_EPS = 1e-12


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
def _ray_seabed(ox, oy, od, dx, dy, dd, params, hills, lip, t_max) -> float:
    """First distance ≤ t_max at which the ray reaches the seabed; inf if none.

    ``gap(t) = seabed depth − ray depth`` changes at most at ``lip·|d_xy| + |d_depth|`` per metre,
    so a step of gap / rate cannot pass the surface (with a 2 cm floor; then bisection).
    """
    gap = seabed_depth_kernel(params, hills, ox, oy) - od
    if gap <= 0.0:
        return 0.0
    rate = lip * math.sqrt(dx * dx + dy * dy) + abs(dd)
    if rate <= _EPS:
        return math.inf
    t = 0.0
    for _ in range(100000):
        if t >= t_max:
            return math.inf
        t_new = min(t + max(gap / rate, 0.02), t_max)
        g_new = seabed_depth_kernel(params, hills, ox + t_new * dx, oy + t_new * dy) - (od + t_new * dd)
        if g_new <= 0.0:
            lo, hi = t, t_new
            for _k in range(60):
                mid = 0.5 * (lo + hi)
                gm = seabed_depth_kernel(params, hills, ox + mid * dx, oy + mid * dy) - (od + mid * dd)
                if gm > 0.0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-7:
                    break
            return hi
        t, gap = t_new, g_new
    return math.inf


@njit(cache=True, parallel=False)
def cast_kernel(circles, edges, poly_index, poly_depths, boxes, spheres, sb_params, hills, has_seabed,
                origin_xyz, dirs_xyz, range_max_m, with_solids, with_seabed) -> np.ndarray:
    """(B,) first-hit distances [m] of unit rays (B, 3) from an ENU origin; inf: no hit in range."""
    n = dirs_xyz.shape[0]
    out = np.empty(n)
    ox, oy, od = origin_xyz[0], origin_xyz[1], -origin_xyz[2]
    lip = lipschitz(sb_params, hills) if has_seabed else 0.0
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
            best = min(best, _ray_seabed(ox, oy, od, dx, dy, dd, sb_params, hills, lip, min(best, t_max)))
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
