"""The navigator's 3-D parts (no rclpy): A* on the voxel map, and the 3-D distance field the dynamic
window samples at the depths its rollouts are expected to have.

* :class:`VoxelPlanner` (a :class:`uv_planning.navigator.GlobalPlanner`): its map is ``/voxel_map``
  (the centres of the voxels the mapper holds occupied); it rebuilds the 3-D costmap from them
  (:func:`voxel_costmap`: 100 occupied, 99 closer than the passing distance, 1–97 soft cost over
  ``soft_cost_distance_m``, 0 elsewhere; the seabed is occupied voxels like any other; unknown
  voxels are free, as in 2-D) and the capped 3-D distance field; it plans with
  :func:`uv_planning.astar3d.plan_on_costmap3d` from the vehicle's voxel to the goal's (depth limits
  ``min_depth_m``/``max_depth_m`` and the deepest seabed the altimeter confirmed
  (:meth:`VoxelPlanner.observe_altitude`), vertical steps weighted
  by ``vertical_weight``); the voxel path is shortened by :func:`uv_planning.astar3d.shortcut3d`
  (every shortcut segment crosses only voxels passable in the costmap *with* the planning margin,
  so it keeps the clearance the voxel path kept) and resampled every ``path_spacing_m`` for the
  critics: ``/plan`` is (N, 3) with ``z = −depth``, its depth anticipated (:func:`anticipate_depth`);
  the goal is reached within the goal tolerance in 3-D; the moving obstacles' bands
  (:meth:`VoxelPlanner.take_tracks`) are a soft cost there;
* :class:`DepthClearance` (a :class:`uv_planning.navigator.Clearance`): the dynamic window still
  chooses (v, ω) in the horizontal plane, but its clearance check and critic read a
  :class:`DepthProfileField`: the 3-D distance at each rollout point's *expected depth* — the depth
  moves from the vehicle's toward the path's depth (at the path point the rollout heads for) no
  faster than ``max_depth_rate_mps``; the window's top speed falls with the depth error; the
  ``/local_plan`` carries the depth profile of the 3-D path (each point's z is the path's z at the
  nearest path point), or holds the first depth out of reach ahead.

Long missions (issue 26): with a :class:`~uv_planning.voxel.VoxelWindow` (bounds larger than
``window_size_m``) the planner's voxel grid is a window that follows the vehicle
(:meth:`VoxelPlanner.follow`), a coarse layer in sparse tiles keeps what left it, and a goal beyond
it is reached by the coarse route (:meth:`VoxelPlanner.coarse_route`, A* in 3-D on the coarse cells: it
climbs over what rises above the goal's depth) refined in the window.

The visited-cell marks of the 2-D costmap are not carried by ``/voxel_map`` (occupied centres only):
the 3-D planner plans without them (a □ trap is left over the top).

The voxel costmap's distance-to-cost step is the package's one (:func:`uv_planning.grid.layer_costmap`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from uv_common.config import setting
from uv_planning import astar as A2
from uv_planning import astar3d as A3
from uv_planning.dwa import BrakingClearance, DwaConfig, PathReference, stitch_to_path
from uv_planning.grid import LETHAL, VIRTUAL, layer_costmap
from uv_planning.grid_parts import outside_map
from uv_planning.moving import band_mask, band_voxels, with_band
from uv_planning.navigator import Candidate, NavigatorConfig, Place, Pose, Route
from uv_planning.replanning import path_blocked
from uv_planning.tiles import SparseTiles, shift_window
from uv_planning.tracks import Track, TrackSet
from uv_planning.voxel import VoxelSpec, VoxelWindow, squared_distance_voxels, traverse_voxels
from uv_planning.voxel_edt import squared_distance_in_box

#: The most cells the 3-D coarse route searches (20 B each in its A* workspace, made per route: 40 MB);
#: a larger box has its layers merged in twos, threes, ... (a merged layer occupied where one of its own is).
COARSE_SEARCH_CELLS = 2_000_000


@dataclass(frozen=True)
class Nav3DConfig:
    """The 3-D additions: grid [m], depth limits [m], vertical weight, distances [m], rates [m/s]."""

    spec: VoxelSpec
    astar: A3.AStar3DConfig = field(default_factory=A3.AStar3DConfig)
    soft_cost_distance_m: float = setting(1.0, '3-D: soft cost decays over this distance beyond the passing '
                                          'distance [m]; 0 = off', 0.0, 100.0)
    max_depth_rate_mps: float = setting(0.4, '3-D: rollouts change depth at most this fast (the regulator\'s '
                                        'setpoint rate) [m/s]', 0.01, 10.0)
    seabed_confirm_readings: int = setting(5, '3-D: the seabed bound moves to the median of this many '
                                           'consecutive valid /altitude readings [readings]', 1, 100)
    altimeter_frame: str = setting('base_link', '3-D: frame of /altitude (the altimeter looks straight down '
                                   'from the vehicle); a reading in another frame is dropped')
    coarse_replace_radius_m: float = setting(15.0, '3-D, rolling window: coarse cells within this horizontal '
                                             'distance of the vehicle take what the window holds (the sonar '
                                             'sees them); farther ones only gain its obstacles [m]', 0.0, 1e4)
    window: VoxelWindow | None = None     # the rolling window over ``spec`` (None: the map is all of it)
    path_spacing_m: float = 0.25
    shortcut: bool = True
    depth_follow_m: float = 0.75
    depth_lag_s: float = 1.0
    brake_decel_mps2: float = 0.2
    depth_error_full_speed_m: float = 0.5
    depth_error_slowest_m: float = 2.0
    slowest_fraction: float = 0.15


def occupied_from_centres(spec: VoxelSpec, centres_xyz: np.ndarray) -> np.ndarray:
    """Boolean (nz, ny, nx) grid holding the voxels of ``map`` points (N, 3) [m]; points off the grid dropped."""
    occ = np.zeros(spec.shape, bool)
    p = np.asarray(centres_xyz, float).reshape(-1, 3)
    if len(p):
        k, r, c = spec.world_to_voxel(p[:, 0], p[:, 1], p[:, 2])
        ok = spec.in_bounds(k, r, c)
        occ[k[ok], r[ok], c[ok]] = True
    return occ


def voxel_costmap(spec: VoxelSpec, occupied: np.ndarray, passing_distance_m: float,
                  soft_cost_distance_m: float, cap_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(costmap int8 (nz, ny, nx), distance [m] float32 capped at ``cap_m``) of an occupancy grid.

    Costmap codes as the 2-D ``/costmap``: 100 occupied, 99 closer than ``passing_distance_m`` to an
    occupied voxel centre, 1–97 soft cost decaying over ``soft_cost_distance_m`` beyond it, 0 free.
    """
    res = spec.resolution
    cap_m = max(cap_m, passing_distance_m + soft_cost_distance_m)
    d2 = squared_distance_voxels(np.ascontiguousarray(occupied), cap_m / res)
    dist = np.minimum(np.sqrt(d2) * np.float32(res), np.float32(cap_m))
    return layer_costmap(dist, occupied, passing_distance_m, soft_cost_distance_m), dist


def update_voxel_costmap(spec: VoxelSpec, occupied: np.ndarray, cost: np.ndarray, dist: np.ndarray,
                         box: tuple[int, int, int, int, int, int], passing_distance_m: float,
                         soft_cost_distance_m: float, cap_m: float) -> None:
    """:func:`voxel_costmap` in place where the voxels of the half-open box (k0, k1, r0, r1, c0, c1)
    changed: exact in the box grown by the cap, from the box grown by twice the cap
    (:func:`uv_planning.voxel_edt.squared_distance_in_box`: each pass only where the next reads it).
    """
    res = spec.resolution
    cap_m = max(cap_m, passing_distance_m + soft_cost_distance_m)
    out, d2 = squared_distance_in_box(occupied, box, cap_m / res)
    d = np.minimum(np.sqrt(d2) * np.float32(res), np.float32(cap_m))
    cost[out] = layer_costmap(d, occupied[out], passing_distance_m, soft_cost_distance_m)
    dist[out] = d


def changed_box(a: np.ndarray, b: np.ndarray) -> tuple[int, int, int, int, int, int] | None:
    """The half-open box (k0, k1, r0, r1, c0, c1) of the voxels where the (nz, ny, nx) grids ``a`` and
    ``b`` differ, or None where they are equal (per-axis reductions: ~20× faster than ``np.nonzero``
    on a 1.3 M-voxel grid).
    """
    diff = a != b
    ks = np.flatnonzero(diff.any(axis=(1, 2)))
    if not len(ks):
        return None
    sub = diff[ks[0]:ks[-1] + 1]
    rs = np.flatnonzero(sub.any(axis=(0, 2)))
    cs = np.flatnonzero(sub.any(axis=(0, 1)))
    return int(ks[0]), int(ks[-1]) + 1, int(rs[0]), int(rs[-1]) + 1, int(cs[0]), int(cs[-1]) + 1


def anticipate_depth(arc_m: np.ndarray, depth_m: np.ndarray, slope: float) -> np.ndarray:
    """A depth profile [m] along a path (arc length ``arc_m`` [m]) that reaches each depth the path
    needs *before* the point that needs it, changing by ``slope`` per metre on the way (the vehicle
    climbs and dives slower than it moves ahead): built backward from the path's end, the shallowest
    of the climbs ahead where one comes, else the deepest of the dives ahead.  The caller checks the
    result against the costmap (anticipating may lead into an obstacle the path went round).
    """
    d = np.asarray(depth_m, float)
    up, down = d.copy(), d.copy()
    for i in range(len(d) - 2, -1, -1):
        step = slope * (arc_m[i + 1] - arc_m[i])
        up[i] = min(d[i], up[i + 1] + step)
        down[i] = max(d[i], down[i + 1] - step)
    return np.where(up < d, up, down)


def resample_polyline(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points of a polyline (N, D) every ``spacing_m`` [m] at most, its vertices kept."""
    if len(points) < 2:
        return np.asarray(points, float).copy()
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(int(math.ceil(np.linalg.norm(b - a) / spacing_m)), 1)
        t = (np.arange(1, n + 1) / n)[:, None]
        out.append(a + t * (b - a))
    return np.vstack(out)


@njit(cache=True)
def _field_at(dist: np.ndarray, origin_x: float, origin_y: float, depth_min: float, res: float, x: np.ndarray,
              y: np.ndarray, depth: np.ndarray, bias_m: float) -> np.ndarray:
    """max(``dist`` [m] at the voxels of the points (x, y [m], depth [m, positive down]) − ``bias_m``,
    0) (float32), 0 off the grid: ``VoxelSpec.world_to_voxel``'s indices, one pass.
    """
    nz, ny, nx = dist.shape
    out = np.empty(x.shape[0], np.float32)
    bias = np.float32(bias_m)
    zero = np.float32(0.0)
    for i in range(x.shape[0]):
        v = zero
        fc, fr, fk = (x[i] - origin_x) / res, (y[i] - origin_y) / res, (depth[i] - depth_min) / res
        if math.isfinite(fc) and math.isfinite(fr) and math.isfinite(fk):
            c, r, k = math.floor(fc), math.floor(fr), math.floor(fk)
            if 0 <= k < nz and 0 <= r < ny and 0 <= c < nx:
                v = dist[int(k), int(r), int(c)]
        out[i] = max(v - bias, zero)
    return out


class DepthProfileField:
    """The 3-D distance field [m] sampled at the depths rollouts are expected to have.

    ``sample(x, y)`` with (S, K) rollout points: point k of rollout s is at the depth that moves from
    ``depth_now_m`` toward the path's depth — interpolated from the path point nearest to the vehicle
    to the one nearest to the rollout's end — by at most ``max_depth_rate_mps`` × t_k.  Any other
    shape: the vehicle's depth.  0 off the grid (as the 2-D field); distances less ``bias_m`` (voxel size).
    """

    def __init__(self, spec: VoxelSpec, distance_m: np.ndarray, rollout_dt_s: float, max_depth_rate_mps: float
                 ) -> None:
        self.spec = spec
        self.distance_m = distance_m
        self.dt_s = rollout_dt_s
        self.rate_mps = max_depth_rate_mps
        self.depth_now_m = 0.0
        self.path: PathReference | None = None
        self.path_depth_m = np.zeros(0)
        self.index_now = 0
        self.lag_s = 0.0                  # the depth starts to change this late [s]
        self.bias_m = 0.0                 # taken off every distance [m]
        self._depths: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None   # the last rollouts' depths

    def set_state(self, depth_now_m: float, path: PathReference | None, path_depth_m: np.ndarray,
                  index_now: int) -> None:
        """The vehicle's depth [m], the path and its depth [m] per point, the path point nearest to the vehicle."""
        self.depth_now_m, self.path, self.path_depth_m, self.index_now = depth_now_m, path, path_depth_m, index_now
        self._depths = None

    def at(self, x: np.ndarray, y: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
        """Distance [m] at ``map`` points (depth positive down); 0 off the grid (float32 field: one
        compiled pass, :func:`_field_at`, the same values as the numpy way below).
        """
        x, y, depth_m = np.asarray(x, float), np.asarray(y, float), np.asarray(depth_m, float)
        if self.distance_m.dtype == np.float32 and x.shape == y.shape == depth_m.shape:
            sp = self.spec
            out = _field_at(self.distance_m, sp.origin_x, sp.origin_y, sp.depth_min, sp.resolution,
                            x.ravel(), y.ravel(), depth_m.ravel(), self.bias_m)
            return out.reshape(x.shape)
        k, r, c = self.spec.world_to_voxel(x, y, -depth_m)
        ok = self.spec.in_bounds(k, r, c)
        out = np.zeros(np.shape(ok), np.float32)
        out[ok] = self.distance_m[k[ok], r[ok], c[ok]]
        return np.maximum(out - self.bias_m, 0.0)

    def rollout_depths(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(S, K) expected depth [m] of rollout points (see the class docstring); the same arrays
        again (the clearance and the moving obstacles' check both ask): the depths computed once.
        """
        cached = self._depths
        if cached is not None and cached[0] is x and cached[1] is y:
            return cached[2]
        out = self._rollout_depths(x, y)
        self._depths = (x, y, out)
        return out

    def _rollout_depths(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        s, kk = x.shape
        d0 = self.depth_now_m
        if self.path is None or len(self.path_depth_m) == 0:
            return np.full((s, kk), d0)
        _, end = self.path.nearest(x[:, -1], y[:, -1])        # the KD-tree's answer, compiled
        frac = np.arange(1, kk + 1) / kk
        idx = np.rint(self.index_now + (np.asarray(end)[:, None] - self.index_now) * frac[None, :]).astype(np.int64)
        target = self.path_depth_m[np.clip(idx, 0, len(self.path_depth_m) - 1)]
        reach = self.rate_mps * np.maximum(self.dt_s * np.arange(1, kk + 1) - self.lag_s, 0.0)[None, :]
        return np.clip(target, d0 - reach, d0 + reach)

    def sample(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance [m] at rollout points (S, K) at their expected depths, else at the vehicle's depth."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.ndim == 2:
            return self.at(x, y, self.rollout_depths(x, y))
        return self.at(x, y, np.full(x.shape, self.depth_now_m))


class VoxelPlanner:
    """A* on the voxel costmap rebuilt from ``/voxel_map``, the path's voxels (see the module docstring)."""

    point_columns = 3

    def __init__(self, cfg3d: Nav3DConfig) -> None:
        self.cfg3d = cfg3d
        self.world = cfg3d.spec                    # the whole bounds' grid (goals are judged on it)
        self.window = cfg3d.window                 # None: the map is all of it, as for small scenes
        self.corner = (0, 0)                       # the window's (row, col) in the world's grid
        self.vspec = cfg3d.spec if cfg3d.window is None else cfg3d.window.spec(self.corner)
        # The coarse layer over the whole mission (windowed only): occupied coarse cells, sparse.
        self.coarse = None if cfg3d.window is None else SparseTiles(3, 16, np.bool_, False)
        self.points = np.zeros((0, 3))             # the last /voxel_map's occupied centres [m]
        self.at: Place | None = None               # where the vehicle was last seen (window centre)
        self.tail_cost = 0.0                       # of the held plan's coarse part beyond the window
        self._tail_of: tuple[int, float] = (0, 0.0)     # (id, tail cost) of the last far candidate
        self.shifts = 0                            # times the window moved
        self.astar = cfg3d.astar
        self.workspace = A3.AStar3DWorkspace()
        self.deepest_seabed_m = -math.inf          # from the altimeter, confirmed: paths stay above it
        self.seabed_readings: deque[float] = deque(maxlen=cfg3d.seabed_confirm_readings)
        self.occupied3d: np.ndarray | None = None
        self.costmap3d: np.ndarray | None = None
        self.distance3d: np.ndarray | None = None
        self.margin3d: np.ndarray | None = None
        self.cells = np.zeros((0, 3), np.int64)
        self.planned_values = np.zeros(0, np.int8)
        self.cells_tree: cKDTree | None = None
        self.passing_m = self.margin_m = self.cap_m = 0.0
        self.slope = 0.0                           # of the anticipated depth profile [m/m]
        self.band_s, self.band_cost = 0.0, 0
        self.tracks = TrackSet(0.0)                # their bands are A*'s soft cost

    def configure(self, cfg: NavigatorConfig, cfg3d: Nav3DConfig | None = None) -> None:
        """New parameters (the grid itself stays: it is read-only); A*'s goal tolerance is the
        navigator's.
        """
        if cfg3d is not None:
            self.cfg3d = cfg3d
            if cfg3d.seabed_confirm_readings != self.seabed_readings.maxlen:
                self.seabed_readings = deque(maxlen=cfg3d.seabed_confirm_readings)
        self.astar = replace(self.cfg3d.astar, goal_tolerance_m=cfg.goal_tolerance_m)
        dwa = cfg.dwa
        self.passing_m = dwa.passing_distance_m
        self.margin_m = dwa.passing_distance_m + cfg.planning_margin_m
        self.cap_m = max(self.margin_m, dwa.passing_distance_m + dwa.clearance_margin_m + dwa.lookahead_m,
                         dwa.passing_distance_m + self.cfg3d.soft_cost_distance_m)
        self.slope = 0.8 * self.cfg3d.max_depth_rate_mps / max(dwa.max_speed_mps, 1e-6)
        self.band_s, self.band_cost = cfg.moving.band_s, cfg.moving.band_cost
        if self.distance3d is not None:
            self.margin3d = self.distance3d < self.margin_m

    @property
    def has_map(self) -> bool:
        """A voxel map was taken."""
        return self.costmap3d is not None

    @property
    def obstacle_distance(self) -> tuple[VoxelSpec, np.ndarray]:
        """(grid, capped 3-D distance [m] to the occupied voxels)."""
        return self.vspec, self.distance3d

    def take_map(self, world_map: np.ndarray) -> bool:
        """Use this ``/voxel_map`` (occupied voxel centres (N, 3) [m] in ``map``): the 3-D costmap and
        distance field, rebuilt where voxels changed.  The grid never changes (a rolling window
        moves in :meth:`follow`, the held path re-indexed): False.
        """
        self.points = np.asarray(world_map, float).reshape(-1, 3)
        self._refresh()
        return False

    def _refresh(self) -> None:
        """The window's occupancy from the points (and the coarse layer), costmap and distance
        updated where it changed.
        """
        occ = occupied_from_centres(self.vspec, self.points)
        if self.coarse is not None:
            self._merge_coarse(occ)
        args = (self.passing_m, self.cfg3d.soft_cost_distance_m, self.cap_m)
        if self.occupied3d is None or self.costmap3d is None or self.margin3d is None:
            self.costmap3d, self.distance3d = voxel_costmap(self.vspec, occ, *args)
            if self.window is not None:
                self.distance3d = self.distance3d.astype(np.float16)    # capped at metres: 2 mm
            self.margin3d = self.distance3d < self.margin_m
        else:
            box = changed_box(occ, self.occupied3d)
            if box is not None:
                update_voxel_costmap(self.vspec, occ, self.costmap3d, self.distance3d, box, *args)
                # the distance changed only there (update_voxel_costmap's region): the margin too
                n = int(math.ceil(self.cap_m / self.vspec.resolution)) + 1
                region = tuple(slice(max(a - n, 0), b + n) for a, b in zip(box[0::2], box[1::2]))
                self.margin3d[region] = self.distance3d[region] < self.margin_m
        self.occupied3d = occ

    # ---- the rolling window and the coarse layer (issue 26) ------------------------------------

    def _coarse_box(self) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
        """(lo, shape) of the window in the coarse layer's cells (k, row, col)."""
        step = self.window.step
        nz, ny, nx = self.vspec.shape
        return ((0, self.corner[0] // step, self.corner[1] // step),
                (-(-nz // step), -(-ny // step), -(-nx // step)))

    def _merge_coarse(self, occ: np.ndarray) -> None:
        """Write the window's sensed voxels ``occ`` into the coarse layer — coarse cells within
        ``coarse_replace_radius_m`` of the vehicle take what the window holds, farther ones only
        gain its obstacles — then mark occupied, in ``occ``, the fine voxels of the coarse cells
        the layer holds occupied where the window holds nothing (unknown to the mapper's window:
        an obstacle seen before it left the window).
        """
        step = self.window.step
        lo, shape = self._coarse_box()
        sensed = np.zeros(shape, bool)                  # block_reduce(occ, step, 'any'), from the points
        if len(self.points):
            k, r, c = self.vspec.world_to_voxel(self.points[:, 0], self.points[:, 1], self.points[:, 2])
            ok = self.vspec.in_bounds(k, r, c)
            sensed[k[ok] // step, r[ok] // step, c[ok] // step] = True
        held = self.coarse.read(lo, shape)
        merged = held | sensed
        if self.at is not None:
            w = self.world
            cm = self.window.coarse_m
            cx = w.origin_x + (lo[2] + np.arange(shape[2]) + 0.5) * cm
            cy = w.origin_y + (lo[1] + np.arange(shape[1]) + 0.5) * cm
            near = np.hypot(cx[None, :] - self.at[0], cy[:, None] - self.at[1]) <= self.cfg3d.coarse_replace_radius_m
            merged = np.where(near[None], sensed, merged)
        self.coarse.write(lo, merged, 'set')
        need = np.argwhere(merged & ~sensed) * step
        if len(need) > 4096:
            fine = (merged & ~sensed).repeat(step, 0).repeat(step, 1).repeat(step, 2)
            occ |= fine[:occ.shape[0], :occ.shape[1], :occ.shape[2]]
        else:
            for k, r, c in need.tolist():
                occ[k:k + step, r:r + step, c:c + step] = True

    def follow(self, at: Place) -> bool:
        """Keep the rolling window (if any) centred on the vehicle at ``at`` (x, y, depth) [m]: it moves
        by whole coarse cells; the costmap, distance field and occupancy follow the shift, the
        entering strips are built from the last map's points and the coarse layer, the held path's
        voxels are re-indexed (not dropped).  True when it moved.
        """
        self.at = at
        if self.window is None:
            return False
        corner = self.window.corner(at[0], at[1], self.corner)
        dr, dc = corner[0] - self.corner[0], corner[1] - self.corner[1]
        if dr == 0 and dc == 0:
            return False
        self.corner = corner
        self.vspec = self.window.spec(corner)
        self.shifts += 1
        shift = (0, dr, dc)
        if self.costmap3d is not None:
            self.costmap3d = shift_window(self.costmap3d, shift, 0)
            self.distance3d = shift_window(self.distance3d, shift, self.cap_m)
            self.occupied3d = shift_window(self.occupied3d, shift, False)
            self.margin3d = shift_window(self.margin3d, shift, False)
            self._refresh()
        if len(self.cells):
            self.cells = self.cells - np.array(shift, np.int64)     # the same world voxels: the tree stays
        return True

    def coarse_route(self, at: Place, goal: Place) -> np.ndarray:
        """The route (M, 3) = (x, y, depth) [m] from ``at`` to ``goal`` over the coarse layer, in 3-D:
        A* (octile, the vertical weight) on the coarse cells, blocked within the planning margin of
        an occupied cell and outside the depth limits, unknown free; it climbs over what rises above
        the goal's depth (a hill between waypoints at different depths).  First with every cell
        below an occupied one in its column counted solid (the sonar sees the seabed's surface,
        what lies under it is rock), then, if that leaves no way, without (a way under a floating
        solid).  Each in the box of the start and goal grown by a tenth of their distance (at least
        20 m; half of it, then the whole bounds when that box holds no way), clamped to the bounds,
        its layers merged when it holds more than :data:`COARSE_SEARCH_CELLS`; the path's corners
        (the same polyline through the cells' centres).

        Raises:
            NoPath, Timeout: as A* ends (a route blocked all round in every box).
        """
        w, step, cm = self.world, self.window.step, self.window.coarse_m
        nzc, hc, wc = -(-w.nz // step), -(-w.ny // step), -(-w.nx // step)

        def cell(p: Place) -> tuple[int, int, int]:
            k = int(math.floor((p[2] - w.depth_min) / cm)) if math.isfinite(p[2]) else 0
            return (min(max(k, 0), nzc - 1),
                    min(max(int(math.floor((p[1] - w.origin_y) / cm)), 0), hc - 1),
                    min(max(int(math.floor((p[0] - w.origin_x) / cm)), 0), wc - 1))
        s, g = cell(at), cell(goal)
        span = math.hypot(g[1] - s[1], g[2] - s[2])
        whole = max(hc, wc)
        boxes: list[tuple[int, int, int, int]] = []
        for fraction in (0.1, 0.5, None):             # a box round start and goal; larger if it holds no way
            grow = whole if fraction is None else min(max(int(math.ceil(20.0 / cm)), int(fraction * span)), whole)
            box = (max(min(s[1], g[1]) - grow, 0), min(max(s[1], g[1]) + grow + 1, hc),
                   max(min(s[2], g[2]) - grow, 0), min(max(s[2], g[2]) + grow + 1, wc))
            if box not in boxes:
                boxes.append(box)
        last = A2.LastFailure()
        for solid_below in (True, False):
            for box in boxes:
                try:
                    route = self._coarse_route_in(s, g, box, nzc, solid_below, (at[2], goal[2]))
                    route[0] = at[0], at[1], route[0, 2] if not math.isfinite(at[2]) else at[2]
                    return route
                except A2.NoPath as exc:
                    last.keep(exc)
        last.raise_it()

    def _coarse_route_in(self, s: tuple[int, int, int], g: tuple[int, int, int], box: tuple[int, int, int, int],
                         nzc: int, solid_below: bool, depths_m: tuple[float, float]) -> np.ndarray:
        """:meth:`coarse_route` in the box (r0, r1, c0, c1) of coarse cells (``nzc`` layers); with merged
        layers, each corner at the depth running from the start's to the goal's (``depths_m`` [m]) along
        the route, within its merged layer.
        """
        w, cm = self.world, self.window.coarse_m
        r0, r1, c0, c1 = box
        # a box too large for the search: layers merged by fz (a layer occupied where one of its own is)
        fz = max(int(math.ceil(nzc * (r1 - r0) * (c1 - c0) / COARSE_SEARCH_CELLS)), 1)
        if fz == 1:
            occ = self.coarse.read((0, r0, c0), (nzc, r1 - r0, c1 - c0))
        else:
            occ = np.stack([self.coarse.read((k, r0, c0), (min(fz, nzc - k), r1 - r0, c1 - c0)).any(axis=0)
                            for k in range(0, nzc, fz)])
        if solid_below:
            occ = np.logical_or.accumulate(occ, axis=0)
        reach = self.margin_m / cm + 0.5                # cells whose centre is this close to an occupied one
        blocked = squared_distance_voxels(np.ascontiguousarray(occ), reach + 1.0) < reach ** 2
        nzc = len(occ)
        layer = w.depth_min + (np.arange(nzc) + 0.5) * fz * cm
        allowed = np.flatnonzero((layer >= self.astar.min_depth_m) & (layer <= self.max_depth_m))
        ks, kg = min(s[0] // fz, nzc - 1), min(g[0] // fz, nzc - 1)
        if len(allowed):                                # the goal's layer within the limits (the start may leave)
            kg = int(np.clip(kg, allowed[0], allowed[-1]))
        sl, gl = (ks, s[1] - r0, s[2] - c0), (kg, g[1] - r0, g[2] - c0)
        free = int(math.ceil((self.margin_m + cm) / cm))
        for p in (sl, gl):                              # the vehicle and the goal are the fine planner's to judge
            lo = [max(a - free, 0) for a in p]
            hi = [min(a + free + 1, n) for a, n in zip(p, blocked.shape)]
            kk, rr, cc = np.ogrid[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
            ball = (kk - p[0]) ** 2 + (rr - p[1]) ** 2 + (cc - p[2]) ** 2 <= free ** 2
            blocked[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] &= ~ball
        mult = np.where(blocked, np.float32(np.inf), np.float32(1.0))
        limited = np.ones(nzc, bool)
        limited[allowed] = False
        mult[limited] = np.inf
        if not np.isfinite(mult[gl]):
            raise A2.NoPath(f'the coarse goal cell {g} is outside the depth limits')
        res = A3.astar3d(mult, sl, gl, 'octile', self.astar.vertical_weight * fz,
                         max_expansions=self.astar.max_expansions)
        cells = res.cells + np.array([0, r0, c0])
        turn = np.ones(len(cells), bool)                       # the corners only: the same polyline
        if len(cells) > 2:
            d = np.diff(cells, axis=0)
            turn[1:-1] = np.any(d[1:] != d[:-1], axis=1)
        cells = cells[turn]
        route = np.column_stack([w.origin_x + (cells[:, 2] + 0.5) * cm, w.origin_y + (cells[:, 1] + 0.5) * cm,
                                 w.depth_min + (cells[:, 0] + 0.5) * fz * cm])
        if fz > 1 and len(route) > 1 and all(math.isfinite(d) for d in depths_m):
            arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route[:, :2], axis=0).T))])
            want = depths_m[0] + (depths_m[1] - depths_m[0]) * arc / max(arc[-1], 1e-9)
            top = w.depth_min + cells[:, 0] * fz * cm
            route[:, 2] = np.clip(want, np.maximum(top + 0.5 * cm, self.astar.min_depth_m),
                                  np.minimum(top + (fz - 0.5) * cm, max(self.max_depth_m, self.astar.min_depth_m)))
        return route

    def _in_window(self, x: float, y: float, inset_m: float = 0.0) -> bool:
        x0, y0, x1, y1 = self.vspec.grid.bounds
        return x0 + inset_m <= x < x1 - inset_m and y0 + inset_m <= y < y1 - inset_m

    def take_tracks(self, tracks: TrackSet) -> None:
        """The moving obstacles now: their bands' voxels (:func:`uv_planning.moving.band_voxels`) are a
        soft cost for the next plans (computed when one is made).
        """
        self.tracks = tracks

    def band_crosses(self, from_index: int) -> bool:
        """A band crosses the held path at or after its voxel ``from_index`` (its voxel centres tested)."""
        if not len(self.tracks) or len(self.cells) <= from_index:
            return False
        centres = A3.cells_to_world(self.vspec, self.cells[from_index:])
        return bool(band_mask(centres, self.tracks, self.band_s, self.margin_m, vertical=True).any())

    def observe_altitude(self, depth_m: float, altitude_m: float) -> None:
        """A valid altimeter reading [m] (REP-117 checked by the caller) at the vehicle's depth [m].

        The deepest seabed *confirmed* bounds how deep a path may go (less the passing distance):
        the bound moves only to the median of the last ``seabed_confirm_readings`` consecutive
        readings' seabed depths, so one reading (or fewer than half of them) far off — a 1000 m
        glitch — never widens it; a real deeper seabed is followed once most of the readings agree.
        The bound only deepens (the seabed seen somewhere stays a fact).
        """
        if not (math.isfinite(altitude_m) and altitude_m > 0.0 and math.isfinite(depth_m)):
            return
        self.seabed_readings.append(depth_m + altitude_m)
        if len(self.seabed_readings) == self.seabed_readings.maxlen:
            self.deepest_seabed_m = max(self.deepest_seabed_m, float(np.median(self.seabed_readings)))

    @property
    def max_depth_m(self) -> float:
        """The deepest a path may go [m]: A*'s limit, the confirmed seabed less the passing distance."""
        if not math.isfinite(self.deepest_seabed_m):
            return self.astar.max_depth_m
        return min(self.astar.max_depth_m, self.deepest_seabed_m - self.passing_m)

    def goal_problem(self, goal: Place) -> str | None:
        """Off the voxel grid horizontally ("outside the map"), or its depth (when known) shallower than
        ``min_depth_m``, below the grid, or below the seabed bound (a goal in the window, or any without
        one), by more than the goal tolerance.
        """
        problem = outside_map(self.world.grid.bounds, goal)
        depth, tol = goal[2], self.astar.goal_tolerance_m
        if problem is not None or math.isnan(depth):
            return problem
        if depth < self.astar.min_depth_m - tol:
            return f'depth {depth:.6g} m is shallower than min_depth_m {self.astar.min_depth_m:g} m'
        if depth > self.vspec.depth_max + tol:
            return f'depth {depth:.6g} m is below the voxel map (deepest {self.vspec.depth_max:g} m)'
        # the seabed bound is what the altimeter saw here: a goal beyond the rolling window (a long
        # mission's next waypoint, over another seabed) is judged once it is in the window
        near = self.window is None or self._in_window(goal[0], goal[1])
        if near and depth > self.max_depth_m + tol:
            return (f'depth {depth:.6g} m is below the seabed bound (seabed at {self.deepest_seabed_m:.2f} m '
                    f'less the passing distance {self.passing_m:g} m)')
        return None

    def goal_distance_m(self, at: Place, goal: Place) -> float:
        """3-D distance [m] (horizontal while the goal's depth is not known)."""
        dz = at[2] - goal[2]
        return math.sqrt((goal[0] - at[0]) ** 2 + (goal[1] - at[1]) ** 2 + (0.0 if math.isnan(dz) else dz) ** 2)

    def progress(self, at: Place, route: Route | None) -> tuple[int, float]:
        """The held voxel nearest to ``at``, and the horizontal distance [m] from the route (the
        rolling window follows ``at`` first).
        """
        self.follow(at)
        i, deviation = 0, 0.0
        if route is not None:
            d, _ = route.reference.tree.query((at[0], at[1]))
            deviation = float(d)
        if self.cells_tree is not None and len(self.cells):
            _, j = self.cells_tree.query([at[0], at[1], -at[2]])
            i = int(j)
        return i, deviation

    def blocked(self, from_index: int) -> bool:
        """:func:`uv_planning.replanning.path_blocked` on the held voxels; with a coarse part beyond
        them (a goal beyond the window), also when the refined voxels left are fewer than a quarter
        of the window's side: the next stretch is refined.
        """
        if self.tail_cost > 0.0 and len(self.cells):
            left_m = A3.path_length3d_m(A3.cells_to_world(self.vspec, self.cells[from_index:]))
            if left_m < 0.25 * self.window.nx * self.vspec.resolution:
                return True
        return path_blocked(self.costmap3d, self.cells, self.planned_values, from_index)

    def plan(self, at: Place, goal: Place, from_index: int, held_blocked: bool) -> Candidate:
        """A* from the vehicle's voxel to the goal's, shortcut, resampled, with the anticipated depth.

        A goal beyond the rolling window: :meth:`coarse_route` to it (3-D), the voxel path to where
        the route leaves the window (less the margin and two coarse cells; :meth:`_plan_far`), then
        the route on, at its own depths.

        Raises:
            PlanningError: A*'s typed failures.
        """
        self.follow(at)
        if self.window is not None and not self._in_window(goal[0], goal[1]):
            return self._plan_far(at, goal, from_index, held_blocked)
        try:
            return self._plan_fine(at, goal, from_index, held_blocked, None)
        except (A3.NoPath, A3.GoalOccupied):
            if self.window is None:
                raise
            # in the window, but the way may lead out of it (round a wall that leaves it)
            route = self.coarse_route(at, goal)
            if all(self._in_window(x, y, self._join_inset_m) for x, y in route[:, :2]):
                raise
            return self._plan_far(at, goal, from_index, held_blocked, route)

    @property
    def _join_inset_m(self) -> float:
        """How far inside the window's edge the refined path joins the coarse route [m]."""
        return self.margin_m + 2.0 * self.window.coarse_m

    def _plan_far(self, at: Place, goal: Place, from_index: int, held_blocked: bool,
                  route: np.ndarray | None = None) -> Candidate:
        """The voxel path to where the coarse ``route`` (M, 3) [m] leaves the window, then the route on.

        The join is the last route point before the window's edge (less the join inset) on a voxel
        passable with the margin (:meth:`_passable`), walking back toward the vehicle when the route
        crosses one that is not there.  The voxel A* runs in a tube round that stretch of the route
        (:meth:`_corridor`: its work bounded by the tube, not the window), then, if that finds no
        way, in the whole window.  When one finds no way to the join (the window knows more than
        the coarse cells), the join moves to the farthest point of the stretch that search reached
        from the vehicle (:meth:`uv_planning.astar3d.AStar3DWorkspace.closed`) if it is two coarse
        cells on: the vehicle goes on along the route and the next plan sees farther; NoPath only
        when the whole window's search reached none.
        """
        if route is None:
            route = self.coarse_route(at, goal)
        dense = resample_polyline(route, 0.5 * self.window.coarse_m)
        x0, y0, x1, y1 = self.vspec.grid.bounds
        e = self._join_inset_m
        inside = (dense[:, 0] >= x0 + e) & (dense[:, 0] < x1 - e) & (dense[:, 1] >= y0 + e) & (dense[:, 1] < y1 - e)
        j = max(int(np.argmin(inside)) if not inside.all() else len(dense), 1)
        ok = self._passable(dense[:j])
        ok[0] = False                                           # the vehicle's own point is no join
        j_join = int(np.flatnonzero(ok)[-1]) if ok.any() else j - 1
        k, r, c = self.vspec.world_to_voxel(dense[:j, 0], dense[:j, 1], -dense[:j, 2])
        on_grid = self.vspec.in_bounds(k, r, c)
        voxels = np.column_stack([k, r, c])
        here = np.array([np.clip(v, 0, n - 1) for v, n in
                         zip(self.vspec.world_to_voxel(at[0], at[1], -at[2]), self.vspec.shape)], np.int64)
        corridor = self._corridor(np.vstack([here[None], voxels[on_grid]]))
        attempts = [corridor, None]               # in a tube round the route (bounded work), else the window
        error = A2.LastFailure()
        for i, tube in enumerate(attempts):
            generation = self.workspace.generation
            try:
                return self._plan_fine(at, self._join_place(dense, j_join), from_index, held_blocked,
                                       self._route_after(route, dense, j_join, goal), tube)
            except (A3.NoPath, A3.GoalOccupied) as exc:
                error.keep(exc)
                if self.workspace.generation == generation:     # no search ran: nothing known reached
                    if i + 1 < len(attempts):
                        continue
                    raise
            reached = ok & on_grid
            reached[reached] = self.workspace.closed(voxels[reached])
            far = np.flatnonzero(reached)
            arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense[:j], axis=0), axis=1))])
            if len(far) and arc[far[-1]] >= self.window.coarse_m * 2.0:     # on along the route: go there
                j_reached = int(far[-1])
                return self._plan_fine(at, self._join_place(dense, j_reached), from_index, held_blocked,
                                       self._route_after(route, dense, j_reached, goal), tube)
            if i + 1 == len(attempts):
                error.raise_it()
        raise AssertionError('unreachable')

    def _corridor(self, voxels: np.ndarray) -> np.ndarray:
        """Mask of the window's voxels within twice the join inset of the route's voxels (N, 3), along
        each axis (boxes round every few of them: a few slice writes).
        """
        spec = self.vspec
        n = int(math.ceil(2.0 * self._join_inset_m / spec.resolution))
        out = np.zeros(spec.shape, bool)
        if not len(voxels):
            return out
        every = max(n // 8, 1)                   # the route's points are at most 2 voxels apart
        keep = np.zeros(len(voxels), bool)
        keep[::every] = True
        keep[-1] = True
        for k, r, c in voxels[keep].tolist():
            out[max(k - n, 0):k + n + 1, max(r - n, 0):r + n + 1, max(c - n, 0):c + n + 1] = True
        return out

    @staticmethod
    def _join_place(dense: np.ndarray, i: int) -> Place:
        return float(dense[i, 0]), float(dense[i, 1]), float(dense[i, 2])

    @staticmethod
    def _route_after(route: np.ndarray, dense: np.ndarray, i: int, goal: Place) -> np.ndarray:
        """The route's corners (K, 3) = (x, y, z = −depth) [m] after point ``i`` of ``dense`` (its
        resampling: the same polyline), the last one the goal itself.
        """
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
        arc_dense = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        after = route[arc > arc_dense[i] + 1e-9]
        tail = np.column_stack([after[:, :2], -after[:, 2]])
        if len(tail):
            tail[-1] = goal[0], goal[1], -goal[2]
        return tail

    def _passable(self, points: np.ndarray) -> np.ndarray:
        """True for the points (N, 3) = (x, y, depth) [m] on a window voxel the fine A* may enter with
        the margin: in the window, below the passing distance's band (costmap < 99), clear of the
        margin, within the depth limits.
        """
        spec = self.vspec
        k, r, c = spec.world_to_voxel(points[:, 0], points[:, 1], -points[:, 2])
        out = spec.in_bounds(k, r, c)
        kk, rr, cc = k[out], r[out], c[out]
        depth = spec.layer_depth(kk)
        out[out] = ((self.costmap3d[kk, rr, cc] < VIRTUAL) & ~self.margin3d[kk, rr, cc]
                    & (depth >= self.astar.min_depth_m) & (depth <= self.max_depth_m))
        return out

    def _plan_fine(self, at: Place, goal: Place, from_index: int, held_blocked: bool,
                   tail: np.ndarray | None, corridor: np.ndarray | None = None) -> Candidate:
        """A* in the window to ``goal``, then the coarse ``tail`` (K, 3) [m] when given; only through
        the voxels of ``corridor`` (a mask of the window) when given (the rest counts as occupied).
        """
        spec = self.vspec
        start = tuple(int(v) for v in spec.world_to_voxel(at[0], at[1], -at[2]))
        goal_v = tuple(int(v) for v in spec.world_to_voxel(goal[0], goal[1], -goal[2]))
        start = tuple(int(np.clip(a, 0, n - 1)) for a, n in zip(start, spec.shape))
        goal_v = tuple(int(np.clip(a, 0, n - 1)) for a, n in zip(goal_v, spec.shape))
        cfg = self.astar
        if math.isfinite(self.deepest_seabed_m):
            # Not under the seabed: voxels below what the sonar saw of it are unknown, and unknown
            # counts as free, so without this A* may route beneath it (seen at 3× real time).
            cfg = replace(cfg, max_depth_m=self.max_depth_m)
        band = (band_voxels(self.vspec, self.tracks, self.band_s, self.margin_m) if len(self.tracks)
                else (np.zeros(0, np.int64),) * 3)
        costmap = with_band(self.costmap3d, band, self.band_cost)
        searched = costmap if corridor is None else np.where(corridor, costmap, np.int8(LETHAL))
        result = A3.plan_on_costmap3d(searched, start, goal_v, spec, cfg, self.margin3d, self.workspace)
        mult = A3.step_multipliers3d(costmap, spec, cfg)
        if not result.ignored_extra_blocked:
            A3.block_where(mult, self.margin3d)
        held = (A3.path_cost3d(mult, self.cells[from_index:], cfg.vertical_weight) + self.tail_cost
                if len(self.cells) and not held_blocked else math.inf)
        way = result.cells if result.escaped_start or not self.cfg3d.shortcut else A3.shortcut3d(mult, result.cells)
        pts = A3.cells_to_world(spec, way)
        if result.goal_cell == goal_v:
            pts[-1] = [goal[0], goal[1], -goal[2]]
        tail_cost, note = 0.0, ''
        pts = self._anticipated(resample_polyline(pts, self.cfg3d.path_spacing_m), mult)
        if tail is not None and len(tail):
            # at the goal's depth, as the refined part ends: its depth needs no anticipation
            tail = np.vstack([pts[-1:], tail])
            tail_cost = A3.path_length3d_m(tail) / spec.resolution          # in voxel edges
            pts = np.vstack([pts, resample_polyline(tail, self.cfg3d.path_spacing_m)[1:]])
            note = f', then {len(tail) - 1} route corners beyond the window'
        found = Candidate(points=pts, route=Route(PathReference(pts[:, :2]), -pts[:, 2]),
                          cost=result.cost + tail_cost, held_cost=held, cells=result.cells,
                          summary=f'{len(result.cells)} voxels, {len(way)} waypoints, cost {result.cost:.1f}, '
                                  f'{result.expansions} expansions' + note)
        self._tail_of = (id(found), tail_cost)
        return found

    def _anticipated(self, pts: np.ndarray, mult: np.ndarray) -> np.ndarray:
        """The path with :func:`anticipate_depth`'s profile (slope: 0.8 × the depth rate over the top
        speed) at every point where it lies in a passable voxel; elsewhere as planned.
        """
        if len(pts) < 2:
            return pts
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[:, :2], axis=0).T))])
        depth = anticipate_depth(arc, -pts[:, 2], self.slope)
        k, r, c = self.vspec.world_to_voxel(pts[:, 0], pts[:, 1], -depth)
        ok = self.vspec.in_bounds(k, r, c)
        ok[ok] = np.isfinite(mult[k[ok], r[ok], c[ok]])
        ok[0] = True                                   # the start may lie in a band it escapes
        return np.column_stack([pts[:, :2], np.where(ok, -depth, pts[:, 2])])

    def adopt(self, candidate: Candidate) -> None:
        """Hold its voxels, their values now, and a tree of their centres."""
        cells = candidate.cells
        self.tail_cost = self._tail_of[1] if self._tail_of[0] == id(candidate) else 0.0
        self.cells = cells
        self.planned_values = self.costmap3d[cells[:, 0], cells[:, 1], cells[:, 2]]
        self.cells_tree = cKDTree(A3.cells_to_world(self.vspec, cells))

    def drop(self) -> None:
        """Hold no path."""
        self.tail_cost = 0.0
        self.cells = np.zeros((0, 3), np.int64)
        self.planned_values = np.zeros(0, np.int8)
        self.cells_tree = None


class DepthClearance:
    """The 3-D distance field at the rollouts' expected depths, gentler braking, the top speed by
    the depth error, and the depth profile of the local plan (see the module docstring).
    """

    def __init__(self, cfg3d: Nav3DConfig) -> None:
        self.cfg3d = cfg3d
        self.dwa = DwaConfig()
        self.field_now: DepthProfileField | None = None

    def configure(self, cfg: NavigatorConfig, cfg3d: Nav3DConfig | None = None) -> None:
        """New parameters."""
        if cfg3d is not None:
            self.cfg3d = cfg3d
        self.dwa = cfg.dwa

    def field(self, obstacle_distance: tuple[VoxelSpec, np.ndarray]) -> DepthProfileField:
        """A depth-profile field on the voxel distance (the one :meth:`prepare` sets each period)."""
        spec, distance = obstacle_distance
        self.field_now = DepthProfileField(spec, distance, self.dwa.rollout_dt_s, self.cfg3d.max_depth_rate_mps)
        self.field_now.lag_s = self.cfg3d.depth_lag_s
        return self.field_now

    def checks(self) -> list[BrakingClearance]:
        """Braking judged at a gentler deceleration than 2-D's: in 3-D the horizontal path may lead
        straight at an obstacle the vehicle is to pass over or under, so it brakes head-on.
        """
        return [BrakingClearance(min(self.cfg3d.brake_decel_mps2, self.dwa.accel_mps2), self.dwa.control_period_s)]

    def prepare(self, pose: Pose, route: Route | None) -> float:
        """The field's depths for this period; the top speed (:meth:`speed_limit_mps`)."""
        if self.field_now is not None:
            index = route.reference.nearest_index(pose.x, pose.y) if route is not None else 0
            self.field_now.set_state(pose.depth_m, route.reference if route is not None else None,
                                     route.depth_m if route is not None else np.zeros(0), index)
        return self.speed_limit_mps(pose, route)

    def speed_limit_mps(self, pose: Pose, route: Route | None) -> float:
        """The dynamic window's top speed [m/s]: full within ``depth_error_full_speed_m`` of the path's
        depth (at the path point nearest to the vehicle), down to ``slowest_fraction`` of it at
        ``depth_error_slowest_m``: the vehicle moves on only as fast as its depth follows.
        """
        top = self.dwa.max_speed_mps
        if route is None or len(route.depth_m) == 0:
            return top
        c = self.cfg3d
        err = abs(route.depth_m[route.reference.nearest_index(pose.x, pose.y)] - pose.depth_m)
        span = max(c.depth_error_slowest_m - c.depth_error_full_speed_m, 1e-6)
        frac = 1.0 - (err - c.depth_error_full_speed_m) / span
        return top * float(np.clip(frac, c.slowest_fraction, 1.0))

    def local_plan(self, traj_xy: np.ndarray, pose: Pose, route: Route, goal_xy: np.ndarray) -> np.ndarray:
        """The rollout, then the next part of the path only when the vehicle is within
        ``depth_follow_m`` of the path's depth: below or above it, the local plan ends with the
        rollout, so the regulator slows down (eq. 9) while the depth catches up.
        """
        if len(route.depth_m):
            i = route.reference.nearest_index(*traj_xy[0])
            ahead = route.depth_m[i:i + max(int(4.0 / self.cfg3d.path_spacing_m), 1)]
            off = np.abs(ahead - pose.depth_m) > self.cfg3d.depth_follow_m
            if off.any():
                # Hold, along the rollout, the first depth ahead that is out of reach: the vehicle
                # climbs or dives toward it while it slows (else it would hold the depth next to
                # it, never reach the one ahead, and never move on).
                target_z = -float(ahead[int(np.argmax(off))])
                return np.column_stack([traj_xy[:, :2], np.full(len(traj_xy), target_z)])
        return stitch_to_path(traj_xy, route.reference, goal_xy)

    def with_vertical(self, points: np.ndarray, pose: Pose | None, route: Route | None) -> np.ndarray:
        """(N, 3) points: z of the path point nearest to each (the vehicle's depth without a path)."""
        pts_xy = np.asarray(points, float)
        if pts_xy.shape[1] == 3:
            return pts_xy
        if len(pts_xy) == 0:
            return np.zeros((0, 3))
        if route is None or len(route.depth_m) == 0:
            z = np.full(len(pts_xy), -(pose.depth_m if pose is not None else 0.0))
        else:
            _, j = route.reference.tree.query(pts_xy)
            z = -route.depth_m[np.asarray(j)]
        return np.hstack([pts_xy, z[:, None]])


__all__ = ['warm_kernels3d', 'anticipate_depth', 'update_voxel_costmap', 'Nav3DConfig', 'VoxelPlanner',
           'DepthClearance', 'DepthProfileField', 'voxel_costmap', 'occupied_from_centres', 'resample_polyline']


def warm_kernels3d() -> None:
    """Compile (or load from numba's cache) the 3-D kernels on a tiny grid, so no node stalls on
    compilation mid-run.
    """
    from uv_planning.mapping import MapperConfig
    from uv_planning.voxel import LogOddsVoxelMap
    spec = VoxelSpec.from_bounds(0.0, 0.0, 2.0, 2.0, 2.0, 0.5)
    vm = LogOddsVoxelMap(spec, MapperConfig(passing_distance_m=0.5, soft_cost_distance_m=0.0))
    vm.insert_cloud(np.array([[1.6, 1.6, -1.6]]), np.array([0.2, 0.2, -0.2]), 10.0)
    cost, _ = voxel_costmap(spec, vm.occupied, 0.5, 0.5, 1.0)
    squared_distance_in_box(vm.occupied, (0, 1, 0, 1, 0, 1), 2.0)      # the windowed distance update
    traverse_voxels(spec, np.full(3, 0.1), np.full(3, 1.9) * (1, 1, -1))
    A3.heuristic_cost3d(1, 1, 1, 0, 1.0)
    cfg = A3.AStar3DConfig(min_depth_m=0.0)
    for h in ('octile', 'paper'):
        res = A3.plan_on_costmap3d(np.zeros(spec.shape, np.int8), (0, 0, 0), (3, 3, 3), spec,
                                   A3.AStar3DConfig(heuristic=h, min_depth_m=0.0))
    none = np.zeros(spec.shape, bool)
    A3.plan_on_costmap3d(np.zeros(spec.shape, np.int8), (0, 0, 0), (3, 3, 3), spec, cfg, none)
    mult = A3.step_multipliers3d(cost, spec, cfg)
    A3.block_where(mult, none)
    A3.shortcut3d(mult, res.cells)
    band_voxels(spec, TrackSet.of(0.0, [Track(0, 0.0, (1.0, 1.0, -1.0), (0.1, 0.0, 0.0), 0.2)]), 1.0, 0.5)
    DepthProfileField(spec, np.ones(spec.shape, np.float32), 0.1, 0.1).at(np.ones(2), np.ones(2), np.ones(2))
