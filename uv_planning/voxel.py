"""The map in three dimensions: a log-odds voxel map from the sonar, 3-D virtual obstacles (no rclpy).

Indexing (:class:`VoxelSpec`): arrays are ``(nz, ny, nx)`` = ``(layer, row, col)``.  Row and column
are the 2-D grid's (:mod:`uv_planning.grid`): row ``r`` spans y in ``[origin_y + r·res, …)``,
column ``c`` spans x likewise, so ``array[k]`` is a ``(height, width)`` grid exactly like the 2-D
map's.  **The layer axis k is depth, not z**: layer ``k`` spans depths
``[depth_min + k·res, depth_min + (k+1)·res)`` (positive down), i.e. ``z = −depth`` from
``−depth_min − k·res`` down to ``−depth_min − (k+1)·res``.  Layer 0 is the shallowest (at the
surface when ``depth_min = 0``).  World coordinates in and out are ``map`` (ENU, z up).

:class:`LogOddsVoxelMap` keeps, like the 2-D :class:`uv_planning.mapping.OccupancyMapper` and with
the same :class:`~uv_planning.mapping.MapperConfig` (same steps and thresholds):

* log-odds occupancy from each sonar ping (``/sonar/points``, already in ``map``): the voxel of a
  return gets a hit, every voxel the ray from the sensor to it passes a miss (3-D DDA,
  Amanatides–Woo, compiled).  Within one ping each voxel is updated once, and a hit wins over a miss
  (as octomap's ``insertPointCloud`` does), so the beams of one ping do not erase each other's
  returns.  Returns farther than the maximum range clear up to it and mark nothing.
* **Beams without a return**: the cloud has one point per beam that returned and none for the
  others, so it cannot say where a silent beam went: those voxels are *not* cleared and stay what
  they were (unknown counts as free for the planner anyway, as in 2-D).  When the caller knows the
  directions of the silent beams (the sonar's beam pattern minus the returned ones), it may pass
  them as ``free_directions``: they clear up to the maximum range, like a 2-D ``+inf`` beam.
* **Clearing and decay** as in 2-D (:mod:`uv_planning.mapping`, "Clearing and decay"): per-voxel
  evidence (none, transient, static), the transient voxels decaying with
  ``decay_time_constant_s`` between pings, static ones kept until rays clear them; returns flagged
  moving add ``log_odds_hit_moving`` and stay transient.  Since silent beams clear nothing (above),
  a voxel a moving obstacle left with open water behind it is not cleared by rays: it decays if
  transient, and stays if it had been confirmed static (the obstacle stood there, unflagged, for
  ``static_confirm_s``) until a ray passes it.
* the distance [m] from every voxel centre to the nearest occupied voxel centre, capped at
  ``passing_distance_m + soft_cost_distance_m``: an exact Euclidean distance transform (separable,
  compiled, truncated at the cap), recomputed only in the window a ping changed, grown by the cap
  as in 2-D.  The sensed seabed is occupied voxels like any other; the passing-distance band around
  it also closes holes between sparse seabed returns narrower than twice the passing distance.
* visited-cell marks in **2-D columns** (the 2-D :class:`~uv_planning.mapping.VisitCounter` on the
  horizontal grid): a trap is a trap in plan view, the vehicle's depth changes slowly and its depth
  controller holds a setpoint, so counting entries per voxel would let a small depth change reset the
  count of the same horizontal loop, and a voxel counter would miscount the depth wobble.  A marked
  column is marked (98) at every depth.

**Rolling window** (issue 26): with a :class:`VoxelWindow` the map is a window of the bounds' grid
around the vehicle × the whole water column, moved by whole coarse cells (:meth:`LogOddsVoxelMap.follow`):
every per-voxel array follows the shift, what enters is unknown, the entering strips' distances are
recomputed; it holds what a fixed map over the bounds would on the voxels that stayed inside.

:meth:`LogOddsVoxelMap.costmap` gives the 3-D costmap with the 2-D codes (100 sensed, 99 virtual,
98 visited, 1–97 soft, 0 free, −1 unknown); :meth:`LogOddsVoxelMap.costmap_at_depth` and
:meth:`LogOddsVoxelMap.occupancy_at_depth` slice it for the 2-D ``/costmap`` and ``/map``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from uv_common.config import setting
from uv_common.frames import Mount, Pose
from uv_planning.grid import FREE, LETHAL, UNKNOWN, GridSpec, layer_costmap
from uv_planning.mapping import (
    EVIDENCE_NONE,
    EVIDENCE_STATIC,
    FADED_LOG_ODDS,
    LogOddsCells,
    MapLayers,
    MapperConfig,
    _union_box,
    moving_mask,
)
from uv_planning.tiles import window_corner

_INF32 = np.float32(np.inf)


@dataclass(frozen=True)
class VoxelGridConfig:
    """The map's geometry, one home for the mapper's and the 3-D planner's parameters: the scene
    bounds [m] in ``map`` and the cell size [m] (the 2-D grid's too), and the depths [0,
    ``depth_max_m``] the voxels span.
    """

    resolution_m: float = setting(0.1, 'cell size [m]', 0.01, 10.0, read_only=True)
    x_min: float = setting(-2.5, 'scene bounds, west edge [m] in map', -1e5, 1e5, read_only=True)
    y_min: float = setting(-2.5, 'scene bounds, south edge [m] in map', -1e5, 1e5, read_only=True)
    x_max: float = setting(22.5, 'scene bounds, east edge [m] in map', -1e5, 1e5, read_only=True)
    y_max: float = setting(22.5, 'scene bounds, north edge [m] in map', -1e5, 1e5, read_only=True)
    depth_max_m: float = setting(20.0, '3-D: the voxel map spans depths [0, this] [m]', 0.1, 11000.0,
                                 read_only=True)
    window_size_m: float = setting(60.0, 'the map the planner works on is a window of this side centred '
                                   'on the vehicle when the bounds are larger, moved by whole coarse '
                                   'cells; 0: the whole bounds [m]', 0.0, 1e4, read_only=True)
    coarse_resolution_m: float = setting(1.0, 'cell of the coarse layer kept over the whole mission '
                                         '(sparse tiles), and the step the window moves by; a whole '
                                         'number of cells [m]', 0.05, 100.0, read_only=True)

    def grid(self) -> GridSpec:
        """The horizontal grid over the bounds."""
        return GridSpec.from_bounds(self.x_min, self.y_min, self.x_max, self.y_max, self.resolution_m)

    def voxels(self) -> VoxelSpec:
        """The voxel grid over the bounds and depths [0, ``depth_max_m``]."""
        return VoxelSpec.from_bounds(self.x_min, self.y_min, self.x_max, self.y_max, self.depth_max_m,
                                     self.resolution_m)

    def window(self) -> VoxelWindow | None:
        """The rolling window over the voxel grid when the bounds are larger than ``window_size_m``
        horizontally, else None (the map is the whole grid, as for small scenes).
        """
        return VoxelWindow.of(self.voxels(), self.window_size_m, self.coarse_resolution_m)


@dataclass(frozen=True)
class VoxelWindow:
    """A window of ``ny`` × ``nx`` voxels × the whole water column of the ``world`` grid, its corner
    on the world's lattice at multiples of ``step`` voxels (one coarse cell), moved with the vehicle
    (:func:`uv_planning.tiles.window_corner`; corner indices are (row, col) of the world's grid).
    """

    world: VoxelSpec
    ny: int
    nx: int
    step: int

    @classmethod
    def of(cls, world: VoxelSpec, size_m: float, coarse_m: float) -> VoxelWindow | None:
        """The window of side ``size_m`` [m] (rounded up to whole steps of ``coarse_m`` [m]) over
        ``world``, or None when ``size_m`` is 0 or the world fits in it.
        """
        step = max(int(round(coarse_m / world.resolution)), 1)
        n = int(math.ceil(size_m / world.resolution / step - 1e-9)) * step
        if size_m <= 0.0 or (world.nx <= n and world.ny <= n):
            return None
        return cls(world, min(n, world.ny), min(n, world.nx), step)

    @property
    def coarse_m(self) -> float:
        """The coarse cell [m] (the step)."""
        return self.step * self.world.resolution

    def corner(self, x_m: float, y_m: float, current: tuple[int, int] | None = None) -> tuple[int, int]:
        """The (row, col) corner of the window centred on (x, y) [m] (kept while within a step of it)."""
        w = self.world
        centre = (int(math.floor((y_m - w.origin_y) / w.resolution)),
                  int(math.floor((x_m - w.origin_x) / w.resolution)))
        r, c = window_corner(centre, (self.ny, self.nx), self.step, current, (0, 0), (w.ny, w.nx))
        return int(r), int(c)

    def spec(self, corner: tuple[int, int]) -> VoxelSpec:
        """The window's voxel grid with its corner at (row, col) of the world's."""
        w = self.world
        return VoxelSpec(w.origin_x + corner[1] * w.resolution, w.origin_y + corner[0] * w.resolution,
                         w.depth_min, w.resolution, self.nx, self.ny, w.nz)


@dataclass(frozen=True)
class Cloud:
    """A validated sonar ping (``sensor_msgs/PointCloud2`` as an array): the returns (N, 3) [m] in
    its frame; returns farther than ``range_max_m`` [m] clear up to it and mark nothing; stamp
    (sec, nanosec); ``dropped_points`` non-finite points of the message were left out.
    """

    frame_id: str
    stamp: tuple[int, int]
    points: np.ndarray
    range_max_m: float
    dropped_points: int = 0

    @property
    def beam_count(self) -> int:
        """Points of the ping (the length of per-point flags)."""
        return len(self.points)


@dataclass(frozen=True)
class VoxelSpec:
    """Geometry of a voxel grid: corner [m] of voxel (0, 0, 0), resolution [m/voxel], size [voxels].

    ``origin_x``/``origin_y`` are the south-west corner in ``map``; ``depth_min`` [m, positive
    down] is the top of layer 0.  Layer ``k`` is depth (see the module docstring).
    """

    origin_x: float
    origin_y: float
    depth_min: float
    resolution: float
    nx: int
    ny: int
    nz: int

    @classmethod
    def from_bounds(cls, x_min: float, y_min: float, x_max: float, y_max: float, depth_max: float,
                    resolution: float, depth_min: float = 0.0) -> VoxelSpec:
        """The smallest grid of ``resolution`` [m] covering the box; depths [m] positive down."""
        if resolution <= 0.0 or x_max <= x_min or y_max <= y_min or depth_max <= depth_min:
            raise ValueError('bounds must be non-empty and resolution > 0')

        def n(lo: float, hi: float) -> int:
            return int(math.ceil((hi - lo) / resolution - 1e-9))
        return cls(x_min, y_min, depth_min, resolution, n(x_min, x_max), n(y_min, y_max),
                   n(depth_min, depth_max))

    @property
    def shape(self) -> tuple[int, int, int]:
        """(nz, ny, nx) [voxels]."""
        return self.nz, self.ny, self.nx

    @property
    def grid(self) -> GridSpec:
        """The horizontal 2-D grid of every layer (same rows and columns)."""
        return GridSpec(self.origin_x, self.origin_y, self.resolution, self.nx, self.ny)

    @property
    def depth_max(self) -> float:
        """Depth [m] of the bottom of the last layer."""
        return self.depth_min + self.nz * self.resolution

    def world_to_voxel(self, x: np.ndarray | float, y: np.ndarray | float, z: np.ndarray | float
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(k, row, col) integer indices of ``map`` points [m] (z up); may lie outside the grid."""
        res = self.resolution
        col = np.floor((np.asarray(x, float) - self.origin_x) / res).astype(np.int64)
        row = np.floor((np.asarray(y, float) - self.origin_y) / res).astype(np.int64)
        k = np.floor((-np.asarray(z, float) - self.depth_min) / res).astype(np.int64)
        return k, row, col

    def voxel_to_world(self, k: np.ndarray | int, row: np.ndarray | int, col: np.ndarray | int
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``map`` coordinates (x, y, z = −depth) [m] of voxel centres."""
        res = self.resolution
        x = self.origin_x + (np.asarray(col, float) + 0.5) * res
        y = self.origin_y + (np.asarray(row, float) + 0.5) * res
        z = -(self.depth_min + (np.asarray(k, float) + 0.5) * res)
        return x, y, z

    def layer_depth(self, k: np.ndarray | int) -> np.ndarray:
        """Depth [m, positive down] of the centre of layer ``k``."""
        return self.depth_min + (np.asarray(k, float) + 0.5) * self.resolution

    def layer_of_depth(self, depth_m: float) -> int:
        """The layer holding ``depth_m`` [m], clamped to the grid."""
        k = int(math.floor((depth_m - self.depth_min) / self.resolution))
        return min(max(k, 0), self.nz - 1)

    def in_bounds(self, k: np.ndarray | int, row: np.ndarray | int, col: np.ndarray | int) -> np.ndarray:
        """True for voxels inside the grid."""
        k, row, col = np.asarray(k), np.asarray(row), np.asarray(col)
        return ((k >= 0) & (k < self.nz) & (row >= 0) & (row < self.ny) & (col >= 0) & (col < self.nx))

    def to_index_coords(self, points_xyz: np.ndarray) -> np.ndarray:
        """Continuous (k, row, col) coordinates (N, 3) of ``map`` points (N, 3) [m]; voxel i spans [i, i+1)."""
        p = np.asarray(points_xyz, float).reshape(-1, 3)
        res = self.resolution
        return np.stack([(-p[:, 2] - self.depth_min) / res, (p[:, 1] - self.origin_y) / res,
                         (p[:, 0] - self.origin_x) / res], axis=1)


def points_to_map(points_body: np.ndarray, position_m: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Points (N, 3) [m] of a body frame into ``map``: ``R·p + t`` (R (3, 3) body→map, t (3,))."""
    p = np.asarray(points_body, float).reshape(-1, 3)
    return p @ np.asarray(rotation, float).T + np.asarray(position_m, float)


# --------------------------------------------------------------------------------------------
# Ray traversal (compiled)
# --------------------------------------------------------------------------------------------

@njit(cache=True)
def _dda(p0: np.ndarray, p1: np.ndarray, nz: int, ny: int, nx: int, buf: np.ndarray) -> int:
    """Voxels (flat indices into ``buf``, in order) the segment p0→p1 passes inside the grid.

    Coordinates are continuous (k, row, col) index coordinates.  The segment is first clipped to
    the grid box; then Amanatides–Woo steps, one axis at a time, the one whose next voxel border
    comes first, never past the voxel of the clipped end on any axis (so it always ends there).
    Returns the count (0 when the segment misses the grid).
    """
    n = (nz, ny, nx)
    t0, t1 = 0.0, 1.0
    for a in range(3):
        d = p1[a] - p0[a]
        if d == 0.0:
            if p0[a] < 0.0 or p0[a] >= n[a]:
                return 0
        else:
            ta = (0.0 - p0[a]) / d
            tb = (n[a] - p0[a]) / d
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
    if t0 > t1:
        return 0
    # Per axis (scalars, no allocation: this runs once per beam): voxel, end voxel, step, next
    # border crossing and crossing interval, in units of the segment's parameter t.
    i0, e0, s0, m0, d0 = _axis_start(p0[0], p1[0], t0, t1, nz)
    i1, e1, s1, m1, d1 = _axis_start(p0[1], p1[1], t0, t1, ny)
    i2, e2, s2, m2, d2 = _axis_start(p0[2], p1[2], t0, t1, nx)
    steps = abs(e0 - i0) + abs(e1 - i1) + abs(e2 - i2)
    buf[0] = (i0 * ny + i1) * nx + i2
    for s in range(steps):
        # the axis whose border comes first, among those not yet at the end voxel
        if i0 != e0 and (i1 == e1 or m0 <= m1) and (i2 == e2 or m0 <= m2):
            i0 += s0
            m0 += d0
        elif i1 != e1 and (i2 == e2 or m1 <= m2):
            i1 += s1
            m1 += d1
        else:
            i2 += s2
            m2 += d2
        buf[s + 1] = (i0 * ny + i1) * nx + i2
    return steps + 1


@njit(cache=True)
def _axis_start(a0: float, a1: float, t0: float, t1: float, n: int):
    """One axis of :func:`_dda`: (voxel at t0, voxel at t1, step, t of the next border, t per voxel)."""
    d = a1 - a0
    i = min(max(int(math.floor(a0 + t0 * d)), 0), n - 1)
    e = min(max(int(math.floor(a0 + t1 * d)), 0), n - 1)
    if d > 0.0:
        return i, e, 1, (i + 1 - a0) / d, 1.0 / d
    if d < 0.0:
        return i, e, -1, (i - a0) / d, -1.0 / d
    return i, e, 0, np.inf, np.inf


@njit(cache=True)
def _inside(p: np.ndarray, nz: int, ny: int, nx: int) -> bool:
    return 0.0 <= p[0] < nz and 0.0 <= p[1] < ny and 0.0 <= p[2] < nx


@njit(cache=True)
def _update_voxel(log_odds: np.ndarray, occupied: np.ndarray, v: int, step: float, lo_min: float,
                  lo_max: float, threshold: float, ny: int, nx: int, bbox: np.ndarray) -> int:
    """Add ``step`` to voxel ``v``'s log-odds (clipped); 1 when it changed occupied/not (box grown)."""
    lo = min(max(log_odds[v] + step, lo_min), lo_max)
    log_odds[v] = lo
    occ = lo > threshold
    if occ == occupied[v]:
        return 0
    occupied[v] = occ
    k = v // (ny * nx)
    r = (v // nx) % ny
    c = v % nx
    bbox[0], bbox[1] = min(bbox[0], k), max(bbox[1], k + 1)
    bbox[2], bbox[3] = min(bbox[2], r), max(bbox[3], r + 1)
    bbox[4], bbox[5] = min(bbox[4], c), max(bbox[5], c + 1)
    return 1


@njit(cache=True)
def _insert_rays(log_odds: np.ndarray, occupied: np.ndarray, stamp: np.ndarray, generation: int,
                 nz: int, ny: int, nx: int, origin: np.ndarray, ends: np.ndarray, hit: np.ndarray,
                 lo_hit: np.ndarray, lo_miss: float, lo_min: float, lo_max: float, threshold: float,
                 evidence: np.ndarray, faded: float):
    """One ping: hits at the ends of ``hit`` rays (ray i adds ``lo_hit[i]``), misses along every
    ray, each voxel once.

    ``log_odds``/``occupied``/``stamp``/``evidence`` are flat; ``stamp == generation + 1`` marks a
    hit voxel of this ping, ``generation`` a miss.  The hits go first (the first ray's step wins),
    so a voxel holding a return is never also a miss.  A static voxel missed down to ``faded`` or
    below holds no evidence any more.  Returns ``(changed, bbox)``: how many voxels changed
    occupied/not and the (k0, k1, r0, r1, c0, c1) half-open box holding them.
    """
    g_hit = generation + 1
    bbox = np.array([nz, 0, ny, 0, nx, 0])
    changed = 0
    for i in range(ends.shape[0]):
        if hit[i] and _inside(ends[i], nz, ny, nx):
            v = (int(ends[i, 0]) * ny + int(ends[i, 1])) * nx + int(ends[i, 2])
            if stamp[v] != g_hit:
                stamp[v] = g_hit
                changed += _update_voxel(log_odds, occupied, v, lo_hit[i], lo_min, lo_max, threshold,
                                         ny, nx, bbox)
    buf = np.empty(nz + ny + nx + 4, np.int64)
    for i in range(ends.shape[0]):
        m = _dda(origin, ends[i], nz, ny, nx, buf)
        if m > 0 and hit[i] and _inside(ends[i], nz, ny, nx):
            m -= 1                                      # the return's own voxel is a hit
        for j in range(m):
            v = buf[j]
            if stamp[v] != g_hit and stamp[v] != generation:
                stamp[v] = generation
                changed += _update_voxel(log_odds, occupied, v, lo_miss, lo_min, lo_max, threshold,
                                         ny, nx, bbox)
                if evidence[v] == EVIDENCE_STATIC and log_odds[v] <= faded:
                    evidence[v] = EVIDENCE_NONE
    return changed, bbox


def traverse_voxels(spec: VoxelSpec, p0_xyz: np.ndarray, p1_xyz: np.ndarray) -> np.ndarray:
    """(k, row, col) (M, 3) of the voxels the segment p0→p1 (``map`` [m]) passes, in order."""
    p = spec.to_index_coords(np.stack([np.asarray(p0_xyz, float), np.asarray(p1_xyz, float)]))
    buf = np.empty(spec.nz + spec.ny + spec.nx + 4, np.int64)
    m = _dda(p[0], p[1], spec.nz, spec.ny, spec.nx, buf)
    flat = buf[:m]
    return np.stack(np.unravel_index(flat, spec.shape), axis=1)


# --------------------------------------------------------------------------------------------
# Truncated exact Euclidean distance transform (compiled)
# --------------------------------------------------------------------------------------------

_FASTMATH = {'nsz', 'arcp', 'contract', 'afn', 'reassoc'}     # no 'ninf': inf means "beyond the cap"


@njit(cache=True, fastmath=_FASTMATH)
def _min_plus(dst: np.ndarray, src: np.ndarray, w: np.float32) -> None:
    """Set ``dst`` to min(dst, src + w), element-wise over contiguous rows (vectorised by the compiler)."""
    for i in range(dst.shape[0]):
        x = src[i] + w
        if x < dst[i]:
            dst[i] = x


@njit(cache=True, fastmath=_FASTMATH)
def squared_distance_voxels(occ: np.ndarray, cap_voxels: float) -> np.ndarray:
    """Squared distance [voxels²] from each voxel centre of ``occ`` (nz, ny, nx) to the nearest True
    one; exact up to ``cap_voxels``², ``inf`` beyond (and everywhere when nothing is occupied).

    Separable: d² = min over layers dk of (min over rows dr of (column distance² + dr²) + dk²).
    A true distance ≤ cap only involves intermediate terms ≤ cap, so each pass may drop what lies
    beyond the cap (|dr|, |dk| ≤ cap), which keeps every pass a short min-plus over whole rows.
    """
    nz, ny, nx = occ.shape
    cap = np.float32(cap_voxels * cap_voxels)
    reach = int(math.floor(cap_voxels))
    inf = np.float32(np.inf)
    flat = occ.reshape(nz, ny * nx)
    a = np.empty((nz, ny * nx), np.float32)
    row_finite = np.zeros((nz, ny), np.bool_)
    for k in range(nz):                                 # pass 1: along each row of columns
        for r in range(ny):
            o = r * nx
            last = -(1 << 30)
            for c in range(nx):
                if flat[k, o + c]:
                    last = c
                a[k, o + c] = c - last
            last = 1 << 30
            for c in range(nx - 1, -1, -1):
                if flat[k, o + c]:
                    last = c
                dc = min(a[k, o + c], last - c)
                if dc <= reach:
                    a[k, o + c] = dc * dc
                    row_finite[k, r] = True
                else:
                    a[k, o + c] = inf
    b = a.copy()
    layer_finite = np.zeros(nz, np.bool_)
    for k in range(nz):                                 # pass 2: rows within reach
        for r in range(ny):
            dst = b[k, r * nx:(r + 1) * nx]
            for dr in range(-reach, reach + 1):
                q = r + dr
                if dr != 0 and 0 <= q < ny and row_finite[k, q]:
                    _min_plus(dst, a[k, q * nx:(q + 1) * nx], np.float32(dr * dr))
            layer_finite[k] |= row_finite[k, r] or dst.min() < inf
    a[:] = b
    for k in range(nz):                                 # pass 3: layers within reach
        for dk in range(-reach, reach + 1):
            q = k + dk
            if dk != 0 and 0 <= q < nz and layer_finite[q]:
                _min_plus(a[k], b[q], np.float32(dk * dk))
        row = a[k]
        for i in range(ny * nx):
            if row[i] > cap:
                row[i] = inf
    return a.reshape(nz, ny, nx)


# --------------------------------------------------------------------------------------------
# The voxel map
# --------------------------------------------------------------------------------------------

class LogOddsVoxelMap(LogOddsCells):
    """Log-odds voxel map with a windowed 3-D distance field and visit counts (module docstring)."""

    def __init__(self, spec: VoxelSpec, config: MapperConfig, window: VoxelWindow | None = None) -> None:
        """The map over ``spec`` (the whole grid), or, with ``window``, a rolling window of it around
        the vehicle (:meth:`follow`; ``spec`` is then ignored: the window's grid starts at the world's corner).
        """
        self.window = window
        self.corner = (0, 0)                    # the window's (row, col) in the world's grid
        if window is not None:
            spec = window.spec(self.corner)
        super().__init__(spec.shape, spec.grid, config, world=None if window is None else window.world.grid)
        self.spec = spec
        if window is not None:
            # 2 bytes where 4 are not needed in a window of up to 16 M voxels: the distance is
            # capped at a few metres (float16: better than 2 mm there).
            self.distance_m = self.distance_m.astype(np.float16)
        # uint16: a voxel is updated once per ping when its stamp is not this ping's; reset on wrap.
        self._stamp = np.zeros(spec.nz * spec.ny * spec.nx, np.uint16)
        self._generation = 0
        self.shifts = 0                         # times the window moved

    # ---- the rolling window ------------------------------------------------------------------

    def follow(self, x_m: float, y_m: float) -> bool:
        """Move the window (if any) to stay centred on the vehicle at (x, y) [m], by whole steps:
        every array follows the shift (:func:`uv_planning.tiles.shift_window`), the entering strips
        are unknown, their distance field recomputed.  True when it moved.
        """
        win = self.window
        if win is None:
            return False
        corner = win.corner(x_m, y_m, self.corner)
        dr, dc = corner[0] - self.corner[0], corner[1] - self.corner[1]
        if dr == 0 and dc == 0:
            return False
        shape = self.spec.shape
        self.corner = corner
        self.spec = win.spec(corner)
        self.shift_cells((0, dr, dc))          # log-odds, occupancy, distance, evidence, transients
        self.visits.follow(corner, (shape[1], shape[2]))      # counts live on the bounds' cells
        self.shifts += 1
        nz, ny, nx = shape
        strips = []
        if dc:
            strips.append((0, nz, 0, ny, nx - dc, nx) if dc > 0 else (0, nz, 0, ny, 0, -dc))
        if dr:
            strips.append((0, nz, ny - dr, ny, 0, nx) if dr > 0 else (0, nz, 0, -dr, 0, nx))
        n = int(math.ceil(self.max_distance_m / self.spec.resolution)) + 1
        for k0, k1, r0, r1, c0, c1 in strips:
            near = self.occupied[:, max(r0 - n, 0):r1 + n, max(c0 - n, 0):c1 + n]
            if near.any():                      # else the strip is free and far from anything: the cap
                self._update_distance(k0, k1, r0, r1, c0, c1)
        return True

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the map's arrays (log-odds, occupancy, distance, evidence, stamps, visit
        counts, the transient list).
        """
        return int(self.log_odds.nbytes + self.occupied.nbytes + self.distance_m.nbytes + self.evidence.nbytes
                   + self._stamp.nbytes + self.visits.counts.nbytes + self.transient.nbytes
                   + self.first_hit_s.nbytes)

    # ---- ping integration ------------------------------------------------------------------

    def insert_cloud(self, points_xyz: np.ndarray, origin_xyz: np.ndarray, max_range_m: float,
                     free_directions: np.ndarray | None = None, t_s: float | None = None,
                     moving: np.ndarray | None = None) -> bool:
        """Integrate one sonar ping: returns (N, 3) [m] in ``map``, sensor origin (3,) [m] in ``map``.

        Non-finite points are ignored; points farther than ``max_range_m`` clear up to it and mark
        nothing.  ``free_directions`` (M, 3), optional: directions in ``map`` of beams known to have
        had no return; they clear up to ``max_range_m``.  ``t_s`` [s]: the ping's stamp, to which
        the transient voxels decay first (None: no time passes); ``moving`` (N,) bool (None: all
        False): the returns the tracker flags as moving (module docstring).  Returns True when the
        occupancy (occupied/not) of some voxel changed; the distance field is then updated.
        """
        spec, cfg = self.spec, self.config
        self._advance(t_s)
        origin = np.asarray(origin_xyz, float).reshape(3)
        pts = np.asarray(points_xyz, float).reshape(-1, 3)
        finite = np.all(np.isfinite(pts), axis=1)
        flagged = (np.zeros(len(pts), bool) if moving is None else moving_mask(moving, len(pts)))[finite]
        pts = pts[finite]
        order = np.argsort(flagged, kind='stable')           # unflagged returns first: their hit wins
        pts, flagged = pts[order], flagged[order]
        delta = pts - origin
        length = np.linalg.norm(delta, axis=1)
        hit = length <= max_range_m
        far = ~hit
        if far.any():
            delta[far] *= (max_range_m / length[far])[:, None]
        ends = [origin + delta]
        steps = np.where(flagged, cfg.log_odds_hit_moving, cfg.log_odds_hit)
        if free_directions is not None:
            dirs = np.asarray(free_directions, float).reshape(-1, 3)
            norm = np.linalg.norm(dirs, axis=1)
            ok = np.isfinite(norm) & (norm > 0)
            ends.append(origin + dirs[ok] * (max_range_m / norm[ok])[:, None])
            hit = np.concatenate([hit, np.zeros(int(ok.sum()), bool)])
            steps = np.concatenate([steps, np.zeros(int(ok.sum()))])
        end_xyz = np.concatenate(ends) if len(ends) > 1 else ends[0]
        if len(end_xyz) == 0:
            return self._settle(None)
        if self._generation >= np.iinfo(self._stamp.dtype).max - 4:
            self._stamp[:] = 0
            self._generation = 0
        self._generation += 2
        end_idx = spec.to_index_coords(end_xyz)
        changed, bbox = _insert_rays(
            self.log_odds.ravel(), self.occupied.ravel(), self._stamp, self._generation,
            spec.nz, spec.ny, spec.nx, spec.to_index_coords(origin)[0], end_idx,
            hit, steps.astype(float), cfg.log_odds_miss, cfg.log_odds_min, cfg.log_odds_max,
            cfg.occupied_threshold, self.evidence.ravel(), FADED_LOG_ODDS)
        # This ping's hit voxels: evidence (unflagged first; a voxel both is an unflagged hit).
        n = len(pts)
        ijk = np.floor(end_idx[:n]).astype(np.int64)
        inside = hit[:n] & np.all((ijk >= 0) & (ijk < np.array(spec.shape)), axis=1)
        flat = (ijk[:, 0] * spec.ny + ijk[:, 1]) * spec.nx + ijk[:, 2]
        cells = np.unique(flat[inside & ~flagged])
        self._take_hits(cells, True)
        if cfg.log_odds_hit_moving > 0.0:
            self._take_hits(np.setdiff1d(flat[inside & flagged], cells), False)
        return self._settle(None if changed == 0 else tuple(int(b) for b in bbox))

    def _settle(self, box: tuple[int, ...] | None) -> bool:
        """Bring the distance field up to date after the voxels in ``box`` (None: none) changed
        occupancy, with the decay's changes (:meth:`_flush`); True when any voxel changed.  The two
        boxes are updated apart when that recomputes less than their union (decayed voxels may lie
        far from the ping's).
        """
        boxes = [] if box is None else [box]
        decayed = self._flush(box is not None)
        if len(decayed):
            k, r, c = np.unravel_index(decayed, self.spec.shape)
            boxes.append((int(k.min()), int(k.max()) + 1, int(r.min()), int(r.max()) + 1,
                          int(c.min()), int(c.max()) + 1))
        if not boxes:
            return False
        if len(boxes) == 2:
            union = _union_box(boxes[0], boxes[1])
            if self._window_voxels(union) <= self._window_voxels(boxes[0]) + self._window_voxels(boxes[1]):
                boxes = [union]
        for b in boxes:
            self._update_distance(*b)
        return True

    def _window_voxels(self, box: tuple[int, ...]) -> int:
        """Voxels :meth:`_update_distance` computes on for ``box`` (grown by twice the cap)."""
        n = 2 * (int(math.ceil(self.max_distance_m / self.spec.resolution)) + 1)
        size = 1
        for (lo, hi), extent in zip(((box[0], box[1]), (box[2], box[3]), (box[4], box[5])), self.spec.shape):
            size *= min(hi + n, extent) - max(lo - n, 0)
        return size

    def _update_distance(self, k0: int, k1: int, r0: int, r1: int, c0: int, c1: int) -> None:
        """Recompute the distance field where voxels in the half-open box changed.

        Distances below the cap depend only on occupied voxels closer than the cap, so the field is
        exact in the box grown by the cap when computed on the box grown by twice the cap (as 2-D);
        each pass of the transform only where the next one reads it (:mod:`uv_planning.voxel_edt`).
        """
        from uv_planning.voxel_edt import squared_distance_in_box  # it builds on this module's kernels

        res = self.spec.resolution
        out, sub = squared_distance_in_box(self.occupied, (k0, k1, r0, r1, c0, c1), self.max_distance_m / res)
        d = np.sqrt(sub) * np.float32(res)
        np.minimum(d, np.float32(self.max_distance_m), out=d)
        self.distance_m[out] = d

    # ---- visits ------------------------------------------------------------------------------

    def update_pose(self, x_m: float, y_m: float) -> bool:
        """Feed the vehicle's horizontal position [m] (the window follows it); True when a column's
        visit count changed.
        """
        self.follow(x_m, y_m)
        return self.visits.update(x_m, y_m)

    # ---- outputs -----------------------------------------------------------------------------

    def _layers(self, k: int | None) -> slice | int:
        return slice(None) if k is None else k

    def occupancy(self, k: int | None = None) -> np.ndarray:
        """``/map`` values (int8): −1 unknown, 0 free, 100 occupied; (nz, ny, nx), or layer ``k``."""
        s = self._layers(k)
        out = np.full(self.log_odds[s].shape, UNKNOWN, np.int8)
        out[self.log_odds[s] < self.config.free_threshold] = FREE
        out[self.occupied[s]] = LETHAL
        return out

    def costmap(self, k: int | None = None) -> np.ndarray:
        """``/costmap`` values (int8) as in 2-D: (nz, ny, nx), or the (ny, nx) layer ``k``
        (:func:`~uv_planning.grid.layer_costmap`).
        """
        cfg = self.config
        s = self._layers(k)
        return layer_costmap(self.distance_m[s], self.occupied[s], cfg.passing_distance_m, cfg.soft_cost_distance_m,
                             self.log_odds[s], cfg.free_threshold, self.visits.cell_marks(cfg.visit_mark_threshold))

    def costmap_at_depth(self, depth_m: float) -> np.ndarray:
        """The 2-D ``/costmap`` (int8, (ny, nx)) of the layer holding ``depth_m`` [m, positive down]."""
        return self.costmap(self.spec.layer_of_depth(depth_m))

    def occupancy_at_depth(self, depth_m: float) -> np.ndarray:
        """The 2-D ``/map`` (int8, (ny, nx)) of the layer holding ``depth_m`` [m, positive down]."""
        return self.occupancy(self.spec.layer_of_depth(depth_m))

    def occupied_centres(self) -> np.ndarray:
        """``map`` centres (x, y, z = −depth) [m] of the occupied voxels, (N, 3) float32, for ``/voxel_map``."""
        k, r, c = np.unravel_index(np.flatnonzero(self.occupied), self.occupied.shape)   # np.nonzero's, ~15× faster
        x, y, z = self.spec.voxel_to_world(k, r, c)
        return np.stack([x, y, z], axis=1).astype(np.float32)

    def distance_at(self, x_m: np.ndarray, y_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
        """Distance [m] (capped) to the nearest occupied voxel at ``map`` points; off the grid: 0."""
        k, r, c = self.spec.world_to_voxel(x_m, y_m, z_m)
        ok = self.spec.in_bounds(k, r, c)
        out = np.zeros(np.shape(ok), np.float32)
        out[ok] = self.distance_m[k[ok], r[ok], c[ok]]
        return out

    # ---- the mapping pipeline's map (uv_planning.mapper.SensorMap) ----------------------------

    @property
    def grid(self) -> GridSpec:
        """The horizontal grid of the ``/map`` and ``/costmap`` layers."""
        return self.spec.grid

    def configure(self, config: MapperConfig) -> None:
        """New parameters; a changed passing or soft-cost distance recomputes the capped distance field."""
        old, self.config = self.config, config
        if (config.passing_distance_m, config.soft_cost_distance_m) != (old.passing_distance_m,
                                                                        old.soft_cost_distance_m):
            self.max_distance_m = config.max_distance_m
            self._update_distance(0, self.spec.nz, 0, self.spec.ny, 0, self.spec.nx)

    @staticmethod
    def sensor_mount(mount: Mount) -> Mount:
        """A cloud is integrated through any mount."""
        return mount

    def _cloud_in_map(self, cloud: Cloud, pose: Pose, mount: Mount) -> tuple[np.ndarray, np.ndarray]:
        """The cloud's points (N, 3) and the sensor's origin (3,), in ``map`` [m]."""
        rot = pose.rotation()
        origin = pose.position + rot @ mount.translation()
        return points_to_map(cloud.points, origin, rot @ mount.rotation_matrix()), origin

    def integrate(self, cloud: Cloud, pose: Pose, mount: Mount, t_s: float | None = None,
                  moving: np.ndarray | None = None) -> bool:
        """Integrate ``cloud`` taken with the vehicle at ``pose`` through ``mount`` at its stamp
        ``t_s`` [s], ``moving`` (bool per point, None: all False) the points the tracker flags as
        moving; True when the occupancy changed (:meth:`insert_cloud`).
        """
        self.follow(pose.x, pose.y)
        world, origin = self._cloud_in_map(cloud, pose, mount)
        return self.insert_cloud(world, origin, cloud.range_max_m, t_s=t_s, moving=moving)

    def returns_xyz(self, cloud: Cloud, pose: Pose, mount: Mount) -> tuple[np.ndarray, np.ndarray]:
        """The cloud's returns that mark (finite, within ``range_max_m``): their ``map`` points
        (n, 3) [m] and their indices (n,) into ``cloud.points``.
        """
        world, origin = self._cloud_in_map(cloud, pose, mount)
        ok = np.all(np.isfinite(world), axis=1)
        ok[ok] = np.linalg.norm(world[ok] - origin, axis=1) <= cloud.range_max_m
        index = np.flatnonzero(ok)
        return world[index], index

    def _voxels_of(self, points_xyz: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """((k, rows, cols), on the map) of ``map`` points (n, 3) [m]."""
        p = np.asarray(points_xyz, float).reshape(-1, 3)
        k, r, c = self.spec.world_to_voxel(p[:, 0], p[:, 1], p[:, 2])
        return (k, r, c), np.asarray(self.spec.in_bounds(k, r, c), bool)

    def static_occupied(self, points_xyz: np.ndarray) -> np.ndarray:
        """True (n,) where a ``map`` point (n, 3) [m] lies in a voxel held as confirmed static occupied."""
        idx, ok = self._voxels_of(points_xyz)
        at = tuple(i[ok] for i in idx)
        out = np.zeros(len(ok), bool)
        out[ok] = self.occupied[at] & (self.evidence[at] == EVIDENCE_STATIC)
        return out

    def observed_free(self, points_xyz: np.ndarray) -> np.ndarray:
        """True (n,) where a ``map`` point (n, 3) [m] lies in a voxel the map holds as free (beams
        passed it: log-odds below ``free_threshold``).
        """
        idx, ok = self._voxels_of(points_xyz)
        out = np.zeros(len(ok), bool)
        out[ok] = self.log_odds[tuple(i[ok] for i in idx)] < self.config.free_threshold
        return out

    def layers(self, pose: Pose, occupancy: bool) -> MapLayers:
        """What is published: the layer at the vehicle's depth (costmap, occupancy if asked for)
        and the occupied voxel centres.
        """
        return MapLayers(self.costmap_at_depth(pose.depth_m),
                         self.occupancy_at_depth(pose.depth_m) if occupancy else None, self.occupied_centres(),
                         self.spec.grid if self.window is not None else None)
