"""A* on the costmap, as the paper writes it (section III.B, eq. 10) and as it should be.

No rclpy here.  The search is the paper's: an "open" list ordered by f = g + h (eq. 10), a
"closed" list, the 8 neighbours of the current cell, a straight step costing 10 and a diagonal one
14, and a parent recorded for every cell so the path can be read back.  Two details differ from the
letter of the text, on purpose:

* the search stops when the goal is *taken from* the open list, not when it first *enters* it
  (step 2d): only then is its g final, so the path is the cheapest one for an admissible h;
* the open list is a binary heap with lazy deletion rather than a list scanned for the minimum.

Heuristics (``h`` in eq. 10), all in the same units as g:

* ``paper``: 10 × Manhattan distance, as written.  It overestimates diagonal moves (a diagonal step
  costs 14 but lowers h by 20), so it is not admissible and its paths are not always the shortest;
  it expands far fewer cells.
* ``octile``: 10·max(dx, dy) + 4·min(dx, dy), the exact cost on an empty 10/14 grid: admissible and
  consistent.  The default.
* ``euclidean``: straight-line distance scaled by 14/(10√2) ≈ 0.99 so that it never exceeds the
  14-per-diagonal cost (unscaled, it would overestimate pure diagonals by 1 %).
* ``dijkstra``: h = 0.

The costmap (``interfaces.md``) becomes a per-cell multiplier of the step cost into that cell:
free 1, soft cost v ∈ 1…97 → 1 + ``soft_cost_weight`` · v / 97, unknown ``unknown_cost``; sensed,
virtual and visited cells (100, 99, 98) are impassable, and so is everything off the grid.  A
diagonal step may not cut the corner of an impassable cell unless ``allow_corner_cutting``.

Failures are exceptions, never a one-point path: :class:`StartOccupied`, :class:`GoalOccupied`,
:class:`NoPath`, :class:`Timeout`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NoReturn, TypeVar

import numpy as np
from numba import njit

from uv_common.config import setting
from uv_planning.astar_kernel import (
    DIAGONAL_COST,
    GRID_STEPS,
    HEURISTICS,
    STRAIGHT_COST,
    grid_moves,
    run_search,
    sparse_search,
    trace,
)
from uv_planning.grid import LETHAL, UNKNOWN, VIRTUAL, VISITED

IMPASSABLE = np.inf
R = TypeVar('R')


class PlanningError(Exception):
    """Base of the typed planning failures."""


class StartOccupied(PlanningError):
    """The start cell is a sensed obstacle (or off the grid)."""


class GoalOccupied(PlanningError):
    """The goal and every cell within the goal tolerance are impassable (or off the grid)."""


class GoalRefused(PlanningError):
    """A goal the system cannot honour: not finite, outside the map, or beyond the depth limits."""


class NoPath(PlanningError):
    """The open list emptied before the goal was reached."""


class Timeout(PlanningError):
    """The expansion budget ran out."""


class LastFailure:
    """The last of several attempts' typed failures, kept without its traceback and raised once.

    An exception kept past its ``except`` block (``error = exc``) makes a reference cycle: the
    exception → its traceback → the frame → the local → the exception.  The cycle holds every frame
    of the failed search, and so its arrays (a window's step multipliers and masks: megabytes), until
    the cyclic collector runs, which a long spin seldom does (``uv_sim.tools.runner`` raises its
    thresholds): on ``field_56x140`` in one process that held hundreds of MB (README, "Long
    missions").  Kept here, the failure holds no frame; raised, no local of a frame holds it, so it
    is freed by its reference count once handled.
    """

    __slots__ = ('error',)

    def __init__(self) -> None:
        self.error: PlanningError | None = None

    def keep(self, exc: PlanningError) -> None:
        """Keep ``exc`` (the latest failure) without its traceback."""
        self.error = exc.with_traceback(None)

    def raise_it(self) -> NoReturn:
        """Raise the kept failure (one must be kept)."""
        error, self.error = self.error, None
        assert error is not None
        try:
            raise error
        finally:
            del error


#: The goal tolerance [m]: the navigator's parameter (its one home of range and description) and the
#: radius the A* configurations search for a passable goal cell, which the navigator sets to it.
GOAL_TOLERANCE_M = 0.5


@dataclass
class AStarConfig:
    """Parameters of :func:`plan_on_costmap` (``goal_tolerance_m``: the radius [m] searched for a
    passable goal cell; the navigator sets it to its goal tolerance).
    """

    heuristic: str = setting('octile', 'A* heuristic', choices=tuple(HEURISTICS))
    allow_corner_cutting: bool = setting(False, 'let diagonal steps cut the corner of a blocked cell')
    unknown_cost: float = setting(1.0, 'step-cost multiplier of unknown cells (1 = free)', 1.0, 100.0)
    soft_cost_weight: float = setting(5.0, 'step-cost multiplier added at soft cost 97', 0.0, 100.0)
    escape_penalty: float = setting(50.0, 'step-cost multiplier inside a virtual obstacle when the vehicle '
                                    'must leave it', 1.0, 1e6)
    goal_tolerance_m: float = GOAL_TOLERANCE_M
    max_expansions: int = setting(5_000_000, 'A* expansion budget (then Timeout)', 1, 2**31 - 1)

    def __post_init__(self) -> None:
        """Refuse what would fail later, at planning time.

        Raises:
            ValueError: unknown heuristic.
        """
        if self.heuristic not in HEURISTICS:
            raise ValueError(f'heuristic {self.heuristic!r} is not one of {sorted(HEURISTICS)}')


def same_setting(name: str) -> Any:
    """A fresh dataclass field with :class:`AStarConfig`'s default and setting of ``name``: the 3-D
    A* shares these parameters, written once here.
    """
    f = {f.name: f for f in dataclasses.fields(AStarConfig)}[name]
    return dataclasses.field(default=f.default, metadata=f.metadata)


@dataclass
class PlanResult:
    """A path of cells (N, 2) = (row, col) from start to goal, its cost and search statistics."""

    cells: np.ndarray
    cost: float
    expansions: int
    goal_cell: tuple[int, int]
    ignored_visit_marks: bool = False
    ignored_extra_blocked: bool = False
    escaped_start: bool = False


# --------------------------------------------------------------------------------------------
# The search: uv_planning.astar_kernel's, with the 8 moves of the 10/14 grid
# --------------------------------------------------------------------------------------------

class AStarWorkspace:
    """Buffers of one grid shape, kept between searches (the planner replans on one map).

    Reusing them saves allocating and faulting in ~20 bytes per cell on every plan; a fresh
    workspace per call gives the same paths.  Not thread-safe: one per planner.
    """

    def __init__(self) -> None:
        self.shape: tuple[int, int] | None = None
        self.heap = np.empty(1 << 14, np.int64)
        self._generation = 0

    def prepare(self, step_mult: np.ndarray) -> int:
        """Copy ``step_mult`` inside the impassable border; return this search's generation."""
        h, w = step_mult.shape
        if self.shape != (h, w) or self._generation >= np.iinfo(np.int32).max - 2:
            self.shape = (h, w)
            self.padded = np.full((h + 2, w + 2), IMPASSABLE)
            n = (h + 2) * (w + 2)
            self.g = np.empty(n)
            self.parent = np.empty(n, np.int32)
            self.stamp = np.zeros(n, np.int32)
            self.moves = grid_moves(w + 2)
            self._generation = 0
        self.padded[1:-1, 1:-1] = step_mult
        self._generation += 2
        return self._generation


def astar(step_mult: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
          heuristic: str = 'octile', allow_corner_cutting: bool = False,
          max_expansions: int = 5_000_000, workspace: AStarWorkspace | None = None,
          sparse: bool = False) -> PlanResult:
    """A* between two cells of a multiplier grid (``inf`` impassable).  ``sparse``: g and the parents
    kept only for the cells reached (:func:`uv_planning.astar_kernel.sparse_search`: the same path,
    cost and expansions), not in a workspace over the grid (24 bytes a cell): for a large grid that
    a search crosses touching few of its cells (the coarse route over a mission).

    Raises:
        StartOccupied / GoalOccupied: the cell is off the grid or impassable.
        NoPath, Timeout: as the search ends.
    """
    h, w = step_mult.shape
    for name, (r, c), exc in (('start', start, StartOccupied), ('goal', goal, GoalOccupied)):
        if not (0 <= r < h and 0 <= c < w):
            raise exc(f'{name} cell ({r}, {c}) is off the {h}×{w} grid')
        if not np.isfinite(step_mult[r, c]) and name == 'goal':
            raise exc(f'{name} cell ({r}, {c}) is impassable')
    if heuristic not in HEURISTICS:
        raise ValueError(f'unknown heuristic {heuristic!r}; expected one of {sorted(HEURISTICS)}')
    if sparse:
        status, cost, expansions, flat, _ = sparse_search(
            step_mult, start[0] * w + start[1], goal[0] * w + goal[1], HEURISTICS[heuristic],
            allow_corner_cutting, max_expansions, GRID_STEPS)
        _raise_status(status, start, goal, expansions, max_expansions)
        return PlanResult(cells=np.stack([flat // w, flat % w], axis=1), cost=float(cost),
                          expansions=int(expansions), goal_cell=(int(goal[0]), int(goal[1])))
    ws = workspace if workspace is not None else AStarWorkspace()
    generation = ws.prepare(step_mult)
    pw = w + 2
    s, g = (start[0] + 1) * pw + start[1] + 1, (goal[0] + 1) * pw + goal[1] + 1
    status, cost, expansions, ws.heap = run_search(
        ws.padded.ravel(), h + 2, pw, *ws.moves, ws.g, ws.parent, ws.stamp, generation, ws.heap, s, g,
        HEURISTICS[heuristic], 1.0, 1.0, allow_corner_cutting, max_expansions)
    _raise_status(status, start, goal, expansions, max_expansions)
    flat = trace(ws.parent, g)
    return PlanResult(cells=np.stack([flat // pw - 1, flat % pw - 1], axis=1), cost=float(cost),
                      expansions=int(expansions), goal_cell=(int(goal[0]), int(goal[1])))


def _raise_status(status: int, start: tuple[int, int], goal: tuple[int, int], expansions: int,
                  max_expansions: int) -> None:
    """The search's end as the typed failure (status 1 no path, 2 the budget), or nothing (found)."""
    if status == 1:
        raise NoPath(f'no path from {start} to {goal} ({expansions} cells expanded)')
    if status == 2:
        raise Timeout(f'expansion budget of {max_expansions} spent before reaching {goal}')


# --------------------------------------------------------------------------------------------
# The costmap around it
# --------------------------------------------------------------------------------------------

def step_multipliers(costmap: np.ndarray, config: AStarConfig, visit_marks_block: bool = True,
                     dtype: type = np.float64) -> np.ndarray:
    """Per-cell step-cost multiplier from costmap values (see the module docstring), as ``dtype``:
    one compiled pass over int8 codes, the same floats as :func:`step_multipliers_numpy`.
    """
    costmap = np.asarray(costmap)
    if costmap.dtype != np.int8:
        return step_multipliers_numpy(costmap, config, visit_marks_block, dtype)
    flat = np.ascontiguousarray(costmap).reshape(-1)
    out = np.empty(flat.shape[0], dtype)
    _step_multipliers(flat, float(config.soft_cost_weight), float(config.unknown_cost),
                      VISITED if visit_marks_block else VIRTUAL, out)
    return out.reshape(costmap.shape)


@njit(cache=True)
def _step_multipliers(codes: np.ndarray, weight: float, unknown_cost: float, blocked_from: int,
                      out: np.ndarray) -> None:
    """:func:`step_multipliers_numpy`'s assignments cell by cell, in its order of precedence, into
    ``out`` (a value is rounded to ``out``'s dtype once, as numpy's assignment does).
    """
    for i in range(codes.shape[0]):
        c = np.int16(codes[i])
        v = 1.0
        if c > 0 and c < VISITED:
            v = 1.0 + weight * float(c) / 97.0
        if c == UNKNOWN:
            v = unknown_cost
        if c >= blocked_from:
            v = IMPASSABLE
        out[i] = v


def step_multipliers_numpy(costmap: np.ndarray, config: AStarConfig, visit_marks_block: bool = True,
                           dtype: type = np.float64) -> np.ndarray:
    """:func:`step_multipliers` in numpy (its reference)."""
    c = costmap.astype(np.int16)
    mult = np.ones(c.shape, dtype)
    soft = (c > 0) & (c < VISITED)
    mult[soft] = 1.0 + config.soft_cost_weight * c[soft] / 97.0
    mult[c == UNKNOWN] = config.unknown_cost
    mult[c >= (VISITED if visit_marks_block else VIRTUAL)] = IMPASSABLE
    return mult


def escape_region(blocked: np.ndarray, start: tuple[int, ...]) -> np.ndarray:
    """The patch of blocked (but not sensed) cells holding the start, connected through faces, edges
    and corners (8-connected on a grid, 26 on voxels).
    """
    from scipy import ndimage  # here, not at the top: it adds ~0.25 s to the first plan
    labels, _ = ndimage.label(blocked, structure=np.ones((3,) * blocked.ndim))
    return labels == labels[start]


def nearest_passable(mult: np.ndarray, cell: tuple[int, ...], radius_cells: int) -> tuple[int, ...] | None:
    """The passable cell (or voxel) nearest to ``cell`` within ``radius_cells`` (a disc, a ball), or
    None; the first in row-major order among equally near ones.
    """
    lo = [max(a - radius_cells, 0) for a in cell]
    hi = [min(a + radius_cells + 1, n) for a, n in zip(cell, mult.shape)]
    if any(a >= b for a, b in zip(lo, hi)):
        return None
    window = tuple(slice(a, b) for a, b in zip(lo, hi))
    grids = np.mgrid[window]
    d2 = sum((g - a) ** 2 for g, a in zip(grids, cell))
    ok = np.isfinite(mult[window]) & (d2 <= radius_cells ** 2)
    if not ok.any():
        return None
    i = np.argmin(np.where(ok, d2, np.iinfo(np.int64).max))
    return tuple(int(g.ravel()[i]) for g in grids)


def plan_with_fallbacks(costmap: np.ndarray, start: tuple[int, ...], goal: tuple[int, ...],
                        extra_blocked: np.ndarray | None, escape_penalty: float, goal_tolerance_m: float,
                        goal_radius_cells: int, multipliers: Callable[[bool], np.ndarray],
                        find: Callable[[np.ndarray, tuple[int, ...], bool], R], word: str = 'cell',
                        block: Callable[[np.ndarray, np.ndarray], None] | None = None) -> R:
    """The attempts of :func:`plan_on_costmap` (and of its 3-D twin), on a grid or on voxels.

    With the visit marks, then (if any) without; with ``extra_blocked``, then without.  In each:
    ``multipliers(marks_block)`` (a grid to change), the extra mask impassable, the blocked patch
    around an impassable start passable at ``escape_penalty``, an impassable goal replaced by the
    nearest passable cell within ``goal_radius_cells``; then ``find(mult, target, escaped)`` (A*).  The
    first that finds a path gives it (its flags set); else the last failure is raised.  ``block(mult,
    mask)``, when given, makes the mask's cells impassable (a compiled pass for voxel grids).
    """
    last_error = LastFailure()
    has_marks = bool((costmap == VISITED).any())
    attempts = [(marks, extra) for marks in ((True, False) if has_marks else (True,))
                for extra in ((True, False) if extra_blocked is not None else (False,))]
    for marks_block, use_extra in attempts:
        mult = multipliers(marks_block)
        if use_extra:
            if block is not None:
                block(mult, extra_blocked)
            else:
                mult[extra_blocked] = IMPASSABLE
        escaped = not np.isfinite(mult[start])
        if escaped:
            blocked = ~np.isfinite(mult) & (costmap != LETHAL)
            mult[escape_region(blocked, start)] = escape_penalty
        target = goal
        if not np.isfinite(mult[goal]):
            target = nearest_passable(mult, goal, goal_radius_cells)
            if target is None:
                last_error.keep(GoalOccupied(f'goal {word} {goal} and all {word}s within {goal_tolerance_m:g} m '
                                             'are impassable'))
                continue
        try:
            result = find(mult, target, escaped)
        except (NoPath, GoalOccupied) as exc:
            last_error.keep(exc)
            continue
        result.ignored_visit_marks = not marks_block
        result.ignored_extra_blocked = extra_blocked is not None and not use_extra
        result.escaped_start = escaped
        return result
    last_error.raise_it()


def plan_on_costmap(costmap: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                    resolution_m: float, config: AStarConfig,
                    extra_blocked: np.ndarray | None = None,
                    workspace: AStarWorkspace | None = None, sparse: bool = False) -> PlanResult:
    """Plan from ``start`` to ``goal`` (cells) on ``/costmap`` values.

    * Start on a virtual obstacle or visited mark (the vehicle drifted inside the passing
      distance): the patch of such cells around it is passable at ``escape_penalty`` × cost, so
      the path leaves it by the cheapest way out.  Start on a sensed obstacle: StartOccupied.
    * ``extra_blocked`` (a mask) is impassable too, like a virtual obstacle (the planner uses it
      for a safety margin beyond the passing distance), unless that leaves no path: a gap
      narrower than the margin but wide enough for the passing distance stays open.
    * Goal impassable: the nearest passable cell within ``goal_tolerance_m`` is used instead, else
      GoalOccupied.
    * Visited marks that leave no path are ignored (so they never cut the vehicle off).

    Pass the same ``workspace`` to every call on one map to reuse its buffers; ``sparse``: no
    workspace, the search's state kept only for the cells it reaches (see :func:`astar`).
    """
    h, w = costmap.shape
    if not (0 <= start[0] < h and 0 <= start[1] < w):
        raise StartOccupied(f'start cell {start} is off the {h}×{w} grid')
    if not (0 <= goal[0] < h and 0 <= goal[1] < w):
        raise GoalOccupied(f'goal cell {goal} is off the {h}×{w} grid')
    if costmap[start] > VIRTUAL:
        raise StartOccupied(f'start cell {start} is a sensed obstacle')
    dtype = np.float32 if sparse and exact_in_float32(costmap, config) else np.float64
    return plan_with_fallbacks(
        costmap, start, goal, extra_blocked, config.escape_penalty, config.goal_tolerance_m,
        int(config.goal_tolerance_m / resolution_m),
        lambda marks_block: step_multipliers(costmap, config, marks_block, dtype),
        lambda mult, target, escaped: astar(mult, start, target, config.heuristic, config.allow_corner_cutting,
                                            config.max_expansions, workspace, sparse))


def exact_in_float32(costmap: np.ndarray, config: AStarConfig) -> bool:
    """Every step multiplier of ``costmap`` exact in float32 (no soft cost; the unknown cost and the
    escape penalty float32 numbers): the sparse search then reads 4 bytes a cell, not 8, and adds in
    float64 as before (the same sums, the same path).
    """
    return (float(np.float32(config.unknown_cost)) == config.unknown_cost
            and float(np.float32(config.escape_penalty)) == config.escape_penalty
            and not bool(((costmap > 0) & (costmap < VISITED)).any()))


def path_cost(step_mult: np.ndarray, cells: np.ndarray) -> float:
    """Cost of a cell path (N, 2) under a multiplier grid, in the units of A*'s g."""
    if len(cells) < 2:
        return 0.0
    diagonal = np.all(np.diff(cells, axis=0) != 0, axis=1)
    base = np.where(diagonal, DIAGONAL_COST, STRAIGHT_COST)
    return float((base * step_mult[cells[1:, 0], cells[1:, 1]]).sum())


def path_length_m(points_xy: np.ndarray) -> float:
    """Length [m] of a polyline (N, 2)."""
    if len(points_xy) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points_xy, axis=0).T).sum())
