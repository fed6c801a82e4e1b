"""Issue 26: the coarse route's memory follows what it expands and the scene's bounds, not its box.

The planner's first route on the 2 km scene crosses a box of millions of coarse cells; A*'s
workspace over it (24 bytes a cell) made the planner's peak memory 1.39× fig3d's.  The coarse
search keeps its state only for the cells it reaches (the same path, cost and expansions as the
dense search: compared on random grids), reads float32 multipliers where they are exact, and the
box is clipped to the bounds (the same route).
Bytes are counted by tracemalloc (numpy's arrays), no timing.
"""

import tracemalloc

import numpy as np
import pytest

from uv_planning import astar as A
from uv_planning.astar_kernel import GRID_STEPS, sparse_search
from uv_planning.coarse import CoarseLayer, _route_in_box, clip_box, coarse_route
from uv_planning.grid import GridSpec


def random_grid(rng):
    h, w = (int(v) for v in rng.integers(5, 60, 2))
    m = np.ones((h, w))
    m[rng.random((h, w)) < rng.uniform(0.0, 0.45)] = np.inf
    soft = rng.random((h, w)) < 0.2
    m[soft & np.isfinite(m)] = rng.choice([1.5, 3.0, 7.5])     # exact in float32 too
    s = (int(rng.integers(0, h)), int(rng.integers(0, w)))
    g = (int(rng.integers(0, h)), int(rng.integers(0, w)))
    m[s] = m[g] = 1.0
    return m, s, g


def outcome(m, s, g, heuristic, cut, sparse):
    try:
        r = A.astar(m, s, g, heuristic, cut, 5_000_000, None, sparse)
    except A.PlanningError as exc:
        return type(exc).__name__, str(exc)
    return r.cost, r.expansions, r.cells.tolist()


@pytest.mark.parametrize('heuristic', sorted(A.HEURISTICS))
def test_the_sparse_search_is_the_dense_one(heuristic):
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(60):
        m, s, g = random_grid(rng)
        for cut in (False, True):
            dense = outcome(m, s, g, heuristic, cut, False)
            assert outcome(m, s, g, heuristic, cut, True) == dense
            assert outcome(m.astype(np.float32), s, g, heuristic, cut, True) == dense
            found += not isinstance(dense[0], str)
    assert found >= 30                                            # paths, not only failures


def wide_layer():
    """A 2 km × 2 km scene's coarse layer that has seen its first window (a post in it)."""
    layer = CoarseLayer(1.0, 0.0, 0.0)
    spec = GridSpec(20.0, 20.0, 0.1, 600, 600)
    seen = np.zeros(spec.shape, np.int8)
    seen[300:320, 400:420] = 100
    layer.write(seen, spec)
    return layer


def test_the_first_route_on_a_2km_scene_costs_bytes_per_box_cell_not_a_workspace():
    layer, bounds = wide_layer(), (0.0, 0.0, 2000.0, 2000.0)
    coarse_route(layer, (50.0, 50.0), (150.0, 150.0), 2.3, A.AStarConfig(), bounds)    # compiled
    tracemalloc.start()
    try:
        route = coarse_route(layer, (50.0, 50.0), (1000.0, 1000.0), 2.3, A.AStarConfig(), bounds)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert route.box_cells > 1_000_000
    assert peak <= 10 * route.box_cells                          # 37 bytes a cell with the dense workspace
    assert route.length_m == pytest.approx(950.0 * 2 ** 0.5, abs=2.0)   # straight, the post off the line


def test_the_sparse_search_makes_pages_only_along_its_way():
    """A 1 200 × 1 200 free grid crossed corner to corner: the pages of 32 × 32 cells the search
    makes (17 bytes a cell: g, parent, mark) lie round its way, not over the 1.44 M cells.
    """
    n = 1200
    mult = np.ones((n, n), np.float32)
    mult[600, 500:700] = np.inf                                   # a wall across the way
    status, cost, expansions, path, pages = sparse_search(mult, 0, n * n - 1, A.HEURISTICS['octile'], False,
                                                          5_000_000, GRID_STEPS)
    assert status == 0 and path[0] == 0 and path[-1] == n * n - 1
    dense = A.astar(mult.astype(np.float64), (0, 0), (n - 1, n - 1))
    assert cost == pytest.approx(dense.cost, abs=0.0) and expansions == dense.expansions
    assert pages * 32 * 32 * 17 < 0.2 * 24 * n * n                 # the dense workspace: 24 bytes a cell


def test_the_box_clipped_to_the_bounds_gives_the_same_route():
    """A wall near the scene's south edge: the route round it is the same in the clipped box as in
    the whole one (the cells cut are off the bounds, beyond the margin's reach).
    """
    layer = CoarseLayer(1.0, -10.0, -50.0)
    spec = GridSpec(490.0, -50.0, 0.1, 200, 600)
    seen = np.full(spec.shape, -1, np.int8)
    seen[:, 100] = 100
    layer.write(seen, spec)
    bounds = (-10.0, -50.0, 1010.0, 50.0)
    cfg = A.AStarConfig()
    s, g = layer.cell(440.0, -40.0), layer.cell(560.0, -40.0)
    lo, shape = (min(s[0], g[0]) - 60, min(s[1], g[1]) - 60), (abs(s[0] - g[0]) + 121, abs(s[1] - g[1]) + 121)
    clipped = clip_box(layer, lo, shape, (s, g), bounds, 2.3)
    assert clipped[1][0] * clipped[1][1] < shape[0] * shape[1]
    whole = _route_in_box(layer, lo, shape, s, g, (560.0, -40.0), 2.3, cfg, bounds)
    cut = _route_in_box(layer, *clipped, s, g, (560.0, -40.0), 2.3, cfg, bounds)
    assert np.array_equal(whole.points, cut.points) and whole.expansions == cut.expansions
    assert cut.points[:, 1].min() >= -50.0 and cut.points[:, 1].max() > 12.0
