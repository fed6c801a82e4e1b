"""The grid: one indexing convention for every map in the package (no rclpy).

Arrays are ``(height, width)`` = ``(rows, cols)``; row ``r`` spans y in
``[origin_y + r·res, origin_y + (r+1)·res)`` and column ``c`` spans x likewise, so a row-major
flattening is exactly ``nav_msgs/OccupancyGrid.data`` (origin at the lower-left cell's corner).
Cells are named ``(row, col)`` everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage

from uv_common.config import setting
from uv_planning.tiles import shift_window, window_corner


def passing_distance_setting() -> float:
    """The passing distance, one home for the mapper's and the planner's config classes (a fresh
    dataclass field each call): no path may come closer than this to an obstacle.
    """
    return setting(2.0, 'smallest allowed distance between the vehicle and an obstacle [m]; '
                   'cells nearer are virtual obstacles (99)', 0.0, 100.0)


# Costmap values (interfaces.md).
UNKNOWN = -1
FREE = 0
SOFT_MAX = 97
VISITED = 98
VIRTUAL = 99
LETHAL = 100


@dataclass(frozen=True)
class GridSpec:
    """Geometry of a grid: origin [m] of the lower-left corner, resolution [m/cell], size [cells]."""

    origin_x: float
    origin_y: float
    resolution: float
    width: int
    height: int

    @classmethod
    def from_bounds(cls, x_min: float, y_min: float, x_max: float, y_max: float,
                    resolution: float) -> GridSpec:
        """The smallest grid of ``resolution`` [m] covering the bounds [m]."""
        if resolution <= 0.0 or x_max <= x_min or y_max <= y_min:
            raise ValueError('bounds must be non-empty and resolution > 0')
        w = int(math.ceil((x_max - x_min) / resolution - 1e-9))
        h = int(math.ceil((y_max - y_min) / resolution - 1e-9))
        return cls(x_min, y_min, resolution, w, h)

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) [cells]."""
        return self.height, self.width

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) [m]."""
        return (self.origin_x, self.origin_y, self.origin_x + self.width * self.resolution,
                self.origin_y + self.height * self.resolution)

    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float
                      ) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) integer indices of world points [m]; may lie outside the grid."""
        col = np.floor((np.asarray(x, float) - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y, float) - self.origin_y) / self.resolution).astype(np.int64)
        return row, col

    def cell_to_world(self, row: np.ndarray | int, col: np.ndarray | int
                      ) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates [m] of cell centres."""
        x = self.origin_x + (np.asarray(col, float) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row, float) + 0.5) * self.resolution
        return x, y

    def in_bounds(self, row: np.ndarray | int, col: np.ndarray | int) -> np.ndarray:
        """True for cells inside the grid."""
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.height) & (col >= 0) & (col < self.width)

    def contains(self, x: float, y: float) -> bool:
        """True when the world point [m] lies on the grid."""
        r, c = self.world_to_cell(x, y)
        return bool(self.in_bounds(r, c))

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Y) [m] of every cell centre, each (height, width)."""
        x, y = self.cell_to_world(np.arange(self.height)[:, None], np.arange(self.width)[None, :])
        return np.broadcast_to(x, self.shape), np.broadcast_to(y, self.shape)


@dataclass(frozen=True)
class RollingGrid:
    """A window of ``shape`` cells (rows, cols) on the lattice of ``world`` (the grid over the
    scene's bounds: its origin and extent), its corner on whole ``step`` cells (the coarse cell), as
    :func:`uv_planning.tiles.window_corner` places it round the vehicle.  World cell (r, c) is window
    cell (r − corner_row, c − corner_col).
    """

    world: GridSpec
    shape: tuple[int, int]
    step: int

    def corner(self, x_m: float, y_m: float, current: tuple[int, int] | None = None) -> tuple[int, int]:
        """The window's corner (world cells) with the vehicle at (x, y) [m], held while it is within a
        step of the middle of the ``current`` one.
        """
        r, c = self.world.world_to_cell(x_m, y_m)
        return window_corner((int(r), int(c)), self.shape, self.step, current, (0, 0), self.world.shape)

    def window(self, corner: tuple[int, int]) -> GridSpec:
        """The window's grid with its lower-left cell at world cell ``corner``."""
        w = self.world
        return GridSpec(w.origin_x + corner[1] * w.resolution, w.origin_y + corner[0] * w.resolution,
                        w.resolution, self.shape[1], self.shape[0])


def rolling_grid(world: GridSpec, window_size_m: float, coarse_resolution_m: float) -> RollingGrid | None:
    """The rolling window of side ``window_size_m`` [m] moved by ``coarse_resolution_m`` [m] on
    ``world``'s cells, or None when the window would hold the whole world (``window_size_m`` 0, or
    the bounds no larger: one fixed grid, as before issue 26).
    """
    if window_size_m <= 0.0:
        return None
    n = int(round(window_size_m / world.resolution))
    if world.height <= n and world.width <= n:
        return None
    step = max(int(round(coarse_resolution_m / world.resolution)), 1)
    return RollingGrid(world, (min(n, world.height), min(n, world.width)), step)


def coarse_step_problem(resolution_m: float, coarse_resolution_m: float) -> str | None:
    """Why ``coarse_resolution_m`` [m] is not a whole number of cells of ``resolution_m`` [m], or None."""
    k = coarse_resolution_m / resolution_m
    if abs(k - round(k)) <= 1e-6 * max(k, 1.0) and round(k) >= 1:
        return None
    return (f'coarse_resolution_m {coarse_resolution_m:g} m is not a whole number of cells of '
            f'resolution_m {resolution_m:g} m')


#: The largest grid the mapper and planner take: about 2 GB of their per-cell arrays.
MAX_GRID_CELLS = 50_000_000
BYTES_PER_CELL = 40          # mapper (log-odds, distance, grids) plus planner (A* workspace, fields)


def grid_size_problem(x_min: float, y_min: float, x_max: float, y_max: float,
                      resolution_m: float) -> str | None:
    """Why bounds [m] at ``resolution_m`` make a grid too large to hold, or None."""
    width = math.ceil((x_max - x_min) / resolution_m)
    height = math.ceil((y_max - y_min) / resolution_m)
    cells = width * height
    if cells <= MAX_GRID_CELLS:
        return None
    return (f'bounds {x_max - x_min:g} × {y_max - y_min:g} m at {resolution_m:g} m make a {width}×{height} '
            f'grid ({cells / 1e6:.0f} M cells, about {cells * BYTES_PER_CELL / 1e9:.0f} GB): raise '
            f'resolution_m or shrink the bounds (at most {MAX_GRID_CELLS / 1e6:.0f} M cells)')


def obstacle_distance_m(occupied: np.ndarray, spec: GridSpec) -> np.ndarray:
    """Euclidean distance [m] from every cell centre to the nearest occupied cell centre (0 on one),
    ``(height, width)``; ``inf`` everywhere when no cell is occupied.

    ``occupied`` is a boolean mask of ``spec.shape`` (e.g. ``costmap == LETHAL``).
    """
    occupied = np.asarray(occupied, bool)
    if occupied.shape != spec.shape:
        raise ValueError(f'mask of shape {occupied.shape} on a grid of shape {spec.shape}')
    if not occupied.any():
        return np.full(spec.shape, np.inf)
    return ndimage.distance_transform_edt(~occupied) * spec.resolution


class ObstacleDistance:
    """:func:`obstacle_distance_m` kept up to date as the occupied cells change, with the same
    floats: the exact squared distance in cells (Meijster, Roerdink, Hesselink 2000, integer
    arithmetic), then ``sqrt · resolution`` as scipy's transform does.

    Only the columns where cells changed get their column distances recomputed, and only the
    rows where those changed are updated: a few changed cells cost a few rows.
    """

    def __init__(self, spec: GridSpec, cap_m: float = math.inf) -> None:
        """``cap_m`` [m]: distances of at least ``reach_m`` (``cap_m`` rounded up to whole cells) read
        as ``reach_m``, every shorter one exact (the same floats); ``inf`` (default): no cap.
        """
        self.spec = spec
        h, w = spec.shape
        self.cap_m = float(cap_m)
        # Beyond any distance in cells, or the cap: the column distances saturate there, so a changed
        # cell reaches the rows and columns within the cap of it, not the empty part of the grid.
        cap_cells = h + w if not math.isfinite(cap_m) else max(int(math.ceil(cap_m / spec.resolution - 1e-9)), 1)
        self.infinity = min(h + w, cap_cells)
        #: What a cell beyond every obstacle (or the cap) reads [m].
        self.reach_m = math.inf if self.infinity == h + w else self.infinity * float(spec.resolution)
        self.uncapped = not math.isfinite(self.reach_m)   # (capped, a first obstacle reaches only its cap)
        self.occupied = np.zeros(spec.shape, bool)
        self.column_cells = np.full(spec.shape, self.infinity, np.int64)   # to the nearest in the column
        self.squared_cells = np.full(spec.shape, self.infinity ** 2, np.int64)
        self.row_max = np.full(h, self.infinity ** 2, np.int64)          # each row's largest squared_cells
        # The field [m] lives inside a ring of 0 (what the dynamic window samples off the grid):
        # ``bordered`` is (h + 2, w + 2), ``distance_m`` its interior (a view, updated in place).
        self.bordered = np.zeros((h + 2, w + 2))
        self.distance_m = self.bordered[1:h + 1, 1:w + 1]
        self.distance_m[:] = self.reach_m
        self.count = 0                                        # occupied cells

    def update(self, occupied: np.ndarray) -> np.ndarray:
        """Take the new occupied mask (``spec.shape``); a boolean mask of the rows whose
        distances changed.
        """
        occupied = np.asarray(occupied, bool)
        if occupied.shape != self.spec.shape:
            raise ValueError(f'mask of shape {occupied.shape} on a grid of shape {self.spec.shape}')
        changed_cols = np.flatnonzero((occupied != self.occupied).any(axis=0))
        rows = np.zeros(self.spec.height, np.bool_)
        if len(changed_cols) == 0:
            return rows
        rows[:] = self.count == 0 and self.uncapped   # from an empty grid every cell changes: whole rows
        self.occupied = occupied.copy()
        self.count = int(np.count_nonzero(occupied))
        self._update_rows(changed_cols, rows)
        return rows

    def take_codes(self, values: np.ndarray, code: int) -> np.ndarray:
        """:meth:`update` with the cells of ``values`` (int8 codes, ``spec.shape``) equal to ``code``
        occupied (the mask made once, taken without a copy); the rows whose distances changed.
        """
        values = np.asarray(values)
        if values.shape != self.spec.shape:
            raise ValueError(f'grid of shape {values.shape} on a grid of shape {self.spec.shape}')
        rows = np.zeros(self.spec.height, np.bool_)
        occupied = values == code
        changed_cols = np.flatnonzero((occupied != self.occupied).any(axis=0))
        if len(changed_cols):
            delta = int(np.count_nonzero(occupied)) - self.count
            self.occupied = occupied
            rows[:] = self.count == 0 and self.uncapped   # from an empty grid every cell changes: whole rows
            self.count += delta
            self._update_rows(changed_cols, rows)
        return rows

    def update_box(self, occupied: np.ndarray, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """:meth:`update` when every change of ``occupied`` (``spec.shape``, not kept: its cells in the
        box are copied) lies in rows [r0, r1) × cols [c0, c1): only the box is compared.  The rows
        whose distances changed.
        """
        if occupied.shape != self.spec.shape:
            raise ValueError(f'mask of shape {occupied.shape} on a grid of shape {self.spec.shape}')
        h, w = self.spec.shape
        r0, r1, c0, c1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
        rows = np.zeros(h, np.bool_)
        if r0 >= r1 or c0 >= c1:
            return rows
        new, old = occupied[r0:r1, c0:c1], self.occupied[r0:r1, c0:c1]
        changed_cols = c0 + np.flatnonzero((new != old).any(axis=0))
        if len(changed_cols):
            rows[:] = self.count == 0 and self.uncapped   # from an empty grid every cell changes: whole rows
            self.count += int(np.count_nonzero(new)) - int(np.count_nonzero(old))
            old[:] = new
            self._update_rows(changed_cols.astype(np.int64), rows)
        return rows

    def _update_rows(self, changed_cols: np.ndarray, rows: np.ndarray) -> None:
        """Columns ``changed_cols`` (ascending) anew, then the rows their change reaches (and those
        marked in ``rows``: whole); ``rows`` marks them on return.
        """
        if not self.uncapped:
            _update_capped_rows(self.occupied, changed_cols, self.column_cells, self.squared_cells,
                                self.distance_m, rows, self.infinity, float(self.spec.resolution))
            return
        _update_distance_rows(self.occupied, changed_cols, self.column_cells, self.squared_cells,
                              self.distance_m, self.row_max, rows, self.infinity, float(self.spec.resolution),
                              self.count == 0)

    def distances(self, occupied: np.ndarray) -> np.ndarray:
        """The distance field [m] of :func:`obstacle_distance_m` on ``occupied`` (a new array)."""
        self.update(occupied)
        return self.distance_m.copy()

    def shift(self, shift_rows: int, shift_cols: int, spec: GridSpec | None = None) -> np.ndarray:
        """Move the grid by whole cells, as a rolling window moves (:func:`uv_planning.tiles.shift_window`:
        ``new[i] = old[i + shift]``; ``spec`` the moved grid, same shape): what leaves is forgotten,
        what enters is free; the field stays exact for the cells kept.  A boolean mask of the rows
        whose distances were recomputed.

        Only what the move can change is redone: the column distances of the columns that held an
        occupied cell (a vertical move), and the row pass of the rows entering (a vertical move) or
        of every row (a horizontal move with occupied cells left: the entering columns' distances;
        capped, only the cells within the cap of the edges).
        """
        if spec is not None:
            if spec.shape != self.spec.shape:
                raise ValueError(f'shift: a grid of shape {spec.shape}, not {self.spec.shape}')
            self.spec = spec
        h, w = self.spec.shape
        dr, dc = int(shift_rows), int(shift_cols)
        rows = np.zeros(h, np.bool_)
        if dr == 0 and dc == 0:
            return rows
        had = np.flatnonzero(self.occupied.any(axis=0)) - dc if dr else np.zeros(0, np.int64)
        had = had[(had >= 0) & (had < w)]                 # those columns, where they are now
        self.occupied = shift_window(self.occupied, (dr, dc), False)
        self.count = int(np.count_nonzero(self.occupied))
        inf = self.infinity
        if self.count == 0:
            self.column_cells[:] = inf
            self.squared_cells[:] = inf ** 2
            self.row_max[:] = inf ** 2
            self.distance_m[:] = self.reach_m
            rows[:] = True
            return rows
        self.column_cells = shift_window(self.column_cells, (dr, dc), inf)
        self.squared_cells = shift_window(self.squared_cells, (dr, dc), inf ** 2)
        self.row_max = shift_window(self.row_max, (dr,), inf ** 2)    # rows entering: redone below
        self.distance_m[:] = shift_window(self.distance_m, (dr, dc), self.reach_m)   # in place: the ring stays
        if dc and not self.uncapped:
            # Capped: a horizontal move changes, in each row, the cells within the cap of the edge
            # that lost columns and those that entered (free columns change nothing farther).
            if dr > 0:
                rows[max(h - dr, 0):] = True
            elif dr < 0:
                rows[:min(-dr, h)] = True
            self._update_rows(had.astype(np.int64), rows)
            k = inf - 1
            bands = (0, min(k, w), max(w - dc, 0), w) if dc > 0 else (0, min(-dc, w), max(w - k, 0), w)
            _redo_bands(self.column_cells, self.squared_cells, self.distance_m, np.array(bands, np.int64), inf,
                        float(self.spec.resolution))
            rows[:] = True
            return rows
        if dc:
            rows[:] = True
        elif dr > 0:
            rows[max(h - dr, 0):] = True
        else:
            rows[:min(-dr, h)] = True
        self._update_rows(had.astype(np.int64), rows)
        return rows


@njit(cache=True)
def _row_envelope(gr: np.ndarray, s0: int, s1: int, s: np.ndarray, t: np.ndarray) -> int:
    """Meijster's row pass over the columns [s0, s1) of one row (``gr``: each column's distance in
    cells): the parabolas of the lower envelope in ``s`` and where each starts in ``t``; the index of
    the last one.
    """
    q = 0
    s[0] = s0
    t[0] = s0
    for u in range(s0 + 1, s1):
        while q >= 0 and (t[q] - s[q]) ** 2 + gr[s[q]] ** 2 > (t[q] - u) ** 2 + gr[u] ** 2:
            q -= 1
        if q < 0:
            q = 0
            s[0] = u
        else:
            i = s[q]
            sep = (u * u - i * i + gr[u] * gr[u] - gr[i] * gr[i]) // (2 * (u - i))
            if sep + 1 < s1:
                q += 1
                s[q] = u
                t[q] = sep + 1
    return q


@njit(cache=True)
def _column_cells(occupied: np.ndarray, c: int, cap: int, col: np.ndarray) -> None:
    """``col[r]`` = cells from row ``r`` of column ``c`` to its nearest occupied cell in that column,
    at most ``cap`` (the column pass of the distance transform: down, then up).
    """
    h = occupied.shape[0]
    prev = cap                                   # pass down: the nearest above
    for r in range(h):
        if occupied[r, c]:
            prev = 0
        elif prev < cap:
            prev += 1
        col[r] = prev
    nxt = cap                                    # pass up: the nearest below
    for r in range(h - 1, -1, -1):
        if occupied[r, c]:
            nxt = 0
        elif nxt < cap:
            nxt += 1
        if nxt < col[r]:
            col[r] = nxt


@njit(cache=True)
def _update_capped_rows(occupied: np.ndarray, cols: np.ndarray, g: np.ndarray, d2: np.ndarray,
                        dist_m: np.ndarray, rows: np.ndarray, cap: int, res: float) -> None:
    """:func:`_update_distance_rows` for a field capped at ``cap`` cells (the column distances ``g``
    saturate there, so ``d2`` is the exact squared distance or ``cap²``, whichever is less): a
    column whose ``g`` changed in a row changes that row's cells within ``cap − 1`` of it only,
    which are recomputed from the columns within ``cap − 1`` of them (a row marked in ``rows`` on
    entry: whole).  ``cols`` ascending; ``rows`` marks the rows that were redone.
    """
    h, w = occupied.shape
    nc = cols.shape[0]
    forced = rows.copy()
    changed = np.zeros((h, nc), np.bool_)
    col = np.empty(h, np.int64)
    for ci in range(nc):
        c = cols[ci]
        _column_cells(occupied, c, cap, col)
        for r in range(h):
            v = col[r]
            if v != g[r, c]:
                g[r, c] = v
                changed[r, ci] = True
                rows[r] = True
    s = np.empty(w, np.int64)
    t = np.empty(w, np.int64)
    for r in range(h):
        if not rows[r]:
            continue
        if forced[r]:
            _row_segment(g[r], d2[r], dist_m[r], 0, w, 0, w - 1, res, s, t)
            continue
        ci = 0
        while ci < nc:                           # the changed columns' reaches, merged
            if not changed[r, ci]:
                ci += 1
                continue
            a = max(cols[ci] - cap + 1, 0)
            b = min(cols[ci] + cap - 1, w - 1)
            ci += 1
            while ci < nc and (not changed[r, ci] or cols[ci] - cap + 1 <= b + 1):
                if changed[r, ci]:
                    b = min(cols[ci] + cap - 1, w - 1)
                ci += 1
            # cells a..b from the columns within cap − 1 of them; none past b is written
            _row_segment(g[r], d2[r], dist_m[r], max(a - cap + 1, 0), min(b + cap, w), a, b, res, s, t)


@njit(cache=True)
def _redo_bands(g: np.ndarray, d2: np.ndarray, dist_m: np.ndarray, bands: np.ndarray, cap: int, res: float) -> None:
    """In every row, the cells of the column bands [bands[2i], bands[2i + 1]) recomputed from the
    columns within ``cap − 1`` of them (the capped field's squared distances ``d2`` and ``dist_m`` [m]).
    """
    h, w = g.shape
    s = np.empty(w, np.int64)
    t = np.empty(w, np.int64)
    for r in range(h):
        for i in range(0, bands.shape[0], 2):
            a, b = bands[i], bands[i + 1]
            if a < b:
                _row_segment(g[r], d2[r], dist_m[r], max(a - cap + 1, 0), min(b + cap - 1, w), a, b - 1, res, s, t)


@njit(cache=True)
def _row_segment(gr: np.ndarray, d2r: np.ndarray, dist_r: np.ndarray, s0: int, s1: int, a: int, b: int,
                 res: float, s: np.ndarray, t: np.ndarray) -> None:
    """In one row, the lower envelope of the parabolas ``(u − i)² + gr[i]²`` of the columns i in
    [s0, s1) (Meijster's row pass over them) written into ``d2r`` and ``dist_r`` [m] (``sqrt ·
    res``, where it changed) at the cells [a, b] only; ``s``, ``t`` its stacks (at least s1 − s0 long).
    """
    q = _row_envelope(gr, s0, s1, s, t)
    for u in range(s1 - 1, a - 1, -1):
        if u <= b:
            v = (u - s[q]) ** 2 + gr[s[q]] ** 2
            if v != d2r[u]:
                d2r[u] = v
                dist_r[u] = math.sqrt(float(v)) * res
        if u == t[q]:
            q -= 1


FELL_COLUMNS_MAX = 8          # changed columns above which a row whose distances only fell is redone whole


@njit(cache=True)
def _regrow_row(d2: np.ndarray, dist_m: np.ndarray, g: np.ndarray, cols: np.ndarray, old_g: np.ndarray,
                res: float, budget: int) -> bool:
    """In one row, the cells whose squared distance ``d2`` was a grown column's parabola before
    (``old_g`` its value then, −1 for the columns that did not grow) get the lower envelope of the
    new column distances ``g`` anew, each by a search outward from the cell that stops once no
    farther column can be nearer; False (the row left partly redone, to be redone whole) when
    that takes more than ``budget`` steps.
    """
    w = d2.shape[0]
    nc = cols.shape[0]
    work = 0
    for u in range(w):
        cur = d2[u]
        stale = False
        for ci in range(nc):
            og = old_g[ci]
            if og >= 0 and (u - cols[ci]) * (u - cols[ci]) + og * og == cur:
                stale = True
                break
        if not stale:
            continue
        best = g[u] * g[u]
        k = 1
        while k * k < best and (u - k >= 0 or u + k < w):
            if u - k >= 0:
                best = min(best, k * k + g[u - k] * g[u - k])
            if u + k < w:
                best = min(best, k * k + g[u + k] * g[u + k])
            k += 1
        work += k
        if work > budget:
            return False
        if best != cur:
            d2[u] = best
            dist_m[u] = math.sqrt(float(best)) * res
    return True


@njit(cache=True)
def _update_distance_rows(occupied: np.ndarray, cols: np.ndarray, g: np.ndarray, d2: np.ndarray,
                          dist_m: np.ndarray, row_max: np.ndarray, rows: np.ndarray, infinity: int, res: float,
                          empty: bool) -> None:
    """Recompute the column distances ``g`` of ``cols``, then the squared distances ``d2`` and
    distances ``dist_m`` [m] of every row where a change of ``g`` can change them, marked in
    ``rows``; ``row_max`` holds each row's largest ``d2``.

    A column's parabola ``(u − c)² + g²`` of a row lies above the row's ``d2`` everywhere when
    ``g² > row_max`` (before the change, for a ``g`` that grew) or ``g² >= row_max`` (after, for one
    that fell): such a change leaves the row's lower envelope as it is, and the row is skipped.
    A row where ``g`` only fell takes the minimum with the changed columns' parabolas (the
    others' are in ``d2`` already) when they are few (``FELL_COLUMNS_MAX``: each costs a pass over
    the row); one where it grew somewhere, or with more changed columns, gets the whole row pass
    (one pass, the same values), and so does every row marked in ``rows`` on entry (forced).
    """
    h, w = occupied.shape
    nc = cols.shape[0]
    forced = rows.copy()
    grew = rows.copy()
    fell = np.zeros((h, nc), np.bool_)
    old_g = np.full((h, nc), -1, np.int64)      # a grown column's value before, where it counts
    col = np.empty(h, np.int64)
    for ci in range(nc):
        c = cols[ci]
        _column_cells(occupied, c, infinity, col)
        for r in range(h):
            v = col[r]
            old = g[r, c]
            if v != old:
                if v > old:
                    if empty or old * old <= row_max[r]:
                        grew[r] = True
                        rows[r] = True
                        old_g[r, ci] = old
                elif empty or v * v < row_max[r]:
                    fell[r, ci] = True
                    rows[r] = True
                g[r, c] = v
    s = np.empty(w, np.int64)
    t = np.empty(w, np.int64)
    for r in range(h):
        if not rows[r]:
            continue
        gr = g[r]
        few = not empty and nc <= FELL_COLUMNS_MAX and not forced[r]
        if few and grew[r] and not _regrow_row(d2[r], dist_m[r], gr, cols, old_g[r], res, 4 * w):
            few = False                          # too many cells to redo one by one: the whole row
        if few:
            for ci in range(nc):
                if not fell[r, ci]:
                    continue
                c = cols[ci]
                gc2 = gr[c] * gr[c]
                for u in range(max(c - infinity, 0), min(c + infinity + 1, w)):   # d2 <= infinity² beyond
                    v = (u - c) * (u - c) + gc2
                    if v < d2[r, u]:
                        d2[r, u] = v
                        dist_m[r, u] = math.sqrt(float(v)) * res
            top = 0
            for u in range(w):
                top = max(top, d2[r, u])
            row_max[r] = top
            continue
        q = _row_envelope(gr, 0, w, s, t)
        top = 0
        for u in range(w - 1, -1, -1):
            v = (u - s[q]) ** 2 + gr[s[q]] ** 2
            top = max(top, v)
            if empty:
                d2[r, u] = v
                dist_m[r, u] = math.inf
            elif v != d2[r, u]:                  # (values of an empty grid are never this small)
                d2[r, u] = v
                dist_m[r, u] = math.sqrt(float(v)) * res
            if u == t[q]:
                q -= 1
        row_max[r] = top


# ---- distances to costs: the one step from a distance field to the costmap codes --------------------

@dataclass(frozen=True)
class CellMarks:
    """Marked coarse cells (visited too often) as a separable lookup: fine cell (r, c) is marked
    when ``coarse[rows[r], cols[c]]``.
    """

    coarse: np.ndarray      # (CH, CW) bool
    rows: np.ndarray        # (H,) int64: the coarse row of each fine row
    cols: np.ndarray        # (W,) int64: the coarse column of each fine column

    def fine(self) -> np.ndarray:
        """The (H, W) mask of marked fine cells."""
        return self.coarse[self.rows[:, None], self.cols[None, :]]


def layer_costmap_numpy(distance_m: np.ndarray, occupied: np.ndarray, passing_distance_m: float,
                        soft_cost_distance_m: float, log_odds: np.ndarray | None = None,
                        free_threshold: float = 0.0, marks: CellMarks | None = None) -> np.ndarray:
    """:func:`layer_costmap` in numpy (its reference), with the same float32 arithmetic."""
    d = np.asarray(distance_m, np.float32)
    out = np.zeros(d.shape, np.int8)
    if log_odds is not None:
        out[:] = UNKNOWN
        out[np.asarray(log_odds, np.float32) < np.float32(free_threshold)] = FREE
    passing, soft_m = np.float32(passing_distance_m), np.float32(soft_cost_distance_m)
    if soft_cost_distance_m > 0.0:
        frac = (d - passing) / soft_m
        soft = (d >= passing) & (frac < 1.0)
        out[soft] = np.clip(np.ceil(SOFT_MAX * (1.0 - frac[soft])), 1, SOFT_MAX).astype(np.int8)
    if marks is not None:
        out[np.broadcast_to(marks.fine(), out.shape)] = VISITED
    out[d < passing] = VIRTUAL
    out[np.asarray(occupied, bool)] = LETHAL
    return out


def layer_costmap(distance_m: np.ndarray, occupied: np.ndarray, passing_distance_m: float,
                  soft_cost_distance_m: float, log_odds: np.ndarray | None = None,
                  free_threshold: float = 0.0, marks: CellMarks | None = None) -> np.ndarray:
    """The costmap codes (int8) of a distance field [m] (float32) and its occupied cells, in this
    order of precedence: −1 unknown, or 0 free where ``log_odds`` is below ``free_threshold``
    (without ``log_odds``: 0 everywhere); 1–97 soft cost decaying over ``soft_cost_distance_m`` [m]
    beyond the passing distance (0 = off); 98 where ``marks`` (every layer); 99 closer than
    ``passing_distance_m`` [m]; 100 ``occupied``.

    Arrays are ``(H, W)`` or ``(L, H, W)``: the 2-D map, the voxel map and the 3-D planner use this
    one step.  Compiled, one pass, float32 arithmetic (thresholds rounded to float32), cell for cell
    equal to :func:`layer_costmap_numpy`.
    """
    shape = np.shape(distance_m)
    h, w = shape[-2:]
    d = np.ascontiguousarray(distance_m, np.float32).reshape(-1, h, w)
    occ = np.ascontiguousarray(occupied, np.bool_).reshape(-1, h, w)
    lo = np.zeros((1, 1, 1), np.float32) if log_odds is None else \
        np.ascontiguousarray(log_odds, np.float32).reshape(-1, h, w)
    m = marks if marks is not None else CellMarks(np.zeros((1, 1), np.bool_), np.zeros(1, np.int64),
                                                  np.zeros(1, np.int64))
    out = _layer_costmap(d, occ, lo, log_odds is not None, np.float32(free_threshold), m.coarse,
                         np.ascontiguousarray(m.rows, np.int64), np.ascontiguousarray(m.cols, np.int64),
                         marks is not None, np.float32(passing_distance_m), np.float32(soft_cost_distance_m),
                         soft_cost_distance_m > 0.0)
    return out.reshape(shape)


@njit(cache=True)
def _layer_costmap(d: np.ndarray, occupied: np.ndarray, log_odds: np.ndarray, has_log_odds: bool, free: np.float32,
                   coarse: np.ndarray, rows: np.ndarray, cols: np.ndarray, marked: bool, passing: np.float32,
                   soft_m: np.float32, soft_on: bool) -> np.ndarray:
    """:func:`layer_costmap` cell by cell on (L, H, W) arrays, in its order of precedence."""
    nl, h, w = d.shape
    out = np.empty((nl, h, w), np.int8)
    one = np.float32(1.0)
    soft_max = np.float32(SOFT_MAX)
    for k in range(nl):
        for r in range(h):
            for c in range(w):
                v = FREE
                if has_log_odds and not log_odds[k, r, c] < free:
                    v = UNKNOWN
                dd = d[k, r, c]
                if soft_on:
                    frac = (dd - passing) / soft_m
                    if dd >= passing and frac < one:
                        v = min(max(math.ceil(soft_max * (one - frac)), 1), SOFT_MAX)
                if marked and coarse[rows[r], cols[c]]:
                    v = VISITED
                if dd < passing:
                    v = VIRTUAL
                if occupied[k, r, c]:
                    v = LETHAL
                out[k, r, c] = v
    return out
