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

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage

from uv_planning.grid import LETHAL, UNKNOWN, VIRTUAL, VISITED

HEURISTICS = {'octile': 0, 'euclidean': 1, 'paper': 2, 'dijkstra': 3}
STRAIGHT_COST = 10.0
DIAGONAL_COST = 14.0
IMPASSABLE = np.inf


class PlanningError(Exception):
    """Base of the typed planning failures."""


class StartOccupied(PlanningError):
    """The start cell is a sensed obstacle (or off the grid)."""


class GoalOccupied(PlanningError):
    """The goal and every cell within the goal tolerance are impassable (or off the grid)."""


class NoPath(PlanningError):
    """The open list emptied before the goal was reached."""


class Timeout(PlanningError):
    """The expansion budget ran out."""


@dataclass
class AStarConfig:
    """Parameters of :func:`plan_on_costmap`."""

    heuristic: str = 'octile'
    allow_corner_cutting: bool = False
    unknown_cost: float = 1.0
    soft_cost_weight: float = 5.0
    escape_penalty: float = 50.0
    goal_tolerance_m: float = 0.5
    max_expansions: int = 5_000_000


@dataclass
class PlanResult:
    """A path of cells (N, 2) = (row, col) from start to goal, its cost and search statistics."""

    cells: np.ndarray
    cost: float
    expansions: int
    goal_cell: tuple[int, int]
    ignored_visit_marks: bool = False
    escaped_start: bool = False


# --------------------------------------------------------------------------------------------
# The search kernel (compiled)
# --------------------------------------------------------------------------------------------

@njit(cache=True)
def heuristic_cost(dr: int, dc: int, kind: int) -> float:
    """H of eq. (10) for a cell ``dr`` rows and ``dc`` columns from the goal."""
    ar, ac = abs(dr), abs(dc)
    if kind == 0:
        return STRAIGHT_COST * max(ar, ac) + (DIAGONAL_COST - STRAIGHT_COST) * min(ar, ac)
    if kind == 1:
        return DIAGONAL_COST / math.sqrt(2.0) * math.sqrt(ar * ar + ac * ac)
    if kind == 2:
        return STRAIGHT_COST * (ar + ac)
    return 0.0


@njit(cache=True)
def _heap_less(fk: np.ndarray, gk: np.ndarray, i: int, j: int) -> bool:
    # Lower f first; among equal f the deeper node (larger g) first.
    return fk[i] < fk[j] or (fk[i] == fk[j] and gk[i] > gk[j])


@njit(cache=True)
def _heap_swap(fk: np.ndarray, gk: np.ndarray, nk: np.ndarray, i: int, j: int) -> None:
    fk[i], fk[j] = fk[j], fk[i]
    gk[i], gk[j] = gk[j], gk[i]
    nk[i], nk[j] = nk[j], nk[i]


@njit(cache=True)
def astar_search(step_mult: np.ndarray, start: int, goal: int, heuristic: int,
                 allow_corner_cutting: bool, max_expansions: int):
    """The paper's A* steps 1–3 on a grid of step-cost multipliers (``inf`` = impassable).

    Cells are flat row-major indices.  Returns ``(status, parent, g_goal, expansions)`` with status
    0 found, 1 open list empty (no path), 2 expansion budget spent.
    """
    h_, w_ = step_mult.shape
    n = h_ * w_
    mult = step_mult.ravel()
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.bool_)
    cap = 1024
    fk = np.empty(cap)
    gk = np.empty(cap)
    nk = np.empty(cap, np.int64)
    size = 0
    gr, gc = goal // w_, goal % w_
    dr8 = np.array([-1, 1, 0, 0, -1, -1, 1, 1])
    dc8 = np.array([0, 0, -1, 1, -1, 1, -1, 1])
    # Step 1: the starting cell goes to the open list.
    g[start] = 0.0
    fk[0], gk[0], nk[0] = heuristic_cost(start // w_ - gr, start % w_ - gc, heuristic), 0.0, start
    size = 1
    expansions = 0
    while size > 0:
        # Step 2a: the open cell with the least f becomes current (heap root).
        cur, gcur = nk[0], gk[0]
        size -= 1
        if size > 0:
            fk[0], gk[0], nk[0] = fk[size], gk[size], nk[size]
            i = 0
            while True:
                lft, rgt, m = 2 * i + 1, 2 * i + 2, i
                if lft < size and _heap_less(fk, gk, lft, m):
                    m = lft
                if rgt < size and _heap_less(fk, gk, rgt, m):
                    m = rgt
                if m == i:
                    break
                _heap_swap(fk, gk, nk, i, m)
                i = m
        # Step 2b: current moves to the closed list (stale heap entries are skipped).
        if closed[cur] or gcur > g[cur]:
            continue
        closed[cur] = True
        if cur == goal:
            return 0, parent, g[goal], expansions
        expansions += 1
        if expansions > max_expansions:
            return 2, parent, np.inf, expansions
        r, c = cur // w_, cur % w_
        # Step 2c: the eight neighbours.
        for k in range(8):
            nr, nc = r + dr8[k], c + dc8[k]
            if nr < 0 or nr >= h_ or nc < 0 or nc >= w_:
                continue
            nb = nr * w_ + nc
            if closed[nb] or mult[nb] == np.inf:           # 2c-i: obstacle or closed: ignored
                continue
            diagonal = k >= 4
            if diagonal and not allow_corner_cutting:
                if mult[r * w_ + nc] == np.inf or mult[nr * w_ + c] == np.inf:
                    continue
            step = (DIAGONAL_COST if diagonal else STRAIGHT_COST) * mult[nb]
            gn = g[cur] + step
            if gn < g[nb]:                                 # 2c-ii/iii: new or cheaper parent
                g[nb] = gn
                parent[nb] = cur
                if size == cap:
                    cap *= 2
                    fk2, gk2, nk2 = np.empty(cap), np.empty(cap), np.empty(cap, np.int64)
                    fk2[:size], gk2[:size], nk2[:size] = fk[:size], gk[:size], nk[:size]
                    fk, gk, nk = fk2, gk2, nk2
                j = size
                fk[j], gk[j], nk[j] = gn + heuristic_cost(nr - gr, nc - gc, heuristic), gn, nb
                size += 1
                while j > 0:
                    p = (j - 1) // 2
                    if not _heap_less(fk, gk, j, p):
                        break
                    _heap_swap(fk, gk, nk, j, p)
                    j = p
    # Step 2d: the open list is empty and the goal was not reached.
    return 1, parent, np.inf, expansions


@njit(cache=True)
def _trace(parent: np.ndarray, goal: int) -> np.ndarray:
    """Step 3: read the path back from the goal through the parents."""
    count = 1
    cur = goal
    while parent[cur] >= 0:
        cur = parent[cur]
        count += 1
    out = np.empty(count, np.int64)
    cur = goal
    for i in range(count - 1, -1, -1):
        out[i] = cur
        cur = parent[cur]
    return out


def astar(step_mult: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
          heuristic: str = 'octile', allow_corner_cutting: bool = False,
          max_expansions: int = 5_000_000) -> PlanResult:
    """A* between two cells of a multiplier grid (``inf`` impassable).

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
    s, g = start[0] * w + start[1], goal[0] * w + goal[1]
    status, parent, cost, expansions = astar_search(
        np.ascontiguousarray(step_mult, np.float64), s, g, HEURISTICS[heuristic],
        allow_corner_cutting, max_expansions)
    if status == 1:
        raise NoPath(f'no path from {start} to {goal} ({expansions} cells expanded)')
    if status == 2:
        raise Timeout(f'expansion budget of {max_expansions} spent before reaching {goal}')
    flat = _trace(parent, g)
    return PlanResult(cells=np.stack([flat // w, flat % w], axis=1), cost=float(cost),
                      expansions=int(expansions), goal_cell=(int(goal[0]), int(goal[1])))


# --------------------------------------------------------------------------------------------
# The costmap around it
# --------------------------------------------------------------------------------------------

def step_multipliers(costmap: np.ndarray, config: AStarConfig, visit_marks_block: bool = True
                     ) -> np.ndarray:
    """Per-cell step-cost multiplier from costmap values (see the module docstring)."""
    c = costmap.astype(np.int16)
    mult = np.ones(c.shape)
    soft = (c > 0) & (c < VISITED)
    mult[soft] = 1.0 + config.soft_cost_weight * c[soft] / 97.0
    mult[c == UNKNOWN] = config.unknown_cost
    mult[c >= (VISITED if visit_marks_block else VIRTUAL)] = IMPASSABLE
    return mult


def _escape_region(blocked: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The 8-connected patch of blocked (but not sensed) cells holding the start."""
    labels, _ = ndimage.label(blocked, structure=np.ones((3, 3)))
    return labels == labels[start]


def nearest_passable(mult: np.ndarray, cell: tuple[int, int], radius_cells: int
                     ) -> tuple[int, int] | None:
    """The passable cell nearest to ``cell`` within ``radius_cells``, or None."""
    h, w = mult.shape
    r, c = cell
    r0, r1, c0, c1 = max(r - radius_cells, 0), min(r + radius_cells + 1, h), \
        max(c - radius_cells, 0), min(c + radius_cells + 1, w)
    if r0 >= r1 or c0 >= c1:
        return None
    rr, cc = np.mgrid[r0:r1, c0:c1]
    d2 = (rr - r) ** 2 + (cc - c) ** 2
    ok = np.isfinite(mult[r0:r1, c0:c1]) & (d2 <= radius_cells ** 2)
    if not ok.any():
        return None
    i = np.argmin(np.where(ok, d2, np.iinfo(np.int64).max))
    return int(rr.ravel()[i]), int(cc.ravel()[i])


def plan_on_costmap(costmap: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                    resolution_m: float, config: AStarConfig,
                    extra_blocked: np.ndarray | None = None) -> PlanResult:
    """Plan from ``start`` to ``goal`` (cells) on ``/costmap`` values.

    * Start on a virtual obstacle or visited mark (the vehicle drifted inside the passing
      distance): the patch of such cells around it is passable at ``escape_penalty`` × cost, so
      the path leaves it by the cheapest way out.  Start on a sensed obstacle: StartOccupied.
    * ``extra_blocked`` (a mask) is impassable too, like a virtual obstacle (the planner uses it
      for a safety margin beyond the passing distance).
    * Goal impassable: the nearest passable cell within ``goal_tolerance_m`` is used instead, else
      GoalOccupied.
    * Visited marks that leave no path are ignored (so they never cut the vehicle off).
    """
    h, w = costmap.shape
    if not (0 <= start[0] < h and 0 <= start[1] < w):
        raise StartOccupied(f'start cell {start} is off the {h}×{w} grid')
    if not (0 <= goal[0] < h and 0 <= goal[1] < w):
        raise GoalOccupied(f'goal cell {goal} is off the {h}×{w} grid')
    if costmap[start] > VIRTUAL:
        raise StartOccupied(f'start cell {start} is a sensed obstacle')
    last_error: PlanningError | None = None
    has_marks = bool((costmap == VISITED).any())
    for marks_block in ((True, False) if has_marks else (True,)):
        mult = step_multipliers(costmap, config, marks_block)
        if extra_blocked is not None:
            mult[extra_blocked] = IMPASSABLE
        escaped = not np.isfinite(mult[start])
        if escaped:
            blocked = ~np.isfinite(mult) & (costmap != LETHAL)
            mult[_escape_region(blocked, start)] = config.escape_penalty
        target = goal
        if not np.isfinite(mult[goal]):
            target = nearest_passable(mult, goal, int(config.goal_tolerance_m / resolution_m))
            if target is None:
                last_error = GoalOccupied(
                    f'goal cell {goal} and all cells within {config.goal_tolerance_m:g} m are '
                    'impassable')
                continue
        try:
            result = astar(mult, start, target, config.heuristic, config.allow_corner_cutting,
                           config.max_expansions)
        except (NoPath, GoalOccupied) as exc:
            last_error = exc
            continue
        result.ignored_visit_marks = not marks_block
        result.escaped_start = escaped
        return result
    assert last_error is not None
    raise last_error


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
