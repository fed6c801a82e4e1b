"""Fake radar: ray casting against the true scene geometry (no rclpy).

Ranges follow REP-117: ``+inf`` when nothing is hit within ``range_max_m``, ``-inf`` when the hit is
closer than ``range_min_m``.  All beams are cast at once with numpy.

In a 3-D scene (:attr:`uv_sim.scene.Scene.is_3d`) the fan is horizontal at the vehicle's depth and is
cast with :func:`uv_sim.sonar.cast_rays_3d` (:meth:`Radar.scan_3d`): an obstacle with a
``depth_range``, a box or a sphere is seen only where that plane cuts it (at the vehicle's depth
inside its range), and the seabed where it rises above the vehicle's depth.  A 2-D scene is cast as
it always was (:meth:`Radar.scan`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from uv_sim.scene import Geometry, Scene, distance, merge, moved_geometry, moved_solids
from uv_sim.solids import Solids, merge_solids, signed_distance
from uv_sim.sonar import cast_rays_3d
from uv_sim.spatial import LocalGeometry, LocalSolids


def cast_rays(geometry: Geometry, origin_xy: np.ndarray, angles_rad: np.ndarray) -> np.ndarray:
    """Distance [m] along each ray from ``origin_xy`` at world angles ``angles_rad`` to the first
    surface; ``+inf`` where a ray hits nothing.  An origin inside an obstacle gives 0.
    """
    o = np.asarray(origin_xy, float)
    d = np.stack([np.cos(angles_rad), np.sin(angles_rad)], axis=1)          # (B, 2)
    best = np.full(len(angles_rad), np.inf)
    if len(geometry.circles):
        c = geometry.circles
        oc = o[None, :] - c[:, :2]                                           # (C, 2)
        b = d @ oc.T                                                         # (B, C)
        cc = np.einsum('ij,ij->i', oc, oc) - c[:, 2] ** 2                    # (C,)
        disc = b ** 2 - cc[None, :]
        with np.errstate(invalid='ignore'):
            sq = np.sqrt(disc)
        t1, t2 = -b - sq, -b + sq
        t = np.where(t1 >= 0.0, t1, np.where(t2 >= 0.0, 0.0, np.inf))       # inside -> 0
        t = np.where(disc >= 0.0, t, np.inf)
        best = np.minimum(best, t.min(axis=1))
    edges = geometry.edges
    if len(edges):
        a = edges[:, 0:2]
        e = edges[:, 2:4] - a                                                # (E, 2)
        ao = a - o[None, :]                                                  # (E, 2)
        best = _edge_hits(best, np.ascontiguousarray(d), np.ascontiguousarray(e), np.ascontiguousarray(ao))
    return best


def cast_rays_edges_numpy(d: np.ndarray, e: np.ndarray, ao: np.ndarray) -> np.ndarray:
    """(B,) nearest crossing [m] of the rays (unit directions d (B, 2)) with the edges (from the
    origin to their start ``ao`` (E, 2), along ``e`` (E, 2)); ``inf`` for none: the numpy form
    (reference) of :func:`_edge_hits`.
    """
    denom = d[:, 0:1] * e[None, :, 1] - d[:, 1:2] * e[None, :, 0]            # cross(d, e)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (ao[None, :, 0] * e[None, :, 1] - ao[None, :, 1] * e[None, :, 0]) / denom
        s = (ao[None, :, 0] * d[:, 1:2] - ao[None, :, 1] * d[:, 0:1]) / denom
    ok = (np.abs(denom) > 1e-12) & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
    return np.where(ok, t, np.inf).min(axis=1)


@njit(cache=True)
def _edge_hits(best: np.ndarray, d: np.ndarray, e: np.ndarray, ao: np.ndarray) -> np.ndarray:
    """``min(best, cast_rays_edges_numpy(d, e, ao))`` per ray, the same arithmetic edge by edge."""
    out = best.copy()
    for i in range(d.shape[0]):
        dx, dy = d[i, 0], d[i, 1]
        for j in range(e.shape[0]):
            denom = dx * e[j, 1] - dy * e[j, 0]
            if not abs(denom) > 1e-12:
                continue
            t = (ao[j, 0] * e[j, 1] - ao[j, 1] * e[j, 0]) / denom
            s = (ao[j, 0] * dy - ao[j, 1] * dx) / denom
            if t >= 0.0 and s >= 0.0 and s <= 1.0 and t < out[i]:
                out[i] = t
    return out


@dataclass
class RadarConfig:
    """Radar parameters: beams, field of view [rad], ranges [m], noise σ [m], seed."""

    beams: int = 360
    fov_rad: float = 2.0 * np.pi
    range_min_m: float = 0.1
    range_max_m: float = 10.0
    noise_sigma_m: float = 0.0
    seed: int = 0


class Radar:
    """A planar scanning radar, beams in its own frame (``radar_link``; angle 0 along its x axis).

    :meth:`scan` and :meth:`scan_3d` cast a level fan from the sensor's pose; :meth:`scan_rotated`
    and :meth:`scan_3d_rotated` a fan with any orientation (a tilted or upside-down mount).
    """

    def __init__(self, config: RadarConfig) -> None:
        self.config = config
        self._rng = np.random.default_rng(config.seed)
        full_circle = abs(config.fov_rad - 2.0 * np.pi) < 1e-9
        n = config.beams
        self.angle_min_rad = -config.fov_rad / 2.0 if not full_circle else -np.pi
        self.angle_increment_rad = config.fov_rad / (n if full_circle else max(n - 1, 1))
        self.body_angles_rad = self.angle_min_rad + self.angle_increment_rad * np.arange(n)

    @property
    def reach_m(self) -> float:
        """Farthest a true range can be and still be measured in range [m] (the noise bounded at 6 σ):
        obstacles farther away need not be cast against.
        """
        return self.config.range_max_m + 6.0 * self.config.noise_sigma_m + 1.0

    @property
    def angle_max_rad(self) -> float:
        """Angle of the last beam [rad] in the radar's frame."""
        return float(self.body_angles_rad[-1])

    def scan(self, geometry: Geometry, x_m: float, y_m: float, yaw_rad: float) -> np.ndarray:
        """Ranges [m] of one level sweep from the sensor's pose (x, y, yaw) in ``map``, REP-117 coded."""
        return self.measure(cast_rays(geometry, np.array([x_m, y_m]), self.body_angles_rad + yaw_rad))

    def scan_3d(self, solids: Solids, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> np.ndarray:
        """Ranges [m] of one horizontal sweep at ENU (x, y, z = −depth) against 3-D solids."""
        a = self.body_angles_rad + yaw_rad
        dirs = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
        return self.measure(cast_rays_3d(solids, np.array([x_m, y_m, z_m]), dirs, self.reach_m))

    def fan_dirs(self, rotation: np.ndarray) -> np.ndarray:
        """(B, 3) unit beam directions in ``map`` of a fan whose frame has ``rotation`` (sensor → map)."""
        a = self.body_angles_rad
        return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1) @ np.asarray(rotation, float).T

    def scan_rotated(self, geometry: Geometry, origin_xy: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Ranges [m] of one sweep of a fan with any orientation (``rotation``: sensor → map) in a 2-D
        scene: obstacles are vertical prisms, so a beam at elevation e meets a wall at 1/cos e times
        its horizontal distance; a vertical beam sees nothing.
        """
        d = self.fan_dirs(rotation)
        h = np.hypot(d[:, 0], d[:, 1])
        t = cast_rays(geometry, np.asarray(origin_xy, float)[:2], np.arctan2(d[:, 1], d[:, 0]))
        with np.errstate(divide='ignore', invalid='ignore'):
            r = np.where(h > 1e-9, t / h, np.inf)
        return self.measure(r)

    def scan_3d_rotated(self, solids: Solids, origin_xyz: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Ranges [m] of one sweep of a fan with any orientation (``rotation``: sensor → map) from an
        ENU origin against 3-D solids.
        """
        return self.measure(cast_rays_3d(solids, np.asarray(origin_xyz, float), self.fan_dirs(rotation),
                                         self.reach_m))

    def measure(self, r: np.ndarray) -> np.ndarray:
        """True ranges [m] to measured ones: seeded noise, then REP-117 coding."""
        cfg = self.config
        if cfg.noise_sigma_m > 0.0:
            r = r + self._rng.normal(0.0, cfg.noise_sigma_m, r.shape)
        r = np.where(r > cfg.range_max_m, np.inf, r)
        return np.where(r < cfg.range_min_m, -np.inf, r)


class PlanarWorld:
    """A 2-D scene as the simulator's hull and radar meet it: the obstacles are vertical prisms, so
    only x, y [m] count (the fan is cast as it always was).

    The obstacles that stand still are indexed (``local``, :class:`uv_sim.spatial.LocalGeometry`): a
    sweep is cast against those within the radar's reach and the clearance looks only near the hull,
    so their cost follows what is near, not the size of the scene; ``moving`` (the moving obstacles
    where they are now) always counts.  The answers are those of the whole geometry.  ``whole``
    gives the scene as it stands now (built only when asked for).
    """

    def __init__(self, local: LocalGeometry, moving: Geometry | None, whole: Callable[[], Scene],
                 local_solids: LocalSolids | None = None) -> None:
        self.local = local
        self.moving = moving if moving is not None and not moving.is_empty() else None
        self._whole = whole
        self._local_solids = local_solids

    @property
    def geometry(self) -> Geometry:
        """Every obstacle where it is now."""
        return self._whole().geometry

    @property
    def solids(self) -> Solids:
        """Every obstacle as a prism, where it is now."""
        return self._whole().solids

    def point(self, pos_xyz: np.ndarray) -> np.ndarray:
        """The coordinates the clearance depends on: x, y [m]."""
        return pos_xyz[:2]

    def near(self, x_m: float, y_m: float, reach_m: float) -> Geometry:
        """The obstacles with a point within ``reach_m`` [m] of (x, y) [m] (and perhaps a few more)."""
        near = self.local.near(x_m, y_m, reach_m)
        return near if self.moving is None else merge([near, self.moving])

    def solids_near(self, x_m: float, y_m: float, reach_m: float) -> Solids:
        """The prisms near (x, y) [m] (a sonar in a 2-D scene), as :meth:`near`."""
        if self.moving is not None:
            return self.solids
        if self._local_solids is None:
            self._local_solids = LocalSolids(self.solids)
        return self._local_solids.near(x_m, y_m, reach_m)

    def clearance_m(self, pos_xyz: np.ndarray) -> float:
        """Distance [m] from an ENU position to the nearest obstacle."""
        d = float(self.local.distance(pos_xyz[:2])[0])
        return d if self.moving is None else min(d, float(distance(self.moving, pos_xyz[:2])[0]))

    def level_fan(self, radar: Radar, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> np.ndarray:
        """A level sweep from the sensor's pose (x, y, z [m] ENU, yaw [rad])."""
        return radar.scan(self.near(x_m, y_m, radar.reach_m), x_m, y_m, yaw_rad)

    def rotated_fan(self, radar: Radar, origin_xyz: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """A sweep of a fan with any orientation (``rotation``: sensor → map)."""
        near = self.near(float(origin_xyz[0]), float(origin_xyz[1]), radar.reach_m)
        return radar.scan_rotated(near, origin_xyz[:2], rotation)


class SolidWorld:
    """A 3-D scene as the simulator's hull and radar meet it: solids and seabed, x, y, z [m] count.

    As :class:`PlanarWorld`: the solids that stand still (and the seabed) are indexed (``local``,
    :class:`uv_sim.spatial.LocalSolids`), ``moving`` ones always count.
    """

    def __init__(self, local: LocalSolids, moving: Solids | None, whole: Callable[[], Scene]) -> None:
        self.local = local
        self.moving = moving if moving is not None and moving.count() else None
        self._whole = whole

    @property
    def scene(self) -> Scene:
        """The scene as it stands now."""
        return self._whole()

    @property
    def solids(self) -> Solids:
        """Every solid where it is now, and the seabed."""
        return self._whole().solids

    def point(self, pos_xyz: np.ndarray) -> np.ndarray:
        """The coordinates the clearance depends on: x, y, z [m]."""
        return pos_xyz

    def solids_near(self, x_m: float, y_m: float, reach_m: float) -> Solids:
        """The solids with a point within ``reach_m`` [m] of (x, y) [m] horizontally, and the seabed with
        the hills that matter there.
        """
        near = self.local.near(x_m, y_m, reach_m)
        return near if self.moving is None else merge_solids([near, self.moving], near.seabed)

    def clearance_m(self, pos_xyz: np.ndarray) -> float:
        """Distance [m] from an ENU position to the nearest solid or the seabed."""
        d = float(self.local.distance(pos_xyz)[0])
        return d if self.moving is None else min(d, float(signed_distance(self.moving, pos_xyz, False)[0]))

    def level_fan(self, radar: Radar, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> np.ndarray:
        """A horizontal sweep at the sensor's pose (x, y, z [m] ENU, yaw [rad])."""
        return radar.scan_3d(self.solids_near(x_m, y_m, radar.reach_m), x_m, y_m, z_m, yaw_rad)

    def rotated_fan(self, radar: Radar, origin_xyz: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """A sweep of a fan with any orientation (``rotation``: sensor → map)."""
        near = self.solids_near(float(origin_xyz[0]), float(origin_xyz[1]), radar.reach_m)
        return radar.scan_3d_rotated(near, origin_xyz, rotation)


def world_of(scene: Scene) -> PlanarWorld | SolidWorld:
    """What the simulator's hull and radar meet in ``scene`` (as it stands: its moving obstacles
    indexed where they are): the dimension chosen here, once.
    """
    if scene.is_3d:
        return SolidWorld(LocalSolids(scene.solids), None, lambda: scene)
    return PlanarWorld(LocalGeometry(scene.geometry), None, lambda: scene)


class Worlds:
    """The world at each instant: one world for a scene where nothing moves (built once, never
    rebuilt), else the obstacles that stand still (indexed once) with the moving ones where their
    motions put them at the time asked (built once per distinct time, so a tick's collision check
    and the sweeps due on it share one; the whole scene at that time only when asked for).
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.moving = scene.has_moving
        if not self.moving:
            self._at: tuple[float, PlanarWorld | SolidWorld] = (0.0, world_of(scene))
            return
        self._local = LocalSolids(scene.static_solids) if scene.is_3d else LocalGeometry(scene.static_geometry)
        self._at = (0.0, self._build(0.0))

    def _build(self, t_s: float) -> PlanarWorld | SolidWorld:
        s = self.scene
        moved = []
        for i in s.moving_indices:
            m = s.motions[i]
            off = m.offsets(t_s)[0]
            moved.append(moved_solids(s.obstacle_solids[i], m.origin, off) if s.is_3d
                         else moved_geometry(s.obstacle_geometry[i], m.origin, off))
        whole = _Once(lambda: s.at(t_s))
        if s.is_3d:
            return SolidWorld(self._local, merge_solids(moved), whole)
        return PlanarWorld(self._local, merge(moved), whole)

    def at(self, t_s: float) -> PlanarWorld | SolidWorld:
        """The world at sim time ``t_s`` [s]."""
        if self.moving and t_s != self._at[0]:
            self._at = (t_s, self._build(t_s))
        return self._at[1]


class _Once:
    """A value computed on the first call, then kept."""

    def __init__(self, make: Callable[[], Scene]) -> None:
        self._make, self._value = make, None

    def __call__(self) -> Scene:
        if self._value is None:
            self._value = self._make()
        return self._value
