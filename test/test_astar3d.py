import itertools

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from uv_planning import astar as A
from uv_planning import astar3d as A3
from uv_planning.grid import LETHAL, UNKNOWN, VIRTUAL, VISITED
from uv_planning.voxel import VoxelSpec


def graph26(mult, w=1.0, corner_cutting=False):
    """The same graph built independently: 26 neighbours, step sqrt(dc²+dr²+(w·dk)²) × multiplier
    of the voxel entered, no move past an impassable corner of its box unless corner cutting."""
    nz, ny, nx = mult.shape
    ok = np.isfinite(mult)
    idx = np.arange(mult.size).reshape(mult.shape)
    rows, cols, wts = [], [], []
    for dk, dr, dc in itertools.product((-1, 0, 1), repeat=3):
        if dk == dr == dc == 0:
            continue
        lo = (max(0, -dk), max(0, -dr), max(0, -dc))
        hi = (nz - max(0, dk), ny - max(0, dr), nx - max(0, dc))

        def at(a, b, c, lo=lo, hi=hi):
            return tuple(slice(lo[i] + d, hi[i] + d) for i, d in enumerate((a, b, c)))
        src, dst = at(0, 0, 0), at(dk, dr, dc)
        good = ok[src] & ok[dst]
        if not corner_cutting:
            for a, b, c in itertools.product(*[(0, d) if d else (0,) for d in (dk, dr, dc)]):
                if (a, b, c) not in ((0, 0, 0), (dk, dr, dc)):
                    good &= ok[at(a, b, c)]
        rows.append(idx[src][good])
        cols.append(idx[dst][good])
        wts.append(np.sqrt(dc * dc + dr * dr + (w * dk) ** 2) * mult[dst][good])
    return coo_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(mult.size, mult.size)).tocsr()


def oracle(mult, start, goal, w=1.0, corner_cutting=False):
    i = np.ravel_multi_index(start, mult.shape)
    return dijkstra(graph26(mult, w, corner_cutting), indices=i)[np.ravel_multi_index(goal, mult.shape)]


def random_grid(seed, shape=(8, 12, 12), density=0.25, soft=False):
    rng = np.random.default_rng(seed)
    mult = np.where(rng.random(shape) < density, np.inf, 1.0)
    if soft:
        mult = np.where(np.isfinite(mult), 1.0 + rng.integers(0, 3, shape), mult)
    mult[0, 0, 0] = mult[-1, -1, -1] = 1.0
    return mult


def assert_valid(mult, cells):
    assert np.all(np.abs(np.diff(cells, axis=0)).max(axis=1) == 1)       # 26-connected steps
    assert np.all(np.isfinite(mult[tuple(cells[1:].T)]))


@pytest.mark.parametrize('w', [0.5, 1.0, 2.0, 3.7])
def test_octile_heuristic_is_the_exact_cost_on_an_empty_grid(w):
    mult = np.ones((6, 9, 11))
    d = dijkstra(graph26(mult, w), indices=0).reshape(mult.shape)
    h = np.array([[[A3.heuristic_cost3d(k, r, c, 0, w) for c in range(11)] for r in range(9)] for k in range(6)])
    assert np.allclose(h, d)                      # hence admissible (obstacles only add) and consistent
    e = np.array([[[A3.heuristic_cost3d(k, r, c, 1, w) for c in range(11)] for r in range(9)] for k in range(6)])
    assert np.all(e <= d + 1e-9)                                            # euclidean is admissible


@pytest.mark.parametrize('heuristic', ['octile', 'euclidean', 'dijkstra'])
@pytest.mark.parametrize('w, corner_cutting', [(1.0, False), (2.5, False), (1.0, True)])
def test_astar3d_cost_equals_dijkstra_on_random_grids(heuristic, w, corner_cutting):
    solved = 0
    ws = A3.AStar3DWorkspace()
    for seed in range(16):
        mult = random_grid(seed, density=0.2 if corner_cutting else 0.15, soft=seed % 2 == 1)
        goal = tuple(n - 1 for n in mult.shape)
        best = oracle(mult, (0, 0, 0), goal, w, corner_cutting)
        if not np.isfinite(best):
            with pytest.raises(A.NoPath):
                A3.astar3d(mult, (0, 0, 0), goal, heuristic, w, corner_cutting, workspace=ws)
            continue
        res = A3.astar3d(mult, (0, 0, 0), goal, heuristic, w, corner_cutting, workspace=ws)
        assert res.cost == pytest.approx(best, rel=1e-9)
        assert A3.path_cost3d(mult, res.cells, w) == pytest.approx(best, rel=1e-9)
        assert_valid(mult, res.cells)
        assert tuple(res.cells[0]) == (0, 0, 0) and tuple(res.cells[-1]) == goal
        solved += 1
    assert solved >= 10


def test_paper_heuristic_paths_are_valid_and_no_cheaper_than_the_optimum():
    ratios = []
    for seed in range(16):
        mult = random_grid(seed, density=0.15)
        goal = tuple(n - 1 for n in mult.shape)
        best = oracle(mult, (0, 0, 0), goal, 2.0)
        if not np.isfinite(best):
            continue
        res = A3.astar3d(mult, (0, 0, 0), goal, 'paper', 2.0)
        assert_valid(mult, res.cells)
        assert res.cost >= best - 1e-9
        ratios.append(res.cost / best)
    assert len(ratios) >= 10 and max(ratios) < 1.5


def test_failures_are_the_2d_typed_exceptions():
    assert A3.NoPath is A.NoPath and A3.PlanningError is A.PlanningError
    mult = np.ones((4, 5, 6))
    with pytest.raises(A.StartOccupied):
        A3.astar3d(mult, (4, 0, 0), (0, 0, 0))
    with pytest.raises(A.GoalOccupied):
        A3.astar3d(mult, (0, 0, 0), (0, 5, 0))
    mult[3, 4, 5] = np.inf
    with pytest.raises(A.GoalOccupied):
        A3.astar3d(mult, (0, 0, 0), (3, 4, 5))
    mult[2:, 3:, 4:] = np.inf
    mult[3, 4, 5] = 1.0                                         # the goal walled in
    with pytest.raises(A.NoPath):
        A3.astar3d(mult, (0, 0, 0), (3, 4, 5))
    with pytest.raises(A.Timeout):
        A3.astar3d(np.ones((4, 5, 6)), (0, 0, 0), (3, 4, 5), 'dijkstra', max_expansions=5)
    with pytest.raises(ValueError):
        A3.astar3d(np.ones((4, 5, 6)), (0, 0, 0), (3, 4, 5), 'manhattan')


def test_no_corner_cutting_in_3d():
    mult = np.ones((2, 2, 2))
    mult[0, 0, 1] = np.inf                                       # one corner of the box is blocked
    res = A3.astar3d(mult, (0, 0, 0), (1, 1, 1))
    assert res.cost == pytest.approx(1 + np.sqrt(2))             # straight up, then the face diagonal
    assert A3.astar3d(mult, (0, 0, 0), (1, 1, 1), allow_corner_cutting=True).cost == pytest.approx(np.sqrt(3))


# ---- on the costmap ------------------------------------------------------------------------

SPEC = VoxelSpec.from_bounds(0.0, 0.0, 10.0, 6.0, 6.0, 0.5)         # 12 layers × 12 rows × 20 cols


def wall_costmap(top_depth_m, gap_rows=None):
    """A wall across the x axis at x ≈ 5 m, from ``top_depth_m`` down to the bottom of the grid,
    with an optional horizontal gap (rows) at every depth."""
    cm = np.zeros(SPEC.shape, np.int8)
    k0 = SPEC.layer_of_depth(top_depth_m)
    cm[k0:, :, 10] = LETHAL
    if gap_rows is not None:
        cm[:, gap_rows, 10] = 0
    return cm


def cfg(**kw):
    base = dict(min_depth_m=0.0, goal_tolerance_m=0.0, vertical_weight=1.0)
    base.update(kw)
    return A3.AStar3DConfig(**base)


def test_min_depth_forbids_shallow_voxels_and_can_close_the_way():
    start, goal = (8, 6, 2), (8, 6, 17)                           # 4.25 m deep, either side of the wall
    cm = wall_costmap(top_depth_m=2.0)                           # a wall from 2 m down: over it at < 2 m
    res = A3.plan_on_costmap3d(cm, start, goal, SPEC, cfg(min_depth_m=0.5))
    depths = SPEC.layer_depth(res.cells[:, 0])
    assert depths.min() >= 0.5 and depths.min() < 2.0            # went over the wall
    assert res.cost == pytest.approx(oracle(A3.step_multipliers3d(cm, SPEC, cfg(min_depth_m=0.5)).astype(float),
                                            start, goal))
    with pytest.raises(A.NoPath):                                 # the way over is too shallow
        A3.plan_on_costmap3d(cm, start, goal, SPEC, cfg(min_depth_m=2.0))
    deep = A3.plan_on_costmap3d(wall_costmap(0.0, gap_rows=slice(2, 4)), start, goal, SPEC,
                                cfg(min_depth_m=0.0, max_depth_m=4.6))
    assert SPEC.layer_depth(deep.cells[:, 0]).max() <= 4.6


def test_vertical_weight_changes_the_path():
    # Two ways past the wall: over its top (2 layers up and down) or through a gap 3 rows aside.
    cm = wall_costmap(top_depth_m=3.6, gap_rows=slice(9, 12))
    start, goal = (8, 6, 4), (8, 6, 16)
    over = A3.plan_on_costmap3d(cm, start, goal, SPEC, cfg(vertical_weight=1.0))
    aside = A3.plan_on_costmap3d(cm, start, goal, SPEC, cfg(vertical_weight=4.0))
    assert over.cells[:, 0].min() < SPEC.layer_of_depth(3.6) and over.cells[:, 1].max() < 9
    assert aside.cells[:, 1].max() >= 9
    assert np.all(aside.cells[:, 0] == 8)                       # no vertical step at all
    for res, w in ((over, 1.0), (aside, 4.0)):
        mult = A3.step_multipliers3d(cm, SPEC, cfg()).astype(float)
        assert res.cost == pytest.approx(oracle(mult, start, goal, w))


def test_unknown_counts_as_free_and_codes_block():
    cm = np.full(SPEC.shape, UNKNOWN, np.int8)
    res = A3.plan_on_costmap3d(cm, (4, 2, 2), (4, 2, 12), SPEC, cfg())
    assert res.cost == pytest.approx(10.0)
    mult = A3.step_multipliers3d(np.array([-1, 0, 50, 98, 99, 100], np.int8).reshape(1, 1, 6)
                                 .repeat(12, 0), SPEC.__class__(0, 0, 0, 0.5, 6, 1, 12), cfg())
    assert np.allclose(mult[0, 0, :3], [1.0, 1.0, 1 + 5.0 * 50 / 97]) and np.all(np.isinf(mult[0, 0, 3:]))


def test_start_escape_from_virtual_obstacle_and_from_the_surface():
    cm = np.zeros(SPEC.shape, np.int8)
    cm[6, 6, 6] = LETHAL
    cm[4:9, 4:9, 4:9][cm[4:9, 4:9, 4:9] == 0] = VIRTUAL
    res = A3.plan_on_costmap3d(cm, (6, 6, 7), (6, 6, 16), SPEC, cfg())
    assert res.escaped_start and LETHAL not in cm[tuple(res.cells.T)]
    inside = cm[tuple(res.cells.T)] == VIRTUAL
    assert inside[0] and not inside[-1] and np.all(np.diff(inside.astype(int)) <= 0)   # leaves, never returns
    with pytest.raises(A.StartOccupied):
        A3.plan_on_costmap3d(cm, (6, 6, 6), (6, 6, 16), SPEC, cfg())
    surf = A3.plan_on_costmap3d(np.zeros(SPEC.shape, np.int8), (0, 2, 2), (6, 2, 12), SPEC, cfg(min_depth_m=1.5))
    shallow = SPEC.layer_depth(surf.cells[:, 0]) < 1.5
    assert surf.escaped_start and shallow[0] and np.all(np.diff(shallow.astype(int)) <= 0)
    assert np.all(np.diff(surf.cells[:shallow.sum() + 1, 0]) == 1)      # straight down out of it


def test_goal_tolerance_and_retries_without_marks_and_extra():
    cm = np.zeros(SPEC.shape, np.int8)
    cm[5, 5, 15] = VIRTUAL
    res = A3.plan_on_costmap3d(cm, (5, 5, 2), (5, 5, 15), SPEC, cfg(goal_tolerance_m=0.5))
    assert np.sum(np.abs(np.subtract(res.cells[-1], (5, 5, 15)))) == 1
    with pytest.raises(A.GoalOccupied):
        A3.plan_on_costmap3d(cm, (5, 5, 2), (5, 5, 15), SPEC, cfg(goal_tolerance_m=0.0))
    wall = wall_costmap(0.0, gap_rows=slice(5, 7))
    marked = wall.copy()
    marked[:, 5:7, 10] = VISITED                                  # the only way out is a visited column
    res = A3.plan_on_costmap3d(marked, (6, 6, 2), (6, 6, 17), SPEC, cfg())
    assert res.ignored_visit_marks
    extra = np.zeros(SPEC.shape, bool)
    extra[:, 5:7, 10] = True
    res = A3.plan_on_costmap3d(wall, (6, 6, 2), (6, 6, 17), SPEC, cfg(), extra_blocked=extra)
    assert res.ignored_extra_blocked and not res.ignored_visit_marks
    open_res = A3.plan_on_costmap3d(np.zeros(SPEC.shape, np.int8), (6, 6, 2), (6, 6, 17), SPEC, cfg(),
                                    extra_blocked=extra)
    assert not open_res.ignored_extra_blocked and not extra[tuple(open_res.cells.T)].any()


def test_workspace_reuse_across_grids_gives_fresh_results():
    ws = A3.AStar3DWorkspace()
    for seed in range(6):
        shape = [(8, 12, 12), (5, 7, 9)][seed % 2]
        mult = random_grid(seed, shape, density=0.15)
        goal = tuple(n - 1 for n in shape)
        try:
            fresh = A3.astar3d(mult, (0, 0, 0), goal)
        except A.NoPath:
            continue
        again = A3.astar3d(mult, (0, 0, 0), goal, workspace=ws)
        assert again.cost == fresh.cost and np.array_equal(again.cells, fresh.cells)
    assert ws.memory_bytes > 0


def test_cells_to_world_and_length():
    pts = A3.cells_to_world(SPEC, np.array([[0, 0, 0], [1, 1, 1]]))
    assert np.allclose(pts[0], [0.25, 0.25, -0.25]) and pts[1, 2] < pts[0, 2]
    assert A3.path_length3d_m(pts) == pytest.approx(0.5 * np.sqrt(3))


def test_shortcut_keeps_line_of_sight_and_is_never_longer():
    from uv_planning.voxel import traverse_voxels
    spec = VoxelSpec(0.0, 0.0, 0.0, 1.0, 12, 12, 8)
    for seed in range(8):
        mult = random_grid(seed, density=0.15)
        goal = tuple(n - 1 for n in mult.shape)
        try:
            res = A3.astar3d(mult, (0, 0, 0), goal)
        except A.NoPath:
            continue
        short = A3.shortcut3d(mult, res.cells)
        assert np.array_equal(short[0], res.cells[0]) and np.array_equal(short[-1], res.cells[-1])
        pts, full = A3.cells_to_world(spec, short), A3.cells_to_world(spec, res.cells)
        assert A3.path_length3d_m(pts) <= A3.path_length3d_m(full) + 1e-9
        for a, b in zip(pts[:-1], pts[1:]):
            assert np.all(np.isfinite(mult[tuple(traverse_voxels(spec, a, b).T)]))


def test_compiled_multipliers_and_blocking_equal_numpys():
    """step_multipliers3d's one pass (into a contiguous grid or the workspace's padded view) and
    block_where give numpy's ``lut[codes]``, depth limits and ``mult[mask] = inf`` to the bit.
    """
    spec = VoxelSpec.from_bounds(0.0, 0.0, 6.0, 5.0, 4.0, 0.25)
    rng = np.random.default_rng(5)
    codes = rng.choice(np.array([0, 0, 3, 50, 97, 98, 99, LETHAL, UNKNOWN, VIRTUAL, VISITED], np.int8), size=spec.shape)
    mask = rng.random(spec.shape) < 0.2
    for cfg, marks in [(A3.AStar3DConfig(min_depth_m=0.6, max_depth_m=3.1), True),
                       (A3.AStar3DConfig(unknown_cost=0.5, soft_cost_weight=2.0, min_depth_m=0.0), False)]:
        want = A3._lut(cfg, marks)[codes.view(np.uint8)]
        want[A3._depth_limited_layers(spec, cfg)] = np.inf
        got = A3.step_multipliers3d(codes, spec, cfg, marks)
        np.testing.assert_array_equal(got, want)
        ws = A3.AStar3DWorkspace()
        view = A3.step_multipliers3d(codes, spec, cfg, marks, out=ws.prepare(spec.shape))
        np.testing.assert_array_equal(view, want)
        assert np.all(np.isinf(ws.padded[0])) and np.all(np.isinf(ws.padded[:, :, -1]))   # the ring stays
        want[mask] = np.inf
        A3.block_where(got, mask)
        A3.block_where(view, mask)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(view, want)
    with pytest.raises(ValueError, match='mask shape'):
        A3.block_where(got, mask[:-1])
