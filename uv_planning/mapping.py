"""The paper's map (section III.B): occupancy from the radar, virtual obstacles, visited marks.

No rclpy here.  :class:`OccupancyMapper` keeps

* a log-odds occupancy grid updated from each scan: cells a beam passes are "misses", the cell at
  its return a "hit"; one noisy return neither creates nor erases an obstacle because a cell is
  occupied only above ``occupied_threshold`` and the hit/miss steps are smaller than the margins;
* the distance [m] from every cell centre to the nearest sensed (occupied) cell centre, the exact
  Euclidean distance kept incrementally (only rows a scan changed are recomputed), capped;
* a :class:`VisitCounter` that counts entries into coarse cells;
* per cell, the kind of its evidence (:class:`LogOddsCells`: none, transient, static), so that the
  map forgets what has left (moving obstacles) but keeps the static walls it cannot see now.

**Clearing and decay (the map forgets what has left).**  The rule, in 2-D and in the voxel map
(:mod:`uv_planning.voxel`) alike, all of it a function of the readings' stamps ``t_s`` (never wall
time, so a replay rebuilds the same map):

1. *Clearing*: a beam that passes a cell is a miss there, whatever the cell held.  Log-odds are
   clamped at ``log_odds_max``, so a cell hit for however long is cleared (falls to the occupied
   threshold or below) by at most ``ceil((log_odds_max − occupied_threshold) / |log_odds_miss|)``
   readings whose beams pass it (6 with the defaults): :func:`misses_to_clear`.
2. *Evidence*: a cell's first hit by a return not flagged moving starts a *transient* episode
   (stamp of that hit kept).  A later such hit at least ``static_confirm_s`` after the first makes
   the cell *static*.  A return flagged moving (``moving`` of ``integrate``, from the tracker) adds
   ``log_odds_hit_moving`` (0: it marks nothing), keeps its cell transient and never counts towards
   static; its beam clears on its way like any other, and its end cell is not a miss.
3. *Decay*: between two readings stamped t0 < t1 every transient cell with positive log-odds is
   multiplied by ``exp(−(t1 − t0) / decay_time_constant_s)`` (0 = no decay), so an unconfirmed cell
   of log-odds L0 stops being occupied ``τ · ln(L0 / occupied_threshold)`` after its last hit
   (at most ``τ · ln(log_odds_max / occupied_threshold)``, 1.07 τ with the defaults), applied to
   the occupancy with the next reading that changes it anyway, or ``DECAY_FLUSH_S`` after the last
   such application, whichever comes first (so that the distance field is recomputed for decay at
   most once a second, not at every reading; the log-odds decay at every reading).  Static cells
   never decay: a wall seen for a while stays however long the vehicle looks away (a trap's walls
   behind it), until beams clear it.
4. *End of an episode*: a transient cell whose log-odds fall to ``FADED_LOG_ODDS`` or below (decay
   or misses), or a static one cleared to that by misses, holds no evidence again; its next hit
   starts a new transient episode.

The cost per reading is bounded by the cells it touches plus the transient cells (kept as a sorted
list of flat indices, not a sweep of the grid).  A moving obstacle's cells that beams pass again
are cleared within :func:`misses_to_clear` readings; those no beam reaches any more (behind it, out
of range) decay unless they were confirmed static (an obstacle that stood still, unflagged, for
``static_confirm_s``): those stay until a beam passes them.

:meth:`OccupancyMapper.costmap` turns them into the values of ``interfaces.md``: 100 sensed obstacle,
99 virtual obstacle (closer than ``passing_distance_m``), 98 visited-too-often mark, 1–97 soft
cost decaying over ``soft_cost_distance_m`` beyond the passing distance, 0 free, −1 unknown.

Visited marks never cover the coarse cell the vehicle is in (the mapper leaves it out).  They are
never allowed to cut the vehicle off from the goal either: the mapper does not know the goal, so the
planner, which does, retries without marks when they leave no path
(:func:`uv_planning.astar.plan_on_costmap`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from uv_common.config import setting
from uv_common.frames import Mount, MountError, PlanarMount, Pose
from uv_planning.grid import (
    LETHAL,
    UNKNOWN,
    CellMarks,
    GridSpec,
    ObstacleDistance,
    RollingGrid,
    layer_costmap,
    layer_costmap_numpy,
    passing_distance_setting,
)
from uv_planning.tiles import SparseTiles, shift_window

MAX_SCAN_TILT_RAD = math.radians(1.0)   # a 2-D scan's fan may be this far out of level

# The evidence a cell holds (LogOddsCells.evidence; module docstring, "Clearing and decay").
EVIDENCE_NONE = 0
EVIDENCE_TRANSIENT = 1
EVIDENCE_STATIC = 2
FADED_LOG_ODDS = 0.05        # log-odds at or below which a cell's evidence episode is over
DECAY_FLUSH_S = 1.0          # decayed cells change occupancy at most this late [s] (module docstring)
_NO_CELLS = np.empty(0, np.int64)


@dataclass
class MapperConfig:
    """Parameters of the map (2-D and 3-D); distances in metres, log-odds dimensionless."""

    passing_distance_m: float = passing_distance_setting()
    soft_cost_distance_m: float = setting(1.0, 'soft cost decays over this distance beyond the passing '
                                          'distance [m]; 0 = off', 0.0, 100.0)
    log_odds_hit: float = setting(0.85, 'log-odds added at a return', 0.01, 10.0)
    log_odds_miss: float = setting(-0.4, 'log-odds added where a beam passes', -10.0, -0.01)
    log_odds_min: float = setting(-2.0, 'log-odds clamp, low', -100.0, 0.0)
    log_odds_max: float = setting(3.5, 'log-odds clamp, high', 0.0, 100.0)
    occupied_threshold: float = setting(1.2, 'log-odds above which a cell is occupied', 0.0, 100.0)
    free_threshold: float = setting(-0.3, 'log-odds below which a cell is free', -100.0, 0.0)
    visit_cell_size_m: float = setting(1.0, 'size of the cells whose entries are counted [m]', 0.05, 100.0,
                                       read_only=True)
    visit_mark_threshold: int = setting(3, 'entries that mark a cell (paper: "several"); 0 = off', 0, 1000)
    decay_time_constant_s: float = setting(10.0, 'occupied cells not confirmed static decay: log-odds times '
                                           'exp(-dt / this) [s]; 0 = off', 0.0, 1e5)
    static_confirm_s: float = setting(1.0, 'a cell hit by returns not flagged moving over at least this long is '
                                      'static: it never decays, only beams clear it [s]', 0.0, 3600.0)
    log_odds_hit_moving: float = setting(0.85, 'log-odds added at a return flagged moving (its cell stays '
                                         'transient and decays); 0 = such returns mark nothing', 0.0, 10.0)

    @property
    def max_distance_m(self) -> float:
        """The distance field's cap [m]: beyond it no cost."""
        return self.passing_distance_m + self.soft_cost_distance_m


@dataclass(frozen=True)
class Scan:
    """A validated planar scan (``sensor_msgs/LaserScan`` as arrays): beam i at ``angle_min_rad +
    i · angle_increment_rad`` in its frame; ranges [m] as REP-117 reads them; stamp (sec, nanosec).
    """

    frame_id: str
    stamp: tuple[int, int]
    angle_min_rad: float
    angle_increment_rad: float
    ranges_m: np.ndarray
    range_min_m: float
    range_max_m: float

    @property
    def beam_count(self) -> int:
        """Beams of the scan (the length of per-beam flags)."""
        return len(self.ranges_m)


class CellCounts(SparseTiles):
    """Entries per coarse cell ``(row, col)`` of the world's lattice, in sparse tiles: only the
    tiles the vehicle entered hold memory, however large the world, and reading the window's cells
    costs the window, however long the mission.
    """

    def __init__(self) -> None:
        super().__init__(2, 64, np.int32, 0)

    @property
    def nbytes(self) -> int:
        """Bytes held (:attr:`memory_bytes`)."""
        return self.memory_bytes

    def count(self, row: int, col: int) -> int:
        """Entries of cell (row, col)."""
        return int(self.at(np.array(row), np.array(col)))

    def add(self, row: int, col: int) -> None:
        """One more entry into cell (row, col)."""
        self.write((row, col), np.full((1, 1), self.count(row, col) + 1, np.int32))


class VisitCounter:
    """Counts entries into coarse cells of ``cell_size_m`` (not time spent in them).

    A cell counts as entered when the vehicle is at least ``hysteresis`` × size inside it, so
    wobbling on a border does not count twice.  The cells are those of ``world`` (the scene's grid,
    default ``spec``) from its lower-left corner; the counts are sparse (:class:`CellCounts`), and
    the marks are rendered into the map's grid, a window of ``world`` that :meth:`follow` moves.
    """

    def __init__(self, spec: GridSpec, cell_size_m: float, hysteresis: float = 0.15,
                 world: GridSpec | None = None) -> None:
        self.world = world if world is not None else spec
        self.size = cell_size_m
        self.hysteresis = hysteresis
        x0, y0, x1, y1 = self.world.bounds
        self.shape = (int(math.ceil((y1 - y0) / cell_size_m)), int(math.ceil((x1 - x0) / cell_size_m)))
        self.counts = CellCounts()
        self.current: tuple[int, int] | None = None
        self.follow((0, 0), spec.shape)

    def follow(self, corner: tuple[int, int], shape: tuple[int, int]) -> None:
        """The map's grid is now ``shape`` cells from world cell ``corner`` (row, col)."""
        w = self.world
        _, y0_fine = w.cell_to_world(corner[0] + np.arange(shape[0]), 0)
        x0_fine, _ = w.cell_to_world(0, corner[1] + np.arange(shape[1]))
        x0, y0, _, _ = w.bounds
        self._fine_row = np.clip(((y0_fine - y0) // self.size).astype(np.int64), 0, self.shape[0] - 1)
        self._fine_col = np.clip(((x0_fine - x0) // self.size).astype(np.int64), 0, self.shape[1] - 1)

    def update(self, x_m: float, y_m: float) -> bool:
        """Feed a vehicle position [m]; True when it counted an entry into a new cell."""
        x0, y0, _, _ = self.world.bounds
        fx, fy = (x_m - x0) / self.size, (y_m - y0) / self.size
        r, c = int(math.floor(fy)), int(math.floor(fx))
        if not (0 <= r < self.shape[0] and 0 <= c < self.shape[1]) or (r, c) == self.current:
            return False
        h = self.hysteresis
        if self.current is not None and not (h <= fx - c <= 1 - h and h <= fy - r <= 1 - h):
            return False
        self.current = (r, c)
        self.counts.add(r, c)
        return True

    def cell_marks(self, threshold: int) -> CellMarks | None:
        """The coarse cells entered ``threshold`` times, current excluded, as a lookup from the fine
        grid (the coarse cells under it only); None when marks are off (``threshold`` 0).
        """
        if threshold <= 0:
            return None
        r_lo, c_lo = int(self._fine_row[0]), int(self._fine_col[0])
        shape = (int(self._fine_row[-1]) - r_lo + 1, int(self._fine_col[-1]) - c_lo + 1)
        coarse = self.counts.read((r_lo, c_lo), shape) >= threshold
        if self.current is not None:
            r, c = self.current[0] - r_lo, self.current[1] - c_lo
            if 0 <= r < shape[0] and 0 <= c < shape[1]:
                coarse[r, c] = False
        return CellMarks(coarse, self._fine_row - r_lo, self._fine_col - c_lo)

    def marks(self, threshold: int) -> np.ndarray:
        """Fine-grid mask of cells in coarse cells entered ``threshold`` times, current excluded."""
        m = self.cell_marks(threshold)
        return np.zeros((len(self._fine_row), len(self._fine_col)), bool) if m is None else m.fine()


def moving_mask(moving: np.ndarray, n: int) -> np.ndarray:
    """``moving`` as n bools (one per beam or point), or ValueError saying why it is not."""
    m = np.asarray(moving, bool).reshape(-1)
    if len(m) != n:
        raise ValueError(f'moving has {len(m)} flags for a reading of {n} beams or points')
    return m


def misses_to_clear(config: MapperConfig) -> int:
    """The most readings whose beams pass a cell that it takes to clear it, however long it was
    hit (from the clamp ``log_odds_max`` down to ``occupied_threshold`` or below).
    """
    return max(int(math.ceil((config.log_odds_max - config.occupied_threshold) / -config.log_odds_miss
                             - 1e-9)), 0)


class LogOddsCells:
    """What the 2-D grid and the voxel map hold alike: log-odds and occupied cells of ``shape``, the
    distance field [m] capped at the passing plus soft-cost distance, the visit counts on the
    horizontal ``grid``, and each cell's evidence (``EVIDENCE_*``) with the transient cells' list
    (module docstring, "Clearing and decay").
    """

    def __init__(self, shape: tuple[int, ...], grid: GridSpec, config: MapperConfig,
                 world: GridSpec | None = None) -> None:
        self.config = config
        self.log_odds = np.zeros(shape, np.float32)
        self.occupied = np.zeros(shape, bool)
        self.max_distance_m = config.passing_distance_m + config.soft_cost_distance_m
        self.distance_m = np.full(shape, self.max_distance_m, np.float32)
        self.visits = VisitCounter(grid, config.visit_cell_size_m, world=world)
        self.evidence = np.zeros(shape, np.uint8)
        self.transient = _NO_CELLS                  # flat indices of the transient cells, sorted
        self.first_hit_s = np.empty(0)              # each one's first unflagged hit [s] (nan: none yet)
        self.clock_s: float | None = None           # stamp of the last reading [s]
        self._due = _NO_CELLS                       # cells whose occupancy the decay is to change
        self._flushed_s: float | None = None        # when the decay's changes were last applied [s]

    def static_mask(self) -> np.ndarray:
        """Cells held as confirmed static occupied (``shape``)."""
        return self.occupied & (self.evidence == EVIDENCE_STATIC)

    def shift_cells(self, shift: tuple[int, ...]) -> None:
        """Move every per-cell array by whole cells as a rolling window moves (``new[i] = old[i +
        shift]``, :func:`uv_planning.tiles.shift_window`): log-odds, occupancy, the capped distance,
        evidence, the transient cells (with their first-hit stamps) and the cells the decay is due
        to change follow; what leaves is forgotten, what enters holds nothing (unknown, free, no
        evidence, the distance cap).  The caller brings the distance field up to date (the cells
        near what entered and left).
        """
        self.log_odds = shift_window(self.log_odds, shift, 0.0)
        self.occupied = shift_window(self.occupied, shift, False)
        self.distance_m = shift_window(self.distance_m, shift, self.max_distance_m)
        self.evidence = shift_window(self.evidence, shift, EVIDENCE_NONE)
        keep, self.transient = self._shifted_cells(self.transient, shift)
        self.first_hit_s = self.first_hit_s[keep]
        _, self._due = self._shifted_cells(self._due, shift)

    def _shifted_cells(self, cells: np.ndarray, shift: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """(which of the flat ``cells`` stay in the moved window, their new flat indices); a
        translation keeps their sorted order.
        """
        shape = self.log_odds.shape
        if len(cells) == 0:
            return np.zeros(0, bool), _NO_CELLS
        idx = [i - int(d) for i, d in zip(np.unravel_index(cells, shape), shift, strict=True)]
        keep = np.logical_and.reduce([(i >= 0) & (i < n) for i, n in zip(idx, shape, strict=True)])
        return keep, np.ravel_multi_index(tuple(i[keep] for i in idx), shape).astype(np.int64)

    def _advance(self, t_s: float | None) -> None:
        """Decay the transient cells' log-odds from the last reading's stamp to ``t_s`` [s] (None:
        no time passes; time going back decays nothing), noting the cells whose occupancy is due to
        change (applied by :meth:`_flush`), then drop the episodes that ended.  Called first for
        every reading.
        """
        prev = self.clock_s
        if t_s is not None:
            self.clock_s = float(t_s)
        tau = self.config.decay_time_constant_s
        if t_s is not None and prev is not None and t_s > prev and tau > 0.0 and len(self.transient):
            lo = self.log_odds.reshape(-1)
            idx = self.transient
            v = lo[idx]
            v = np.where(v > 0.0, v * np.float32(math.exp(-(float(t_s) - prev) / tau)), v).astype(np.float32)
            lo[idx] = v
            due = idx[(v > np.float32(self.config.occupied_threshold)) != self.occupied.reshape(-1)[idx]]
            if len(due):
                self._due = np.union1d(self._due, due)
        self._prune()

    def _flush(self, now: bool) -> np.ndarray:
        """Apply the decay's occupancy changes (:meth:`_advance`) if ``now`` (the reading changed
        occupancy anyway) or ``DECAY_FLUSH_S`` after the last time; the flat cells that changed.
        """
        if len(self._due) == 0:
            return _NO_CELLS
        t = self.clock_s
        if not now and self._flushed_s is not None and t is not None and 0.0 <= t - self._flushed_s < DECAY_FLUSH_S:
            return _NO_CELLS
        cells, self._due, self._flushed_s = self._due, _NO_CELLS, t
        occ = self.occupied.reshape(-1)
        now_occ = self.log_odds.reshape(-1)[cells] > np.float32(self.config.occupied_threshold)
        changed = cells[now_occ != occ[cells]]
        occ[cells] = now_occ
        return changed

    def _prune(self) -> None:
        """Drop from the transient list the cells no longer transient or faded (their evidence ends)."""
        idx = self.transient
        if len(idx) == 0:
            return
        ev = self.evidence.reshape(-1)
        kind = ev[idx]
        keep = (kind == EVIDENCE_TRANSIENT) & (self.log_odds.reshape(-1)[idx] > FADED_LOG_ODDS)
        if keep.all():
            return
        faded = idx[~keep & (kind == EVIDENCE_TRANSIENT)]
        ev[faded] = EVIDENCE_NONE
        self.transient, self.first_hit_s = idx[keep], self.first_hit_s[keep]

    def _take_hits(self, cells: np.ndarray, static_evidence: bool) -> None:
        """The evidence of one reading's hit cells (flat indices, sorted, unique), stamped
        ``clock_s``, after :meth:`_advance`: returns not flagged moving (``static_evidence``) start
        and confirm episodes, flagged ones only keep their cells transient.
        """
        if len(cells) == 0:
            return
        t = 0.0 if self.clock_s is None else self.clock_s
        confirm_s = self.config.static_confirm_s
        ev = self.evidence.reshape(-1)
        kind = ev[cells]
        if static_evidence:
            old = cells[kind == EVIDENCE_TRANSIENT]
            if len(old):
                pos = np.searchsorted(self.transient, old)
                first = self.first_hit_s[pos]
                unset = np.isnan(first)
                self.first_hit_s[pos[unset]] = t
                ev[old[~unset & (t - first >= confirm_s)]] = EVIDENCE_STATIC   # pruned at the next reading
        new = cells[kind == EVIDENCE_NONE]
        if len(new) == 0:
            return
        if static_evidence and confirm_s <= 0.0:
            ev[new] = EVIDENCE_STATIC
            return
        ev[new] = EVIDENCE_TRANSIENT
        pos = np.searchsorted(self.transient, new)          # none of them is in the list (pruned)
        self.transient = np.insert(self.transient, pos, new)
        self.first_hit_s = np.insert(self.first_hit_s, pos, t if static_evidence else np.nan)


class OccupancyMapper(LogOddsCells):
    """Log-odds occupancy grid with a windowed distance field and visit counts.

    With ``rolling`` (:class:`~uv_planning.grid.RollingGrid`; ``spec`` is then ignored) the grid is a
    window of the scene's grid round the vehicle, moved by whole coarse cells as the vehicle moves
    (:meth:`follow`, from :meth:`update_pose` and every scan's pose): the cells kept keep their
    values, what enters is unknown, and the distance field is updated near what entered and left
    (:meth:`~uv_planning.grid.ObstacleDistance.shift`).  Cell arithmetic is on the scene's lattice,
    so the window holds exactly what a fixed grid over the scene holds in the same cells (except
    what left and came back: unknown again).  Without it, one fixed grid ``spec``.
    """

    def __init__(self, spec: GridSpec, config: MapperConfig, rolling: RollingGrid | None = None) -> None:
        self.rolling = rolling
        self.lattice = spec if rolling is None else rolling.world   # world cell arithmetic
        self.corner = (0, 0)                                         # world cell of the grid's cell (0, 0)
        if rolling is not None:
            spec = rolling.window(self.corner)
        super().__init__(spec.shape, spec, config, world=self.lattice)
        self.spec = spec
        # The exact distance capped at max_distance_m, kept up to date where cells change (and moved
        # with the window): ``distance_m`` is its float32 copy, with the cap exact.
        self.field = ObstacleDistance(spec, self.max_distance_m)
        self.diagonal_m = math.hypot(spec.width, spec.height) * spec.resolution
        self.shifts = 0                                      # times the window moved
        # The last costmap and what changed since (``costmap``): the box of cells whose log-odds,
        # occupancy or distance may have changed, and the marks it was drawn with; None: all anew.
        self._cost_held: np.ndarray | None = None
        self._cost_dirty: tuple[int, int, int, int] | None = None
        self._marks_held: CellMarks | None = None

    def follow(self, x_m: float, y_m: float) -> bool:
        """Move the window (a rolling map) so that it stays round (x, y) [m]; True when it moved."""
        if self.rolling is None:
            return False
        new = self.rolling.corner(x_m, y_m, self.corner)
        if new == self.corner:
            return False
        shift = (new[0] - self.corner[0], new[1] - self.corner[1])
        self.corner, self.spec = new, self.rolling.window(new)
        self.shift_cells(shift)
        self.field.shift(shift[0], shift[1], self.spec)
        self._cost_held = None                    # every cell moved: the next costmap is drawn anew
        h, w = self.spec.shape
        k = self._cap_cells()
        for axis, d in enumerate(shift):          # the cells within the cap of the edge that lost
            n = (h, w)[axis]                      # cells, and the strip that entered
            if d == 0:
                continue
            for a, b in ([(0, k), (n - d, n)] if d > 0 else [(n - k, n), (0, -d)]):
                self._recompute(*((a, b, 0, w) if axis == 0 else (0, h, a, b)))
        self.visits.follow(new, self.spec.shape)
        self.shifts += 1
        return True

    # ---- scan integration ------------------------------------------------------------------

    def integrate_scan(self, x_m: float, y_m: float, yaw_rad: float, body_angles_rad: np.ndarray,
                       ranges_m: np.ndarray, range_max_m: float, range_min_m: float = 0.0,
                       t_s: float | None = None, moving: np.ndarray | None = None) -> bool:
        """Trace every beam of one scan taken at pose (x, y, yaw) [m, rad] in the map.

        REP-117: ``+inf`` beams clear up to ``range_max_m``; NaN, ``-inf`` and ranges below
        ``range_min_m`` (negative ones too) are invalid and ignored, never an obstacle.  Beams
        longer than the grid's diagonal are cut there (a ``range_max`` of 1e7 m costs nothing).
        ``t_s`` [s]: the scan's stamp, to which the transient cells decay first (None: no time
        passes); ``moving`` (one bool per beam, None: all False): beams whose return the tracker
        flags as moving (module docstring, "Clearing and decay").
        Returns True when the occupancy (occupied/not) of some cell changed.
        """
        self.follow(x_m, y_m)
        spec, cfg, lat = self.spec, self.config, self.lattice
        self._advance(t_s)
        range_max_m = min(float(range_max_m), self.diagonal_m)
        ranges_m = np.asarray(ranges_m, float)
        valid = ~np.isnan(ranges_m) & (ranges_m >= max(float(range_min_m), 0.0))
        if not valid.any():
            return self._settle(None)
        ang = np.asarray(body_angles_rad, float)[valid] + yaw_rad
        r = ranges_m[valid]
        flagged = np.zeros(len(r), bool) if moving is None else moving_mask(moving, len(ranges_m))[valid]
        hit = np.isfinite(r) & (r <= range_max_m)
        free_len = np.minimum(np.where(np.isfinite(r), r, range_max_m), range_max_m)
        # The window the scan can touch.
        res = spec.resolution
        reach = range_max_m + res
        kr, kc = self.corner                   # box in window cells; the arithmetic in world cells
        r0, c0 = lat.world_to_cell(x_m - reach, y_m - reach)
        r1, c1 = lat.world_to_cell(x_m + reach, y_m + reach)
        r0, c0 = max(int(r0) - kr, 0), max(int(c0) - kc, 0)
        r1, c1 = min(int(r1) - kr + 1, spec.height), min(int(c1) - kc + 1, spec.width)
        if r0 >= r1 or c0 >= c1:
            return self._settle(None)
        miss = np.zeros((r1 - r0, c1 - c0), bool)
        hits = np.zeros_like(miss)
        step = 0.7 * res                # close enough that a beam leaves no cell on its line out
        t = np.arange(int(math.ceil(free_len.max() / step)) + 1) * step
        cos, sin = np.cos(ang), np.sin(ang)
        trace_beams(miss, hits, x_m, y_m, cos, sin, free_len, t, hit & ~flagged, r,
                    lat.origin_x, lat.origin_y, res, r0 + kr, c0 + kc)
        # The cells of flagged returns: no miss there, their own (transient) step below.
        fm = hit & flagged
        mrow = np.floor((y_m + sin[fm] * r[fm] - lat.origin_y) / res).astype(np.int64) - r0 - kr
        mcol = np.floor((x_m + cos[fm] * r[fm] - lat.origin_x) / res).astype(np.int64) - c0 - kc
        inside = (mrow >= 0) & (mrow < r1 - r0) & (mcol >= 0) & (mcol < c1 - c0)
        mrow, mcol = mrow[inside], mcol[inside]
        keep = ~hits[mrow, mcol]
        mrow, mcol = mrow[keep], mcol[keep]
        miss[mrow, mcol] = False
        f32 = np.float32
        self._touch(r0, r1, c0, c1)            # log-odds and occupancy change only in the scan's box
        box = _apply_beams(self.log_odds, self.occupied, miss, hits, r0, c0, float(cfg.log_odds_miss),
                           float(cfg.log_odds_hit), f32(cfg.log_odds_min), f32(cfg.log_odds_max),
                           f32(cfg.occupied_threshold))
        box_or_none = None if box[0] < 0 else box
        # Evidence: static cells cleared by misses end their episode; then this scan's hits.
        _end_cleared_static(self.evidence, self.log_odds, miss, r0, c0, FADED_LOG_ODDS)
        w = spec.width
        hr, hc = np.nonzero(hits)
        self._take_hits((hr + r0) * w + hc + c0, True)
        if len(mrow) and cfg.log_odds_hit_moving > 0.0:
            cells = np.unique((mrow + r0) * w + mcol + c0)
            box_or_none = _union_box(box_or_none, self._step_cells(cells, cfg.log_odds_hit_moving))
            self._take_hits(cells, False)
        return self._settle(box_or_none)

    def _step_cells(self, cells: np.ndarray, step: float) -> tuple[int, int, int, int] | None:
        """Add ``step`` to the log-odds of flat ``cells`` (as :func:`_apply_beams` adds, clipped,
        thresholded); the box of the cells whose occupancy changed, or None.
        """
        cfg = self.config
        lo, occ = self.log_odds.reshape(-1), self.occupied.reshape(-1)
        v = (lo[cells].astype(np.float64) + step).astype(np.float32)
        v = np.clip(v, np.float32(cfg.log_odds_min), np.float32(cfg.log_odds_max))
        lo[cells] = v
        now = v > np.float32(cfg.occupied_threshold)
        changed = cells[now != occ[cells]]
        occ[cells] = now
        return self._box(changed)

    def _box(self, cells: np.ndarray) -> tuple[int, int, int, int] | None:
        """The box [r0, r1) × [c0, c1) of flat ``cells``, or None when there are none."""
        if len(cells) == 0:
            return None
        rows, cols = np.divmod(cells, self.spec.width)
        return int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1

    def _settle(self, box: tuple[int, int, int, int] | None) -> bool:
        """Bring the distance field up to date after the cells in ``box`` (None: none) changed
        occupancy, with the decay's changes (:meth:`_flush`); True when any cell changed.
        """
        box = _union_box(box, self._box(self._flush(box is not None)))
        if box is None:
            return False
        self._update_distance(*box)
        return True

    def apply_beams_numpy(self, win: tuple[slice, slice], miss: np.ndarray, hits: np.ndarray
                          ) -> tuple[int, int, int, int] | None:
        """What :func:`_apply_beams` does, in numpy (its reference): the log-odds and occupancy
        update of the window ``win`` from its traced masks; the box of changed cells or None.
        """
        cfg = self.config
        miss &= ~hits
        self._touch(win[0].start, win[0].stop, win[1].start, win[1].stop)
        lo = self.log_odds[win]
        lo += cfg.log_odds_miss * miss + cfg.log_odds_hit * hits
        np.clip(lo, cfg.log_odds_min, cfg.log_odds_max, out=lo)
        occ = lo > cfg.occupied_threshold
        changed = occ != self.occupied[win]
        if not changed.any():
            return None
        self.occupied[win] = occ
        rows, cols = np.nonzero(changed)
        r0, c0 = win[0].start, win[1].start
        return r0 + rows.min(), r0 + rows.max() + 1, c0 + cols.min(), c0 + cols.max() + 1

    def _update_distance(self, r0: int, r1: int, c0: int, c1: int) -> None:
        """Bring the distance field up to date after cells in rows [r0, r1) × cols [c0, c1) changed
        (or the cap ``max_distance_m`` did, in that box).

        The field is the exact distance capped at ``max_distance_m``, so only cells within the cap of
        the box can change: the capped field (:meth:`~uv_planning.grid.ObstacleDistance.update_box`)
        redoes the columns that changed and, in the rows they reach, the cells within the cap of
        them; those are copied (:meth:`_recompute`).  The cost follows the box, not the grid.
        """
        self.field.update_box(self.occupied, r0, r1, c0, c1)
        k = self._cap_cells()
        self._recompute(r0 - k, r1 + k, c0 - k, c1 + k)

    def _cap_cells(self) -> int:
        """The distance cap in whole cells, and one more."""
        return int(math.ceil(self.max_distance_m / self.spec.resolution)) + 1

    def _recompute(self, r0: int, r1: int, c0: int, c1: int) -> None:
        """The capped distance of the cells in rows [r0, r1) × cols [c0, c1) (clipped to the grid)
        from the capped field (up to date: the same floats as a transform over the whole grid).
        """
        h, w = self.spec.shape
        a0, a1, b0, b1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
        if a0 >= a1 or b0 >= b1:
            return
        self.distance_m[a0:a1, b0:b1] = np.minimum(self.field.distance_m[a0:a1, b0:b1], self.max_distance_m)
        self._touch(a0, a1, b0, b1)

    def _touch(self, r0: int, r1: int, c0: int, c1: int) -> None:
        """Cells in rows [r0, r1) × cols [c0, c1) may have changed: the next costmap redraws them."""
        self._cost_dirty = _union_box(self._cost_dirty, (r0, r1, c0, c1))

    # ---- visits and outputs ------------------------------------------------------------------

    def update_pose(self, x_m: float, y_m: float) -> bool:
        """Feed the vehicle position [m] (a rolling window follows it); True when a visit count changed."""
        self.follow(x_m, y_m)
        return self.visits.update(x_m, y_m)

    def occupancy(self) -> np.ndarray:
        """``/map`` values (int8, (H, W)): −1 unknown, 0 free, 100 occupied."""
        out = np.full(self.spec.shape, UNKNOWN, np.int8)
        out[self.log_odds < self.config.free_threshold] = 0
        out[self.occupied] = LETHAL
        return out

    def costmap(self) -> np.ndarray:
        """``/costmap`` values (int8, (H, W)) as in the module docstring (:func:`~uv_planning.grid.layer_costmap`).

        Drawn where something changed since the last one: the box of cells whose log-odds,
        occupancy or distance changed (the scans' boxes, the distance updates) and the coarse cells
        whose visit mark changed; the rest is the last costmap's (every cell a function of its own
        values, so the same as drawn whole: :meth:`costmap_numpy`).  A moved window or new
        parameters draw it whole.
        """
        cfg = self.config
        marks = self.visits.cell_marks(cfg.visit_mark_threshold)
        held, box = self._cost_held, self._cost_dirty
        if held is not None and held.shape == self.spec.shape:
            moved = _marks_changed(self._marks_held, marks)
            box = _WHOLE if moved == _WHOLE else _union_box(box, moved)
        self._cost_dirty, self._marks_held = None, marks
        if held is None or held.shape != self.spec.shape or box == _WHOLE:
            held = layer_costmap(self.distance_m, self.occupied, cfg.passing_distance_m, cfg.soft_cost_distance_m,
                                 self.log_odds, cfg.free_threshold, marks)
        elif box is not None:
            h, w = self.spec.shape
            r0, r1, c0, c1 = max(box[0], 0), min(box[1], h), max(box[2], 0), min(box[3], w)
            if r0 < r1 and c0 < c1:
                part = None if marks is None else CellMarks(marks.coarse, marks.rows[r0:r1], marks.cols[c0:c1])
                win = (slice(r0, r1), slice(c0, c1))
                held[win] = layer_costmap(self.distance_m[win], self.occupied[win], cfg.passing_distance_m,
                                          cfg.soft_cost_distance_m, self.log_odds[win], cfg.free_threshold, part)
        self._cost_held = held
        return held.copy()

    def forget_costmap(self) -> None:
        """Draw the next costmap whole (after writing the per-cell arrays directly, as tests do)."""
        self._cost_held = None

    def costmap_numpy(self) -> np.ndarray:
        """:meth:`costmap` in numpy (the reference of the compiled form)."""
        cfg = self.config
        return layer_costmap_numpy(self.distance_m, self.occupied, cfg.passing_distance_m, cfg.soft_cost_distance_m,
                                   self.log_odds, cfg.free_threshold, self.visits.cell_marks(cfg.visit_mark_threshold))

    # ---- the mapping pipeline's map (uv_planning.mapper.SensorMap) ----------------------------

    @property
    def grid(self) -> GridSpec:
        """The grid of ``/map`` and ``/costmap``."""
        return self.spec

    def configure(self, config: MapperConfig) -> None:
        """New parameters; a changed passing or soft-cost distance recomputes the capped distance field."""
        old, self.config = self.config, config
        if (config.passing_distance_m, config.soft_cost_distance_m) != (old.passing_distance_m,
                                                                        old.soft_cost_distance_m):
            self.max_distance_m = config.max_distance_m
            self.field = ObstacleDistance(self.spec, self.max_distance_m)
            self.distance_m[:] = self.max_distance_m
            self._update_distance(0, self.spec.height, 0, self.spec.width)
        self._cost_held = None                    # any threshold may have changed

    @staticmethod
    def sensor_mount(mount: Mount) -> PlanarMount | str:
        """The horizontal mount a scan is integrated through, or why ``mount`` is not one."""
        try:
            return mount.planar(MAX_SCAN_TILT_RAD)
        except MountError as exc:
            return f'frame "{mount.child_frame}" is not a horizontal scan: {exc}'

    def integrate(self, scan: Scan, pose: Pose, mount: PlanarMount, t_s: float | None = None,
                  moving: np.ndarray | None = None) -> bool:
        """Integrate ``scan`` taken with the vehicle at ``pose`` through ``mount`` at its stamp
        ``t_s`` [s], ``moving`` (bool per beam, None: all False) the beams whose return the tracker
        flags as moving; True when the occupancy changed (:meth:`integrate_scan`).
        """
        n = len(scan.ranges_m)
        angles = mount.beam_angles(scan.angle_min_rad + scan.angle_increment_rad * np.arange(n))
        return self.integrate_scan(*mount.sensor_pose(pose.x, pose.y, pose.yaw), angles,
                                   np.asarray(scan.ranges_m, float), scan.range_max_m, scan.range_min_m,
                                   t_s, moving)

    def returns_xyz(self, scan: Scan, pose: Pose, mount: PlanarMount) -> tuple[np.ndarray, np.ndarray]:
        """The scan's returns that mark (valid, finite, within range): their ``map`` points (n, 3)
        [m] (z = 0) and their beam indices (n,).
        """
        n = len(scan.ranges_m)
        angles = mount.beam_angles(scan.angle_min_rad + scan.angle_increment_rad * np.arange(n))
        x, y, yaw = mount.sensor_pose(pose.x, pose.y, pose.yaw)
        r = np.asarray(scan.ranges_m, float)
        with np.errstate(invalid='ignore'):
            ok = (np.isfinite(r) & (r >= max(float(scan.range_min_m), 0.0))
                  & (r <= min(float(scan.range_max_m), self.diagonal_m)))
        index = np.flatnonzero(ok)
        a = np.asarray(angles, float)[index] + yaw
        pts = np.stack([x + r[index] * np.cos(a), y + r[index] * np.sin(a), np.zeros(len(index))], axis=1)
        return pts, index

    def _cells_of(self, points_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, on the window) of ``map`` points (n, 3) [m], on the scene's lattice."""
        p = np.asarray(points_xyz, float).reshape(-1, 3)
        row, col = self.lattice.world_to_cell(p[:, 0], p[:, 1])
        row, col = np.asarray(row, np.int64) - self.corner[0], np.asarray(col, np.int64) - self.corner[1]
        return row, col, np.asarray(self.spec.in_bounds(row, col), bool)

    def static_occupied(self, points_xyz: np.ndarray) -> np.ndarray:
        """True (n,) where a ``map`` point (n, 3) [m] lies in a cell held as confirmed static occupied."""
        row, col, ok = self._cells_of(points_xyz)
        out = np.zeros(len(ok), bool)
        out[ok] = self.occupied[row[ok], col[ok]] & (self.evidence[row[ok], col[ok]] == EVIDENCE_STATIC)
        return out

    def observed_free(self, points_xyz: np.ndarray) -> np.ndarray:
        """True (n,) where a ``map`` point (n, 3) [m] lies in a cell the map holds as free (beams
        passed it: log-odds below ``free_threshold``).
        """
        row, col, ok = self._cells_of(points_xyz)
        out = np.zeros(len(ok), bool)
        out[ok] = self.log_odds[row[ok], col[ok]] < self.config.free_threshold
        return out

    def layers(self, pose: Pose, occupancy: bool) -> MapLayers:
        """What is published: the costmap, the occupancy if asked for, on the grid of now; no points."""
        return MapLayers(self.costmap(), self.occupancy() if occupancy else None, grid=self.spec)


@dataclass(frozen=True)
class MapLayers:
    """A map's published layers at one stamp: ``/costmap`` and ``/map`` values (int8, (H, W)) on
    the map's grid (``occupancy`` None when not asked for), and (3-D) the occupied voxel centres
    (N, 3) [m] of ``/voxel_map``; ``grid`` the grid they are on (a rolling window's moves; None:
    the map's ``grid`` at publication).
    """

    costmap: np.ndarray
    occupancy: np.ndarray | None = None
    points: np.ndarray | None = None
    grid: GridSpec | None = None


#: A box that stands for every cell (:func:`_marks_changed` when the marks' layout changed).
_WHOLE = (-1, -1, -1, -1)


def _marks_changed(old: CellMarks | None, new: CellMarks | None) -> tuple[int, int, int, int] | None:
    """The box of fine cells whose visit mark differs between two :class:`CellMarks` of the same
    fine grid (None: none; :data:`_WHOLE`: not comparable, redraw all).
    """
    if old is None and new is None:
        return None
    if old is None or new is None or old.coarse.shape != new.coarse.shape \
            or not np.array_equal(old.rows, new.rows) or not np.array_equal(old.cols, new.cols):
        return _WHOLE
    diff = old.coarse != new.coarse
    if not diff.any():
        return None
    cr, cc = np.flatnonzero(diff.any(axis=1)), np.flatnonzero(diff.any(axis=0))
    r = np.flatnonzero((new.rows >= cr[0]) & (new.rows <= cr[-1]))
    c = np.flatnonzero((new.cols >= cc[0]) & (new.cols <= cc[-1]))
    if len(r) == 0 or len(c) == 0:
        return None
    return int(r[0]), int(r[-1]) + 1, int(c[0]), int(c[-1]) + 1


def _union_box(a: tuple[int, ...] | None, b: tuple[int, ...] | None) -> tuple[int, ...] | None:
    """The smallest half-open box (lo, hi pairs per axis) holding boxes ``a`` and ``b`` (None: empty)."""
    if a is None or b is None:
        return a if b is None else b
    return tuple(min(a[i], b[i]) if i % 2 == 0 else max(a[i], b[i]) for i in range(len(a)))


@njit(cache=True)
def _end_cleared_static(evidence: np.ndarray, log_odds: np.ndarray, miss: np.ndarray, r0: int, c0: int,
                        faded: float) -> None:
    """Static cells of the window (top-left r0, c0) that a miss brought to ``faded`` or below hold
    no evidence any more.
    """
    h, w = miss.shape
    for i in range(h):
        for j in range(w):
            if miss[i, j] and evidence[r0 + i, c0 + j] == EVIDENCE_STATIC and log_odds[r0 + i, c0 + j] <= faded:
                evidence[r0 + i, c0 + j] = EVIDENCE_NONE


@njit(cache=True)
def _apply_beams(log_odds: np.ndarray, occupied: np.ndarray, miss: np.ndarray, hits: np.ndarray, r0: int,
                 c0: int, miss_step: float, hit_step: float, lo_min: np.float32, lo_max: np.float32,
                 threshold: np.float32) -> tuple[int, int, int, int]:
    """Add the log-odds steps of the window masks (top-left cell r0, c0) to ``log_odds`` (float32,
    the sum taken in float64 as numpy's mixed in-place add does), clip, threshold into
    ``occupied``; the box [r_lo, r_hi) × [c_lo, c_hi) of cells whose occupancy changed, or −1s.
    """
    h, w = miss.shape
    rl, rh, cl, ch = -1, -1, -1, -1
    for i in range(h):
        for j in range(w):
            hit = hits[i, j]
            m = miss[i, j] and not hit
            step = miss_step * (1.0 if m else 0.0) + hit_step * (1.0 if hit else 0.0)
            v = np.float32(np.float64(log_odds[r0 + i, c0 + j]) + step)
            v = min(max(v, lo_min), lo_max)
            log_odds[r0 + i, c0 + j] = v
            occ = v > threshold
            if occ != occupied[r0 + i, c0 + j]:
                occupied[r0 + i, c0 + j] = occ
                if rl < 0:
                    rl, rh, cl, ch = i, i, j, j
                else:
                    rl, rh = min(rl, i), max(rh, i)
                    cl, ch = min(cl, j), max(ch, j)
    if rl < 0:
        return -1, -1, -1, -1
    return r0 + rl, r0 + rh + 1, c0 + cl, c0 + ch + 1


@njit(cache=True)
def trace_beams(miss: np.ndarray, hits: np.ndarray, x_m: float, y_m: float, cos: np.ndarray,
                sin: np.ndarray, free_len_m: np.ndarray, t_m: np.ndarray, hit: np.ndarray,
                r_m: np.ndarray, origin_x: float, origin_y: float, res: float, r0: int, c0: int) -> None:
    """Mark, in the window masks ``miss`` and ``hits`` (top-left cell r0, c0), the cells under the
    samples ``t_m`` [m] of each beam short of its free length, and the cells of its return.

    The same arithmetic as the vectorised form (``x + cos · t``, then ``floor((x − x0) / res)``),
    one beam at a time and without the (beams × samples) temporaries.
    """
    h, w = miss.shape
    for b in range(cos.shape[0]):
        c, s = cos[b], sin[b]
        for j in range(t_m.shape[0]):
            if not t_m[j] < free_len_m[b]:
                break
            col = int(math.floor((x_m + c * t_m[j] - origin_x) / res)) - c0
            row = int(math.floor((y_m + s * t_m[j] - origin_y) / res)) - r0
            if 0 <= row < h and 0 <= col < w:
                miss[row, col] = True
        if hit[b]:
            col = int(math.floor((x_m + c * r_m[b] - origin_x) / res)) - c0
            row = int(math.floor((y_m + s * r_m[b] - origin_y) / res)) - r0
            if 0 <= row < h and 0 <= col < w:
                hits[row, col] = True
