"""The A* search kernel, one piece of compiled code for the 2-D grid and the 3-D voxels (no rclpy).

The paper's A* steps 1–3 (section III.B, eq. 10) on a padded, flattened grid of step-cost
multipliers; the dimension is in the arguments only: a *neighbour table* (flat offsets, base step
costs, the side cells a move may not cut past, and the (dk, dr, dc) of each move) and a heuristic
kind.  :mod:`uv_planning.astar` passes the 8 moves of the 10/14 grid and its heuristics,
:mod:`uv_planning.astar3d` the 26 moves of the voxel grid (exact float step costs, the vertical
weight) and theirs.  The moves are tried in table order, which with the LIFO stack below fixes the
tie-breaking: the 2-D paths are those of the 2-D kernel this replaces, to the bit.

How it is fast (each trick keeps the search exact):

* The multiplier grid is padded with one ring of impassable cells, so a neighbour is
  ``cur + offset`` with no bounds test.
* ``g`` and the parents live in a reusable workspace; a generation stamp per cell says whether they
  belong to this search, so nothing of size "all cells" is reset.
* The open list is a binary heap of (key, cell) int64 pairs.  The key is the bit pattern of
  f = g + h: for f >= 0 it orders exactly as the float does.  Taking the root walks the hole down
  along the smaller child without a data-dependent branch (sentinel keys past the end) and then
  lets the last entry climb back up.
* A neighbour whose f equals the current f goes on a LIFO stack instead of the heap: every stack
  entry has that same f, and the stack is only taken from while the heap's root is not smaller, so
  it always holds a least-f cell (also with the inconsistent ``paper`` h, whose f can drop: such a
  neighbour goes to the heap and comes out first).  Taking the newest stack entry first prefers the
  deeper cell among ties.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

STRAIGHT_COST = 10.0
DIAGONAL_COST = 14.0
HEURISTICS = {'octile': 0, 'euclidean': 1, 'paper': 2, 'dijkstra': 3}
VOXEL_KINDS = 4            # heuristic kind of a voxel heuristic: HEURISTICS[name] + this

_MAX_KEY = np.iinfo(np.int64).max


@njit(cache=True)
def grid_heuristic(dr: int, dc: int, kind: int) -> float:
    """H of eq. (10) on the 10/14 grid for a cell ``dr`` rows and ``dc`` columns from the goal."""
    ar, ac = abs(dr), abs(dc)
    if kind == 0:
        return STRAIGHT_COST * max(ar, ac) + (DIAGONAL_COST - STRAIGHT_COST) * min(ar, ac)
    if kind == 1:
        return DIAGONAL_COST / math.sqrt(2.0) * math.sqrt(ar * ar + ac * ac)
    if kind == 2:
        return STRAIGHT_COST * (ar + ac)
    return 0.0


@njit(cache=True)
def voxel_heuristic(dk: int, dr: int, dc: int, kind: int, w: float) -> float:
    """H of eq. (10) on voxels (in voxel edges) for a voxel (dk, dr, dc) from the goal, vertical weight ``w``."""
    ar, ac, c = abs(dr), abs(dc), abs(dk)
    if kind == 0:
        a, b = max(ar, ac), min(ar, ac)
        l3 = math.sqrt(2.0 + w * w)
        if c <= b:
            return c * l3 + (b - c) * math.sqrt(2.0) + (a - b)
        l2v = math.sqrt(1.0 + w * w)
        if c <= a:
            return b * l3 + (c - b) * l2v + (a - c)
        return b * l3 + (a - b) * l2v + (c - a) * w
    if kind == 1:
        return math.sqrt(ar * ar + ac * ac + w * w * c * c)
    if kind == 2:
        return ar + ac + w * c
    return 0.0


@njit(cache=True)
def heuristic(dk: int, dr: int, dc: int, kind: int, w: float) -> float:
    """:func:`grid_heuristic` for kinds 0–3, :func:`voxel_heuristic` for kinds 4–7."""
    if kind < VOXEL_KINDS:
        return grid_heuristic(dr, dc, kind)
    return voxel_heuristic(dk, dr, dc, kind - VOXEL_KINDS, w)


def grid_moves(px: int) -> tuple[np.ndarray, ...]:
    """The neighbour table of the padded 2-D grid of ``px`` columns: the 4 straight moves (10), then
    the 4 diagonal ones (14), each with the two cells beside it.
    """
    off = np.array([-px, px, -1, 1, -px - 1, -px + 1, px - 1, px + 1], np.int64)
    cost = np.array([STRAIGHT_COST] * 4 + [DIAGONAL_COST] * 4)
    sides = np.zeros((8, 2), np.int64)
    sides[4:, 0] = [-px, -px, px, px]
    sides[4:, 1] = [-1, 1, -1, 1]
    nsides = np.array([0, 0, 0, 0, 2, 2, 2, 2], np.int64)
    dkrc = np.array([[0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1],
                     [0, -1, -1], [0, -1, 1], [0, 1, -1], [0, 1, 1]], np.int64)
    return off, cost, sides, nsides, dkrc


@njit(cache=True)
def voxel_moves(py: int, px: int, w: float):
    """The neighbour table of the padded voxel grid (``py`` rows and ``px`` columns a layer): the 26
    moves, their exact costs ``sqrt(dc² + dr² + (w·dk)²)``, and their side voxels (the other corners
    of the box a move spans: 0, 2 or 6 of them).
    """
    off = np.empty(26, np.int64)
    dkrc = np.empty((26, 3), np.int64)
    cost = np.empty(26)
    sides = np.zeros((26, 6), np.int64)
    nsides = np.zeros(26, np.int64)
    m = 0
    for dk in range(-1, 2):
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dk == 0 and dr == 0 and dc == 0:
                    continue
                off[m] = (dk * py + dr) * px + dc
                dkrc[m, 0], dkrc[m, 1], dkrc[m, 2] = dk, dr, dc
                cost[m] = math.sqrt(dc * dc + dr * dr + w * w * dk * dk)
                for sk in range(2):                     # sub-moves: each component kept or not
                    for sr in range(2):
                        for sc in range(2):
                            a, b, c = dk * sk, dr * sr, dc * sc
                            if (a == 0 and b == 0 and c == 0) or (a == dk and b == dr and c == dc):
                                continue
                            if (sk and dk == 0) or (sr and dr == 0) or (sc and dc == 0):
                                continue
                            sides[m, nsides[m]] = (a * py + b) * px + c
                            nsides[m] += 1
                m += 1
    return off, cost, sides, nsides, dkrc


@njit(cache=True)
def heap_pop(heap: np.ndarray, size: int) -> int:
    """Remove the root of a heap of ``size`` (key, cell) pairs; return its cell."""
    cell = heap[1]
    size -= 1
    last_key, last_cell = heap[2 * size], heap[2 * size + 1]
    heap[2 * size] = _MAX_KEY                       # sentinels: a missing child never wins
    heap[2 * size + 2] = _MAX_KEY
    i, child = 0, 1
    while child < size:
        child += heap[2 * child + 2] < heap[2 * child]
        heap[2 * i], heap[2 * i + 1] = heap[2 * child], heap[2 * child + 1]
        i, child = child, 2 * child + 1
    heap_sift_up(heap, i, last_key, last_cell)
    return cell


@njit(cache=True)
def heap_sift_up(heap: np.ndarray, i: int, key: int, cell: int) -> None:
    """Put (key, cell) at slot ``i`` and let it climb to its place."""
    while i > 0:
        parent = (i - 1) >> 1
        if key >= heap[2 * parent]:
            break
        heap[2 * i], heap[2 * i + 1] = heap[2 * parent], heap[2 * parent + 1]
        i = parent
    heap[2 * i], heap[2 * i + 1] = key, cell


@njit(cache=True)
def grown(a: np.ndarray, used: int) -> np.ndarray:
    """``a`` twice as long, its first ``used`` entries kept."""
    out = np.empty(2 * a.shape[0], a.dtype)
    out[:used] = a[:used]
    return out


@njit(cache=True)
def search(mult: np.ndarray, py: int, px: int, off: np.ndarray, cost: np.ndarray, sides: np.ndarray,
           nsides: np.ndarray, dkrc: np.ndarray, g: np.ndarray, parent: np.ndarray, stamp: np.ndarray,
           generation: int, heap: np.ndarray, start: int, goal: int, kind: int, vertical_weight: float,
           heuristic_scale: float, allow_corner_cutting: bool, max_expansions: int):
    """A* steps 1–3 on a padded, flattened grid of step-cost multipliers (``inf`` impassable).

    ``mult`` is (layer, row, col)-major with ``py`` rows and ``px`` columns a layer and an impassable
    border; the neighbour table (``off``, ``cost``, ``sides``/``nsides``, ``dkrc``) is
    :func:`grid_moves`' or :func:`voxel_moves`'; ``kind`` is the :func:`heuristic` kind, scaled by
    ``heuristic_scale``.  ``g``/``parent`` count only where ``stamp == generation`` (open) or
    ``generation + 1`` (closed).  Returns ``(status, g_goal, expansions, heap)``: status 0 found, 1
    open list empty (no path), 2 expansion budget spent; ``heap`` may have been grown.
    """
    n_moves = off.shape[0]
    layer = py * px
    unscaled = heuristic_scale == 1.0
    layered = mult.shape[0] > layer
    f_bits = np.empty(1)
    f_key = f_bits.view(np.int64)
    closed = generation + 1
    gk, gr, gc = goal // layer, (goal // px) % py, goal % px
    stack = np.empty(256, np.int64)
    top = 0
    # Step 1: the starting cell goes to the open list.
    g[start], parent[start], stamp[start] = 0.0, -1, generation
    f_bits[0] = heuristic_scale * heuristic(start // layer - gk, (start // px) % py - gr, start % px - gc, kind,
                                            vertical_weight)
    heap[0], heap[1] = f_key[0], start
    size = 1
    f_cur = heap[0]
    expansions = 0
    while size > 0 or top > 0:
        # Step 2a: the open cell with the least f becomes current.
        if top > 0 and (size == 0 or f_cur <= heap[0]):
            top -= 1
            cur = stack[top]
        else:
            f_cur = heap[0]
            cur = heap_pop(heap, size)
            size -= 1
        # Step 2b: current moves to the closed list (stale open entries are skipped).
        if stamp[cur] == closed:
            continue
        stamp[cur] = closed
        g_cur = g[cur]
        if cur == goal:
            return 0, g_cur, expansions, heap
        expansions += 1
        if expansions > max_expansions:
            return 2, np.inf, expansions, heap
        if 2 * size + 2 * n_moves + 8 > heap.shape[0]:
            heap = grown(heap, 2 * size)
        if top + n_moves > stack.shape[0]:
            stack = grown(stack, top)
        ck = cur // layer if layered else 0            # (a 2-D grid has one layer: no division)
        rest = cur - ck * layer
        cr = rest // px
        cc = rest - cr * px
        # Step 2c: the neighbours.
        for m in range(n_moves):
            nb = cur + off[m]
            mu = mult[nb]
            if mu == np.inf or stamp[nb] == closed:       # 2c-i: obstacle or closed: ignored
                continue
            if not allow_corner_cutting:               # no cutting past an impassable side cell
                ns = nsides[m]
                s = 0
                while s < ns and mult[cur + sides[m, s]] != np.inf:
                    s += 1
                if s < ns:
                    continue
            g_new = g_cur + cost[m] * mu
            if stamp[nb] == generation and g_new >= g[nb]:
                continue
            g[nb], parent[nb], stamp[nb] = g_new, cur, generation   # 2c-ii/iii: new or cheaper
            h = heuristic(ck + dkrc[m, 0] - gk, cr + dkrc[m, 1] - gr, cc + dkrc[m, 2] - gc, kind, vertical_weight)
            f_bits[0] = g_new + (h if unscaled else heuristic_scale * h)
            if f_key[0] == f_cur:
                stack[top] = nb
                top += 1
            else:
                heap_sift_up(heap, size, f_key[0], nb)
                size += 1
    # Step 2d: the open list is empty and the goal was not reached.
    return 1, np.inf, expansions, heap


#: The 8 moves (drow, dcol) in :func:`grid_moves` order (straight, then diagonal).
GRID_STEPS = np.array([[-1, 0], [1, 0], [0, -1], [0, 1], [-1, -1], [-1, 1], [1, -1], [1, 1]], np.int64)


PAGE_BITS = 5                      # the sparse search's pages: 32 × 32 cells


@njit(cache=True)
def _slot(table: np.ndarray, pages_w: int, r: int, c: int) -> int:
    """The slot of cell (r, c) in the page pool, or -1 when its page has none yet."""
    k = table[(r >> PAGE_BITS) * pages_w + (c >> PAGE_BITS)]
    if k < 0:
        return -1
    return (k << (2 * PAGE_BITS)) + ((r & ((1 << PAGE_BITS) - 1)) << PAGE_BITS) + (c & ((1 << PAGE_BITS) - 1))


@njit(cache=True)
def sparse_search(mult: np.ndarray, start: int, goal: int, kind: int, allow_corner_cutting: bool,
                  max_expansions: int, moves: np.ndarray):
    """:func:`search` on the 2-D grid ``mult`` (rows × cols, not padded, off it impassable) with
    ``g``, the parents and the open/closed marks in pages of 32 × 32 cells made as the search
    reaches them, instead of arrays over the grid: memory follows what the search touches (13 bytes
    a cell of a touched page, 4 bytes per page of the grid), not the grid.  The same steps, move
    order (``moves``: :data:`GRID_STEPS`), heap keys and tie stack: the same path, cost and
    expansions as :func:`search` with :func:`grid_moves`.  Cells are ``row * cols + col``.
    Returns ``(status, g_goal, expansions, path cells, pages made)`` (status as :func:`search`'s).
    """
    h, w = mult.shape
    page = 1 << (2 * PAGE_BITS)
    pages_w = (w + (1 << PAGE_BITS) - 1) >> PAGE_BITS
    table = np.full(((h + (1 << PAGE_BITS) - 1) >> PAGE_BITS) * pages_w, -1, np.int64)
    cap = 16
    g = np.empty(cap * page)
    parent = np.empty(cap * page, np.int64)
    state = np.empty(cap * page, np.uint8)           # 0 unseen, 1 open, 2 closed (on made pages)
    used = 0
    f_bits = np.empty(1)
    f_key = f_bits.view(np.int64)
    gr, gc = goal // w, goal % w
    heap = np.empty(1 << 12, np.int64)
    stack = np.empty(256, np.int64)
    top = 0
    sr, sc = start // w, start % w
    table[(sr >> PAGE_BITS) * pages_w + (sc >> PAGE_BITS)] = used
    state[:page] = 0
    used += 1
    k = _slot(table, pages_w, sr, sc)
    g[k], parent[k], state[k] = 0.0, -1, 1
    f_bits[0] = grid_heuristic(sr - gr, sc - gc, kind)
    heap[0], heap[1] = f_key[0], start
    size = 1
    f_cur = heap[0]
    expansions = 0
    while size > 0 or top > 0:
        if top > 0 and (size == 0 or f_cur <= heap[0]):
            top -= 1
            cur = stack[top]
        else:
            f_cur = heap[0]
            cur = heap_pop(heap, size)
            size -= 1
        cr, cc = cur // w, cur % w
        k = _slot(table, pages_w, cr, cc)
        if state[k] == 2:
            continue
        state[k] = 2
        g_cur = g[k]
        if cur == goal:
            count = 1
            while parent[k] >= 0:
                p = parent[k]
                k = _slot(table, pages_w, p // w, p % w)
                count += 1
            out = np.empty(count, np.int64)
            node = goal
            for i in range(count - 1, -1, -1):
                out[i] = node
                node = parent[_slot(table, pages_w, node // w, node % w)]
            return 0, g_cur, expansions, out, used
        expansions += 1
        if expansions > max_expansions:
            return 2, np.inf, expansions, np.zeros(0, np.int64), used
        if 2 * size + 2 * 8 + 8 > heap.shape[0]:
            heap = grown(heap, 2 * size)
        if top + 8 > stack.shape[0]:
            stack = grown(stack, top)
        if used + 8 > cap:                          # room for the pages of all 8 neighbours
            g, parent, state = grown(g, used * page), grown(parent, used * page), grown(state, used * page)
            cap *= 2
        for m in range(8):
            dr, dc = moves[m, 0], moves[m, 1]
            nr, nc = cr + dr, cc + dc
            if nr < 0 or nr >= h or nc < 0 or nc >= w:
                continue
            mu = mult[nr, nc]
            if mu == np.inf:
                continue
            kn = _slot(table, pages_w, nr, nc)
            if kn < 0:
                table[(nr >> PAGE_BITS) * pages_w + (nc >> PAGE_BITS)] = used
                state[used * page:(used + 1) * page] = 0
                used += 1
                kn = _slot(table, pages_w, nr, nc)
            if state[kn] == 2:
                continue
            diagonal = dr != 0 and dc != 0
            if diagonal and not allow_corner_cutting and (mult[cr + dr, cc] == np.inf or mult[cr, cc + dc] == np.inf):
                continue
            g_new = g_cur + (DIAGONAL_COST if diagonal else STRAIGHT_COST) * mu
            if state[kn] == 1 and g_new >= g[kn]:
                continue
            g[kn], parent[kn], state[kn] = g_new, cur, 1
            f_bits[0] = g_new + grid_heuristic(nr - gr, nc - gc, kind)
            if f_key[0] == f_cur:
                stack[top] = nr * w + nc
                top += 1
            else:
                heap_sift_up(heap, size, f_key[0], nr * w + nc)
                size += 1
    return 1, np.inf, expansions, np.zeros(0, np.int64), used


@njit(cache=True)
def trace(parent: np.ndarray, goal: int) -> np.ndarray:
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


def run_search(*args: object) -> tuple:
    """:func:`search` (same arguments and result), where a Ctrl-C is a ``KeyboardInterrupt``.

    A SIGINT that arrives while the compiled search runs is raised as numba returns, and CPython
    wraps it: ``SystemError: CPUDispatcher(...) returned a result with an exception set``, caused
    by the ``KeyboardInterrupt``.  That is a shutdown, not a planning fault: it is raised as the
    ``KeyboardInterrupt`` it is, so the node exits as on any Ctrl-C (no error logged).
    """
    try:
        return search(*args)
    except SystemError as exc:
        if isinstance(exc.__cause__, KeyboardInterrupt) or isinstance(exc.__context__, KeyboardInterrupt):
            raise KeyboardInterrupt from None
        raise
