"""The coarse layer over the whole mission and the global route on it (issue 26; no rclpy).

The planner's fine map is a window round the vehicle (:class:`uv_planning.grid.RollingGrid`); what
it saw outside the window is kept here, coarsely:

* :class:`CoarseLayer`: costmap codes (int8, ``interfaces.md``: −1 unknown … 100 sensed) of square
  coarse cells of ``cell_m`` on a fixed lattice, stored sparsely (:class:`uv_planning.tiles.SparseTiles`:
  a 2 km × 2 km area with a few obstacles costs a few tiles).  Each costmap window is written in:
  a coarse cell of which the window sees any cell takes the max of the codes it sees there (so a
  sensed wall or a visit mark anywhere in the block is kept); one the window sees nothing of keeps
  what it held when ``keep`` says so (the planner keeps the blocks that entered the window unseen)
  and is unknown otherwise.
* :func:`coarse_route`: A* (:func:`uv_planning.astar.plan_on_costmap`, the same fallbacks; its
  state kept only for the cells it reaches, so a box of millions of cells it crosses costs what it
  expands) over the coarse cells of a box round start and goal, within the scene's bounds: sensed
  (100) and visited (98) blocks impassable, unknown free (``unknown_cost``), the planning margin in
  coarse cells as the extra blocked mask; then the path is shortened where a straight line stays
  clear of the blocked cells, and resampled at one point per coarse cell.  A box too small (no
  path) is widened a few times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from uv_planning import astar as A
from uv_planning.grid import LETHAL, UNKNOWN, VISITED, GridSpec
from uv_planning.tiles import SparseTiles

TILE_CELLS = 64                 # coarse cells per tile side
BOX_MARGIN_M = 40.0             # the route's box reaches this far beyond start and goal [m] ...
BOX_MARGIN_FRACTION = 0.15      # ... or this fraction of their distance, whichever is more
BOX_WIDENINGS = 3               # times the box is widened (×3 margin) when it holds no path
MAX_BOX_CELLS = 16_000_000      # never a box of more coarse cells


class CoarseLayer:
    """Costmap codes of coarse cells of ``cell_m`` [m]; coarse cell (r, c) spans x in
    ``[origin_x + c·cell_m, …)``, y likewise (module docstring).
    """

    def __init__(self, cell_m: float, origin_x: float, origin_y: float) -> None:
        self.cell_m = float(cell_m)
        self.origin_x, self.origin_y = float(origin_x), float(origin_y)
        self.tiles = SparseTiles(2, TILE_CELLS, np.int8, UNKNOWN)

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the tiles."""
        return self.tiles.memory_bytes

    def cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(row, col) of the coarse cell holding (x, y) [m]."""
        return (int(math.floor((y_m - self.origin_y) / self.cell_m)),
                int(math.floor((x_m - self.origin_x) / self.cell_m)))

    def centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """World (x, y) [m] (N, 2) of coarse cell centres."""
        return np.stack([self.origin_x + (np.asarray(cols, float) + 0.5) * self.cell_m,
                         self.origin_y + (np.asarray(rows, float) + 0.5) * self.cell_m], axis=1)

    def factor(self, spec: GridSpec) -> int:
        """Fine cells of ``spec`` per coarse cell."""
        return max(int(round(self.cell_m / spec.resolution)), 1)

    def corner(self, spec: GridSpec) -> tuple[int, int] | None:
        """The coarse cell of the window's lower-left corner, or None when the window is not on the
        lattice (its corner not on a coarse cell's corner, or a resolution not dividing the cell).
        """
        k = self.factor(spec)
        if abs(k * spec.resolution - self.cell_m) > 1e-6 * self.cell_m:
            return None
        fr = (spec.origin_y - self.origin_y) / self.cell_m
        fc = (spec.origin_x - self.origin_x) / self.cell_m
        r, c = round(fr), round(fc)
        if abs(fr - r) > 1e-6 or abs(fc - c) > 1e-6:
            return None
        return int(r), int(c)

    def blocks(self, values: np.ndarray, spec: GridSpec) -> tuple[np.ndarray, np.ndarray]:
        """(the max code of each coarse block of the window, whether the window sees any cell of it):
        :func:`uv_planning.tiles.block_reduce`'s max (unknown the fill), in one compiled pass.
        """
        k = self.factor(spec)
        return _block_max(np.ascontiguousarray(values, np.int8), k)

    def write(self, values: np.ndarray, spec: GridSpec, keep: np.ndarray | None = None,
              blocks: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray | None:
        """Take a costmap window (values on ``spec``, on the lattice): every coarse block it sees
        replaced by the max of what it sees, a block it sees nothing of kept where ``keep`` (a bool
        mask of the window's blocks) and unknown elsewhere.  ``blocks``: :meth:`blocks` of it, when
        the caller has them.  The window's blocks as written, or None (a window off the lattice:
        nothing written).
        """
        lo = self.corner(spec)
        if lo is None:
            return None
        coarse, seen = blocks if blocks is not None else self.blocks(values, spec)
        if keep is not None:
            old = self.tiles.read(lo, coarse.shape)
            coarse = np.where(seen | ~keep, coarse, old)
        self.tiles.write(lo, coarse, 'set')
        return coarse

    def read(self, lo: tuple[int, int], shape: tuple[int, int]) -> np.ndarray:
        """The codes of the coarse cells of the box ``shape`` from ``lo`` (row, col)."""
        return self.tiles.read(lo, shape)


@dataclass(frozen=True)
class CoarseRoute:
    """A route on the coarse layer: points (N, 2) [m] from the start's coarse cell centre to the
    goal itself, about one coarse cell apart; its length [m]; the A* statistics.
    """

    points: np.ndarray
    length_m: float
    expansions: int
    box_cells: int
    ignored_visit_marks: bool = False


def coarse_route(layer: CoarseLayer, start_xy: tuple[float, float], goal_xy: tuple[float, float],
                 margin_m: float, config: A.AStarConfig,
                 bounds: tuple[float, float, float, float] | None = None) -> CoarseRoute:
    """The global route from ``start_xy`` to ``goal_xy`` [m] on the coarse layer (module docstring),
    keeping ``margin_m`` [m] (passing distance plus planning margin) from sensed blocks where it can,
    and within ``bounds`` (x_min, y_min, x_max, y_max) [m] when given (coarse cells whose centre is
    off them are impassable: the map ends there).

    Raises:
        PlanningError: A*'s typed failures on the widest box tried.
    """
    s, g = layer.cell(*start_xy), layer.cell(*goal_xy)
    dist_m = math.hypot(goal_xy[0] - start_xy[0], goal_xy[1] - start_xy[1])
    pad = int(math.ceil(max(BOX_MARGIN_M, BOX_MARGIN_FRACTION * dist_m) / layer.cell_m))
    cfg = replace(config, goal_tolerance_m=max(config.goal_tolerance_m, 1.5 * layer.cell_m))
    error = A.LastFailure()
    tried: tuple[tuple[int, int], tuple[int, int]] | None = None
    for _ in range(BOX_WIDENINGS + 1):
        lo = (min(s[0], g[0]) - pad, min(s[1], g[1]) - pad)
        shape = (abs(s[0] - g[0]) + 2 * pad + 1, abs(s[1] - g[1]) + 2 * pad + 1)
        if shape[0] * shape[1] > MAX_BOX_CELLS and error.error is not None:
            break
        box = clip_box(layer, lo, shape, (s, g), bounds, margin_m)
        if box != tried:                                # clipped to the bounds, a wider box may be the same
            tried = box
            try:
                return _route_in_box(layer, *box, s, g, goal_xy, margin_m, cfg, bounds)
            except (A.NoPath, A.GoalOccupied) as exc:
                error.keep(exc)
        pad *= 3
    error.raise_it()


def clip_box(layer: CoarseLayer, lo: tuple[int, int], shape: tuple[int, int],
             keep: tuple[tuple[int, int], ...], bounds: tuple[float, float, float, float] | None,
             margin_m: float) -> tuple[tuple[int, int], tuple[int, int]]:
    """The box (lo, shape) of coarse cells less what lies beyond ``bounds`` by more than the margin's
    reach (those cells are impassable, and no margin of theirs reaches a cell within the bounds: the
    route is the same), the cells ``keep`` (start, goal) always in it.
    """
    if bounds is None:
        return lo, shape
    k = int(math.ceil((margin_m + 0.5 * layer.cell_m) / layer.cell_m)) + 1
    r_lo, c_lo = layer.cell(bounds[0], bounds[1])
    r_hi, c_hi = layer.cell(bounds[2], bounds[3])
    r0 = max(lo[0], min([r_lo - k] + [p[0] for p in keep]))
    c0 = max(lo[1], min([c_lo - k] + [p[1] for p in keep]))
    r1 = min(lo[0] + shape[0] - 1, max([r_hi + k] + [p[0] for p in keep]))
    c1 = min(lo[1] + shape[1] - 1, max([c_hi + k] + [p[1] for p in keep]))
    return (r0, c0), (r1 - r0 + 1, c1 - c0 + 1)


def _route_in_box(layer: CoarseLayer, lo: tuple[int, int], shape: tuple[int, int], s: tuple[int, int],
                  g: tuple[int, int], goal_xy: tuple[float, float], margin_m: float,
                  cfg: A.AStarConfig, bounds: tuple[float, float, float, float] | None = None) -> CoarseRoute:
    """:func:`coarse_route` in one box."""
    codes = layer.read(lo, shape)
    costmap = np.zeros(shape, np.int8)
    costmap[codes == UNKNOWN] = UNKNOWN
    costmap[codes == VISITED] = VISITED
    costmap[codes == LETHAL] = LETHAL
    start, goal = (s[0] - lo[0], s[1] - lo[1]), (g[0] - lo[0], g[1] - lo[1])
    costmap[start] = 0                                  # the vehicle is there: not a wall
    lethal = costmap == LETHAL
    extra = None
    if lethal.any() and margin_m > 0.0:
        # block centres are up to half a cell nearer than the cells they hold
        extra = near_cells(lethal, (margin_m + 0.5 * layer.cell_m) / layer.cell_m)
    if bounds is not None:
        centres = layer.centres(np.arange(lo[0], lo[0] + shape[0]), np.full(shape[0], lo[1]))[:, 1]
        cols = layer.centres(np.full(shape[1], lo[0]), np.arange(lo[1], lo[1] + shape[1]))[:, 0]
        off = (((centres < bounds[1]) | (centres > bounds[3]))[:, None]
               | ((cols < bounds[0]) | (cols > bounds[2]))[None, :])
        off[start] = False
        costmap[off] = LETHAL                           # the map's end: no margin round it
        del off
    del codes, lethal                                   # the search's peak is its multipliers (8 bytes a cell)
    result = A.plan_on_costmap(costmap, start, goal, layer.cell_m, cfg, extra, sparse=True)
    blocked = costmap >= (VISITED if not result.ignored_visit_marks else LETHAL)
    if extra is not None and not result.ignored_extra_blocked:
        blocked = blocked | extra
    blocked[tuple(result.cells[0])] = False
    keep = _shortcut(blocked, result.cells.astype(np.int64))
    corners = result.cells[keep]
    pts = layer.centres(corners[:, 0] + lo[0], corners[:, 1] + lo[1])
    pts[-1] = goal_xy
    pts = resample(pts, layer.cell_m)
    return CoarseRoute(pts, A.path_length_m(pts), result.expansions, shape[0] * shape[1],
                       result.ignored_visit_marks)


def near_cells(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centre is nearer than ``radius_cells`` to the centre of a cell of ``mask``
    (2-D), stamped round each one: the cost follows the marked cells, not the box.
    """
    k = int(math.ceil(radius_cells))
    dr, dc = np.mgrid[-k:k + 1, -k:k + 1]
    disc = dr ** 2 + dc ** 2 < radius_cells ** 2
    out = np.zeros(mask.shape, bool)
    rows, cols = np.nonzero(mask)
    _stamp(out, rows.astype(np.int64), cols.astype(np.int64), dr[disc].astype(np.int64), dc[disc].astype(np.int64))
    return out


@njit(cache=True)
def _stamp(out: np.ndarray, rows: np.ndarray, cols: np.ndarray, dr: np.ndarray, dc: np.ndarray) -> None:
    """Mark ``out`` at every (row + dr, col + dc) on the grid."""
    h, w = out.shape
    for i in range(rows.shape[0]):
        for j in range(dr.shape[0]):
            r, c = rows[i] + dr[j], cols[i] + dc[j]
            if 0 <= r < h and 0 <= c < w:
                out[r, c] = True


@njit(cache=True)
def _block_max(values: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Max of each k × k block of int8 codes (a partial block at the high end from the cells it has;
    ``UNKNOWN`` is the smallest code), and whether any of its cells is known.
    """
    h, w = values.shape
    bh, bw = (h + k - 1) // k, (w + k - 1) // k
    out = np.full((bh, bw), UNKNOWN, np.int8)
    for br in range(bh):
        r1 = min((br + 1) * k, h)
        for bc in range(bw):
            c0, c1 = bc * k, min((bc + 1) * k, w)
            m = out[br, bc]
            for r in range(br * k, r1):
                row = values[r]
                for c in range(c0, c1):
                    if row[c] > m:
                        m = row[c]
            out[br, bc] = m
    return out, out != UNKNOWN


def resample(points: np.ndarray, step_m: float) -> np.ndarray:
    """The polyline (N, 2) with points at most ``step_m`` [m] apart (its corners kept)."""
    points = np.asarray(points, float)
    if len(points) < 2:
        return points[:1].copy()
    a, d = points[:-1], points[1:] - points[:-1]
    n = np.maximum(np.ceil(np.hypot(d[:, 0], d[:, 1]) / step_m).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(n)), n)                    # every new point's segment
    j = np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n) + 1
    t = (j / n[seg])[:, None]                                # 1/n .. n/n along each segment
    return np.concatenate([points[:1], a[seg] + d[seg] * t])


@njit(cache=True)
def _clear(blocked: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """No blocked cell under the segment between the centres of cells ``a`` and ``b`` (sampled at a
    quarter cell, and the cells either side of each diagonal crossing).
    """
    dr, dc = b[0] - a[0], b[1] - a[1]
    n = 4 * max(abs(dr), abs(dc)) + 1
    pr, pc = a[0], a[1]
    for i in range(n + 1):
        fr = a[0] + 0.5 + dr * i / n
        fc = a[1] + 0.5 + dc * i / n
        r, c = int(math.floor(fr)), int(math.floor(fc))
        if blocked[r, c] or (r != pr and c != pc and (blocked[pr, c] or blocked[r, pc])):
            return False
        pr, pc = r, c
    return True


@njit(cache=True)
def _shortcut(blocked: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Indices of the path's cells kept when each kept cell is joined by a straight clear line to the
    farthest later cell it sees (greedy string pulling); first and last kept.
    """
    n = cells.shape[0]
    keep = [0]
    i = 0
    while i < n - 1:
        j = i + 1
        k = i + 2
        while k < n and _clear(blocked, cells[i], cells[k]):
            j = k
            k += 1
        keep.append(j)
        i = j
    return np.array(keep, np.int64)
