"""A* on the voxel costmap (the paper's A*, section III.B, eq. 10, in three dimensions; no rclpy).

The search is :mod:`uv_planning.astar`'s, on voxels: 26 neighbours, the open list a binary heap
with lazy deletion, the goal final when taken from the open list, g and parents in a reusable
:class:`AStar3DWorkspace` with generation stamps.  Voxels are ``(k, row, col)`` of a
:class:`uv_planning.voxel.VoxelSpec` (k is depth, positive down).

Step costs are **exact floats**, in voxel edges: a move of (dk, dr, dc) ∈ {−1, 0, 1}³ costs
``sqrt(dc² + dr² + (w·dk)²)`` × the multiplier of the voxel entered, where ``w`` is
``vertical_weight`` (the vertical thruster is weaker, so a vertical metre costs ``w`` horizontal
ones).  With ``w = 1`` that is 1, √2, √3: g × resolution is then the path's length [m] along voxel
centres, comparable with any continuous planner (integer 10/14/17 would make it 0.1–0.3 % off and
would not take a real ``w``).

Heuristics ``h`` (eq. 10), in the same units:

* ``octile``: the exact cost on an empty 26-connected grid of these step costs — as many moves
  along all three axes as the smallest demand allows, then along two, then one:
  with horizontal demands a ≥ b and vertical c, ``c·√(2+w²) + (b−c)·√2 + (a−b)`` for c ≤ b,
  ``b·√(2+w²) + (c−b)·√(1+w²) + (a−c)`` for b < c ≤ a, ``b·√(2+w²) + (a−b)·√(1+w²) + (c−a)·w``
  beyond.  Admissible and consistent (a graph distance).  The default.
* ``euclidean``: ``sqrt(dc² + dr² + (w·dk)²)``: admissible as is (every step costs exactly its
  weighted length).
* ``paper``: the paper's 10 × Manhattan generalised, ``|dc| + |dr| + w·|dk|``: overestimates
  diagonal moves, not admissible; expands far fewer voxels.
* ``dijkstra``: h = 0.

Admissibility needs every multiplier ≥ 1; the search scales h by ``heuristic_scale`` (the least
multiplier, when ``unknown_cost`` < 1).  The costmap (``/costmap`` codes on voxels) becomes
multipliers as in 2-D: free 1, soft v → 1 + ``soft_cost_weight``·v/97, unknown ``unknown_cost``
(unknown counts as free), sensed/virtual/visited impassable.  Depth limits: every layer whose centre
is shallower than ``min_depth_m`` or deeper than ``max_depth_m`` is impassable; the seabed is
sensed voxels with their virtual band like any obstacle.  A move may not cut past an impassable
voxel in the 2×2(×2) box it spans unless ``allow_corner_cutting``.

Failures are :mod:`uv_planning.astar`'s typed exceptions: :class:`StartOccupied`,
:class:`GoalOccupied`, :class:`NoPath`, :class:`Timeout` (the expansion budget: deterministic, so
a replay replans alike).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from uv_common.config import setting
from uv_planning.astar import (
    GOAL_TOLERANCE_M,
    GoalOccupied,
    NoPath,
    PlanningError,
    StartOccupied,
    Timeout,
    plan_with_fallbacks,
    same_setting,
)
from uv_planning.astar_kernel import HEURISTICS, VOXEL_KINDS, run_search, trace, voxel_heuristic, voxel_moves
from uv_planning.grid import SOFT_MAX, UNKNOWN, VIRTUAL, VISITED
from uv_planning.voxel import VoxelSpec, _dda

__all__ = ['HEURISTICS', 'AStar3DConfig', 'AStar3DWorkspace', 'PlanResult3D', 'astar3d', 'heuristic_cost3d',
           'step_multipliers3d', 'block_where', 'plan_on_costmap3d', 'path_cost3d', 'path_length3d_m',
           'cells_to_world', 'shortcut3d', 'PlanningError', 'StartOccupied', 'GoalOccupied', 'NoPath', 'Timeout']

IMPASSABLE = np.inf


@dataclass
class AStar3DConfig:
    """Parameters of :func:`plan_on_costmap3d` (distances [m], weights dimensionless;
    ``goal_tolerance_m``: the radius [m] searched for a passable goal voxel, which the navigator sets
    to its goal tolerance).
    """

    heuristic: str = same_setting('heuristic')
    vertical_weight: float = setting(2.0, '3-D: a vertical metre costs this many horizontal ones', 0.1, 100.0)
    allow_corner_cutting: bool = same_setting('allow_corner_cutting')
    unknown_cost: float = same_setting('unknown_cost')
    soft_cost_weight: float = same_setting('soft_cost_weight')
    escape_penalty: float = same_setting('escape_penalty')
    goal_tolerance_m: float = GOAL_TOLERANCE_M
    max_expansions: int = same_setting('max_expansions')
    min_depth_m: float = setting(1.0, '3-D: paths stay at least this deep [m]', 0.0, 11000.0)
    max_depth_m: float = math.inf

    def __post_init__(self) -> None:
        """Refuse what would fail later, at planning time.

        Raises:
            ValueError: unknown heuristic.
        """
        _check_heuristic(self.heuristic)


@dataclass
class PlanResult3D:
    """A path of voxels (N, 3) = (k, row, col) from start to goal, its cost and statistics.

    ``cost`` is in voxel edges (× resolution: the weighted length [m]).
    """

    cells: np.ndarray
    cost: float
    expansions: int
    goal_cell: tuple[int, int, int]
    ignored_visit_marks: bool = False
    ignored_extra_blocked: bool = False
    escaped_start: bool = False


# --------------------------------------------------------------------------------------------
# The search: uv_planning.astar_kernel's, with the 26 moves of the voxel grid
# --------------------------------------------------------------------------------------------


def heuristic_cost3d(dk: int, dr: int, dc: int, kind: int, w: float) -> float:
    """H of eq. (10) in 3-D for a voxel (dk, dr, dc) from the goal, vertical weight ``w`` (the kernel's)."""
    return voxel_heuristic(dk, dr, dc, kind, w)


class AStar3DWorkspace:
    """Buffers of one voxel-grid shape, kept between searches (the planner replans on one map).

    ``mult`` is float32 (``inf`` impassable), g float64, parents and stamps int32: 20 bytes per
    (padded) voxel.  A fresh workspace per call gives the same paths.  Not thread-safe.
    """

    def __init__(self) -> None:
        self.shape: tuple[int, int, int] | None = None
        self.heap = np.empty(1 << 16, np.int64)
        self._generation = 0
        self._moves_for: float | None = None

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the buffers."""
        if self.shape is None:
            return int(self.heap.nbytes)
        return int(self.padded.nbytes + self.g.nbytes + self.parent.nbytes + self.stamp.nbytes
                   + self.heap.nbytes)

    def prepare(self, shape: tuple[int, int, int]) -> np.ndarray:
        """Buffers for ``shape`` (nz, ny, nx); returns the multiplier grid's interior view to fill."""
        nz, ny, nx = shape
        if self.shape != tuple(shape) or self._generation >= np.iinfo(np.int32).max - 2:
            self.shape = (nz, ny, nx)
            self.padded = np.full((nz + 2, ny + 2, nx + 2), IMPASSABLE, np.float32)
            n = self.padded.size
            self.g = np.empty(n)
            self.parent = np.empty(n, np.int32)
            self.stamp = np.zeros(n, np.int32)
            self._generation = 0
            self._moves_for = None
        return self.padded[1:-1, 1:-1, 1:-1]

    def moves(self, vertical_weight: float) -> tuple[np.ndarray, ...]:
        """The neighbour table of this grid and vertical weight (kept while they stay)."""
        if self._moves_for != vertical_weight:
            nz, ny, nx = self.shape
            self._moves = voxel_moves(ny + 2, nx + 2, float(vertical_weight))
            self._moves_for = vertical_weight
        return self._moves

    def next_generation(self) -> int:
        """Stamp of a new search."""
        self._generation += 2
        return self._generation

    @property
    def generation(self) -> int:
        """The stamp of the last search (it grows with each one; it restarts when the buffers do)."""
        return self._generation

    def closed(self, cells: np.ndarray) -> np.ndarray:
        """True for the voxels (N, 3) = (k, row, col) the last search closed: reached from its start
        at their cost (after a NoPath: every voxel reachable from the start under its multipliers).
        """
        cells = np.asarray(cells, np.int64).reshape(-1, 3)
        if self.shape is None or not len(cells):
            return np.zeros(len(cells), bool)
        _, ny, nx = self.shape
        flat = ((cells[:, 0] + 1) * (ny + 2) + cells[:, 1] + 1) * (nx + 2) + cells[:, 2] + 1
        return self.stamp[flat] == self._generation + 1


def _check_heuristic(heuristic: str) -> int:
    if heuristic not in HEURISTICS:
        raise ValueError(f'unknown heuristic {heuristic!r}; expected one of {sorted(HEURISTICS)}')
    return HEURISTICS[heuristic]


def _search(ws: AStar3DWorkspace, start: tuple[int, int, int], goal: tuple[int, int, int],
            heuristic: str, vertical_weight: float, heuristic_scale: float,
            allow_corner_cutting: bool, max_expansions: int) -> PlanResult3D:
    """A* on the multipliers already in ``ws`` (``ws.prepare`` filled)."""
    kind = _check_heuristic(heuristic)
    nz, ny, nx = ws.shape
    py, px = ny + 2, nx + 2

    def flat(v: tuple[int, int, int]) -> int:
        return ((v[0] + 1) * py + v[1] + 1) * px + v[2] + 1
    s, g = flat(start), flat(goal)
    status, cost, expansions, ws.heap = run_search(
        ws.padded.ravel(), py, px, *ws.moves(vertical_weight), ws.g, ws.parent, ws.stamp, ws.next_generation(),
        ws.heap, s, g, kind + VOXEL_KINDS, float(vertical_weight), float(heuristic_scale), allow_corner_cutting,
        int(max_expansions))
    if status == 1:
        raise NoPath(f'no path from {start} to {goal} ({expansions} voxels expanded)')
    if status == 2:
        raise Timeout(f'expansion budget of {max_expansions} spent before reaching {goal}')
    path = trace(ws.parent, g)
    cells = np.stack([path // (py * px) - 1, (path // px) % py - 1, path % px - 1], axis=1)
    return PlanResult3D(cells=cells, cost=float(cost), expansions=int(expansions),
                        goal_cell=(int(goal[0]), int(goal[1]), int(goal[2])))


def _check_cells(shape: tuple[int, int, int], start: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
    for name, v, exc in (('start', start, StartOccupied), ('goal', goal, GoalOccupied)):
        if len(v) != 3 or not all(0 <= int(a) < n for a, n in zip(v, shape)):
            raise exc(f'{name} voxel {tuple(v)} is off the {shape[0]}×{shape[1]}×{shape[2]} grid')


def astar3d(step_mult: np.ndarray, start: tuple[int, int, int], goal: tuple[int, int, int],
            heuristic: str = 'octile', vertical_weight: float = 1.0, allow_corner_cutting: bool = False,
            max_expansions: int = 20_000_000, workspace: AStar3DWorkspace | None = None,
            heuristic_scale: float = 1.0) -> PlanResult3D:
    """A* between two voxels (k, row, col) of a multiplier grid (nz, ny, nx) (``inf`` impassable).

    The start may be impassable (it is left, never entered).  ``heuristic_scale``: multiply h by the
    least multiplier when some are below 1, to keep it admissible.

    Raises:
        StartOccupied / GoalOccupied: off the grid, or the goal impassable.
        NoPath, Timeout: as the search ends.
    """
    step_mult = np.asarray(step_mult)
    _check_cells(step_mult.shape, start, goal)
    if not np.isfinite(step_mult[tuple(goal)]):
        raise GoalOccupied(f'goal voxel {tuple(goal)} is impassable')
    ws = workspace if workspace is not None else AStar3DWorkspace()
    ws.prepare(step_mult.shape)[...] = step_mult
    return _search(ws, tuple(start), tuple(goal), heuristic, vertical_weight, heuristic_scale,
                   allow_corner_cutting, max_expansions)


# --------------------------------------------------------------------------------------------
# The costmap around it
# --------------------------------------------------------------------------------------------

def _lut(config: AStar3DConfig, visit_marks_block: bool) -> np.ndarray:
    """Multiplier of each int8 costmap value, indexed by its uint8 bit pattern."""
    v = np.arange(256).astype(np.uint8).view(np.int8).astype(np.int16)
    lut = np.ones(256, np.float32)
    soft = (v > 0) & (v < VISITED)
    lut[soft] = 1.0 + config.soft_cost_weight * np.minimum(v[soft], SOFT_MAX) / 97.0
    lut[v == UNKNOWN] = config.unknown_cost
    lut[v >= (VISITED if visit_marks_block else VIRTUAL)] = IMPASSABLE
    return lut


def _depth_limited_layers(spec: VoxelSpec, config: AStar3DConfig) -> np.ndarray:
    """Mask (nz,) of the layers outside [min_depth_m, max_depth_m] (by their centre's depth)."""
    d = spec.layer_depth(np.arange(spec.nz))
    return (d < config.min_depth_m) | (d > config.max_depth_m)


def step_multipliers3d(costmap3d: np.ndarray, spec: VoxelSpec, config: AStar3DConfig,
                       visit_marks_block: bool = True, out: np.ndarray | None = None) -> np.ndarray:
    """Per-voxel step-cost multipliers (float32, ``inf`` impassable) from ``/costmap`` codes.

    With the depth limits (module docstring); written into ``out`` when given.
    """
    if costmap3d.shape != spec.shape:
        raise ValueError(f'costmap shape {costmap3d.shape} is not the spec\'s {spec.shape}')
    lut = _lut(config, visit_marks_block)
    idx = np.ascontiguousarray(costmap3d, np.int8).view(np.uint8)
    if out is None:
        out = np.empty(spec.shape, np.float32)
    _lut_fill(idx, lut, _depth_limited_layers(spec, config), out)
    return out


@njit(cache=True)
def _lut_fill(codes: np.ndarray, lut: np.ndarray, layer_blocked: np.ndarray, out: np.ndarray) -> None:
    """``out = lut[codes]`` (any strides), the ``layer_blocked`` layers impassable: one pass, no
    temporary (7× numpy's fancy indexing on the 3.2 M voxels of a 50 m window).
    """
    nz, ny, nx = codes.shape
    for k in range(nz):
        if layer_blocked[k]:
            out[k, :, :] = IMPASSABLE
            continue
        for r in range(ny):
            for c in range(nx):
                out[k, r, c] = lut[codes[k, r, c]]


@njit(cache=True)
def _block_where(mult: np.ndarray, mask: np.ndarray) -> None:
    """``mult[mask] = inf`` for (nz, ny, nx) grids of any strides (one pass, no index arrays)."""
    nz, ny, nx = mult.shape
    for k in range(nz):
        for r in range(ny):
            for c in range(nx):
                if mask[k, r, c]:
                    mult[k, r, c] = IMPASSABLE


def block_where(mult: np.ndarray, mask: np.ndarray) -> None:
    """Voxels of ``mask`` impassable in the multiplier grid ``mult`` (``mult[mask] = inf``)."""
    if mult.shape != mask.shape:
        raise ValueError(f'mask shape {mask.shape} is not the grid\'s {mult.shape}')
    _block_where(mult, mask)


def plan_on_costmap3d(costmap3d: np.ndarray, start: tuple[int, int, int], goal: tuple[int, int, int],
                      spec: VoxelSpec, config: AStar3DConfig, extra_blocked: np.ndarray | None = None,
                      workspace: AStar3DWorkspace | None = None) -> PlanResult3D:
    """Plan from ``start`` to ``goal`` voxels (k, row, col) on a 3-D ``/costmap`` (int8, spec.shape).

    As :func:`uv_planning.astar.plan_on_costmap`, in voxels:

    * start on a sensed voxel: StartOccupied; start on a virtual obstacle, a visited mark, an
      ``extra_blocked`` voxel or outside the depth limits (the vehicle drifted there, or is at the
      surface): the 26-connected patch of such voxels around it is passable at ``escape_penalty``
      × cost, so the path leaves it by the cheapest way out;
    * ``extra_blocked`` (a mask, e.g. a margin beyond the passing distance) is impassable unless
      that leaves no path;
    * goal impassable: the nearest passable voxel within ``goal_tolerance_m``, else GoalOccupied;
    * visited marks that leave no path are ignored.
    """
    shape = spec.shape
    if costmap3d.shape != shape:
        raise ValueError(f'costmap shape {costmap3d.shape} is not the spec\'s {shape}')
    start, goal = tuple(int(a) for a in start), tuple(int(a) for a in goal)
    _check_cells(shape, start, goal)
    if costmap3d[start] > VIRTUAL:
        raise StartOccupied(f'start voxel {start} is a sensed obstacle')
    _check_heuristic(config.heuristic)
    ws = workspace if workspace is not None else AStar3DWorkspace()
    h_scale = min(1.0, config.unknown_cost)
    return plan_with_fallbacks(
        costmap3d, start, goal, extra_blocked, config.escape_penalty, config.goal_tolerance_m,
        int(config.goal_tolerance_m / spec.resolution),
        lambda marks_block: step_multipliers3d(costmap3d, spec, config, marks_block, out=ws.prepare(shape)),
        lambda mult, target, escaped: _search(ws, start, target, config.heuristic, config.vertical_weight,
                                              min(h_scale, config.escape_penalty) if escaped else h_scale,
                                              config.allow_corner_cutting, config.max_expansions),
        word='voxel', block=block_where)


def path_cost3d(step_mult: np.ndarray, cells: np.ndarray, vertical_weight: float = 1.0) -> float:
    """Cost of a voxel path (N, 3) under a multiplier grid, in the units of A*'s g."""
    if len(cells) < 2:
        return 0.0
    d = np.diff(cells, axis=0).astype(float)
    base = np.sqrt(d[:, 1] ** 2 + d[:, 2] ** 2 + (vertical_weight * d[:, 0]) ** 2)
    return float((base * step_mult[cells[1:, 0], cells[1:, 1], cells[1:, 2]]).sum())


@njit(cache=True)
def _line_of_sight(mult: np.ndarray, a: np.ndarray, b: np.ndarray, buf: np.ndarray) -> bool:
    nz, ny, nx = mult.shape
    p0 = np.empty(3)
    p1 = np.empty(3)
    for i in range(3):
        p0[i] = a[i] + 0.5
        p1[i] = b[i] + 0.5
    m = _dda(p0, p1, nz, ny, nx, buf)
    flat = mult.ravel()
    for j in range(m):
        if flat[buf[j]] == np.inf:
            return False
    return True


@njit(cache=True)
def _shortcut(mult: np.ndarray, cells: np.ndarray) -> np.ndarray:
    n = cells.shape[0]
    keep = np.empty(n, np.int64)
    keep[0] = 0
    count = 1
    buf = np.empty(mult.shape[0] + mult.shape[1] + mult.shape[2] + 4, np.int64)
    anchor = 0
    while anchor < n - 1:
        j = n - 1
        while j > anchor + 1 and not _line_of_sight(mult, cells[anchor], cells[j], buf):
            j -= 1
        keep[count] = j
        count += 1
        anchor = j
    return keep[:count]


def shortcut3d(step_mult: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Waypoints (M, 3) ⊆ ``cells`` (N, 3): from each kept voxel, the farthest later one in line of sight.

    Line of sight: every voxel the segment between the two centres touches (3-D DDA) is passable,
    so the polyline through the kept centres crosses only passable voxels and is never longer than
    the voxel path.  It looks at passability only (soft costs and the vertical weight are not
    re-weighed): a smoother path for display and following, not a cheaper one in A*'s metric.
    """
    cells = np.ascontiguousarray(cells, np.int64)
    if len(cells) < 3:
        return cells.copy()
    mult = np.ascontiguousarray(step_mult)
    return cells[_shortcut(mult, cells)]


def cells_to_world(spec: VoxelSpec, cells: np.ndarray) -> np.ndarray:
    """``map`` points (N, 3) = (x, y, z = −depth) [m] of voxel centres (N, 3) = (k, row, col)."""
    x, y, z = spec.voxel_to_world(cells[:, 0], cells[:, 1], cells[:, 2])
    return np.stack([x, y, z], axis=1)


def path_length3d_m(points_xyz: np.ndarray) -> float:
    """Length [m] of a 3-D polyline (N, 3)."""
    if len(points_xyz) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points_xyz, axis=0), axis=1).sum())
