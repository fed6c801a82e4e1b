import numpy as np
import pytest

from uv_planning import astar as A
from uv_planning.grid import LETHAL, VIRTUAL, VISITED
from uv_planning.oracle import dijkstra_cost


def test_oracle_matches_geometry():
    """Open grid: 14 per diagonal and 10 per straight step; a wall with one gap; corner cutting."""
    mult = np.ones((9, 13))
    assert dijkstra_cost(mult, (0, 0), (8, 12)) == 8 * 14 + 4 * 10
    mult[:, 6] = np.inf
    mult[4, 6] = 1.0                                            # the gap: (0, 0) → (4, 6) → (0, 12)
    assert dijkstra_cost(mult, (0, 0), (0, 12)) == 2 * (4 * 14 + 2 * 10)
    mult[4, 6] = np.inf
    assert dijkstra_cost(mult, (0, 0), (0, 12)) == np.inf
    blocked = np.ones((2, 2))
    blocked[0, 1] = blocked[1, 0] = np.inf                      # only a corner-cutting diagonal
    assert dijkstra_cost(blocked, (0, 0), (1, 1)) == np.inf
    assert dijkstra_cost(blocked * 2.0, (0, 0), (1, 1), corner_cutting=True) == 28.0


def random_grid(seed, n=30, density=0.25, soft=False):
    rng = np.random.default_rng(seed)
    mult = np.where(rng.random((n, n)) < density, np.inf, 1.0)
    if soft:
        mult = np.where(np.isfinite(mult), 1.0 + rng.integers(0, 3, (n, n)), mult)
    mult[0, 0] = mult[-1, -1] = 1.0
    return mult


@pytest.mark.parametrize('heuristic', ['octile', 'euclidean', 'dijkstra'])
def test_astar_cost_equals_dijkstra_on_random_grids(heuristic):
    solved = 0
    for seed in range(30):
        mult = random_grid(seed, density=0.2, soft=seed % 2 == 1)
        best = dijkstra_cost(mult, (0, 0), (29, 29))
        if not np.isfinite(best):
            with pytest.raises(A.NoPath):
                A.astar(mult, (0, 0), (29, 29), heuristic)
            continue
        res = A.astar(mult, (0, 0), (29, 29), heuristic)
        assert res.cost == pytest.approx(best)
        assert A.path_cost(mult, res.cells) == pytest.approx(best)
        solved += 1
    assert solved >= 20


def test_paper_heuristic_paths_are_valid_and_reported_against_the_optimum():
    ratios = []
    for seed in range(20):
        mult = random_grid(seed, density=0.2)
        best = dijkstra_cost(mult, (0, 0), (29, 29))
        if not np.isfinite(best):
            continue
        res = A.astar(mult, (0, 0), (29, 29), 'paper')
        steps = np.abs(np.diff(res.cells, axis=0))
        assert np.all(steps.max(axis=1) == 1)                       # 8-connected steps
        assert np.all(np.isfinite(mult[res.cells[:, 0], res.cells[:, 1]]))
        assert res.cost >= best - 1e-9
        ratios.append(res.cost / best)
    assert len(ratios) >= 15 and max(ratios) < 1.5


def test_no_corner_cutting():
    mult = np.ones((3, 3))
    mult[0, 1] = np.inf
    res = A.astar(mult, (0, 0), (1, 1))
    assert res.cost == 20.0                                     # round the corner, not across it
    mult[1, 0] = np.inf
    with pytest.raises(A.NoPath):
        A.astar(mult, (0, 0), (1, 1))
    assert A.astar(mult, (0, 0), (1, 1), allow_corner_cutting=True).cost == 14.0


def test_typed_failures():
    free = np.zeros((10, 10), np.int8)
    cfg = A.AStarConfig(goal_tolerance_m=0.25)
    cm = free.copy()
    cm[5, 5] = LETHAL
    with pytest.raises(A.StartOccupied):
        A.plan_on_costmap(cm, (5, 5), (0, 0), 0.1, cfg)
    cm = free.copy()
    cm[6:10, 6:10] = VIRTUAL
    with pytest.raises(A.GoalOccupied):
        A.plan_on_costmap(cm, (0, 0), (8, 8), 0.1, cfg)
    cm = free.copy()
    cm[:, 5] = LETHAL
    with pytest.raises(A.NoPath):
        A.plan_on_costmap(cm, (0, 0), (0, 9), 0.1, cfg)
    with pytest.raises(A.Timeout):
        A.plan_on_costmap(free, (0, 0), (9, 9), 0.1, A.AStarConfig(max_expansions=5))
    with pytest.raises(A.GoalOccupied):
        A.plan_on_costmap(free, (0, 0), (20, 20), 0.1, cfg)


def test_goal_blocked_takes_nearest_free_cell_within_tolerance():
    cm = np.zeros((20, 20), np.int8)
    cm[10:13, 10:13] = VIRTUAL
    res = A.plan_on_costmap(cm, (0, 0), (11, 11), 0.1, A.AStarConfig(goal_tolerance_m=0.25))
    assert res.goal_cell != (11, 11)
    assert max(abs(res.goal_cell[0] - 11), abs(res.goal_cell[1] - 11)) <= 2
    assert cm[res.goal_cell] == 0


def test_start_inside_virtual_obstacle_leaves_by_the_cheapest_way():
    cm = np.zeros((30, 30), np.int8)
    cm[10:20, 0:30] = VIRTUAL                                   # a band around a wall
    cm[15, :] = LETHAL
    res = A.plan_on_costmap(cm, (12, 15), (0, 15), 0.1, A.AStarConfig())
    assert res.escaped_start
    inside = cm[res.cells[:, 0], res.cells[:, 1]] == VIRTUAL
    assert inside.sum() == 3                                    # rows 12, 11, 10: straight out
    assert not np.any(cm[res.cells[:, 0], res.cells[:, 1]] == LETHAL)


def test_visit_marks_never_cut_off_the_goal():
    cm = np.zeros((20, 20), np.int8)
    cm[:, 10] = VISITED
    res = A.plan_on_costmap(cm, (0, 0), (0, 19), 0.1, A.AStarConfig())
    assert res.ignored_visit_marks
    cm[19, 10] = 0                                              # a gap: the marks hold
    res = A.plan_on_costmap(cm, (0, 0), (0, 19), 0.1, A.AStarConfig())
    assert not res.ignored_visit_marks
    assert not np.any(cm[res.cells[:, 0], res.cells[:, 1]] == VISITED)


def test_soft_cost_makes_paths_keep_away():
    cm = np.zeros((21, 41), np.int8)
    cm[10, 15:26] = LETHAL
    cm[8:13, 13:28] = np.maximum(cm[8:13, 13:28], 60)
    res = A.plan_on_costmap(cm, (10, 0), (10, 40), 0.1, A.AStarConfig(soft_cost_weight=5.0))
    assert not np.any(cm[res.cells[:, 0], res.cells[:, 1]] > 0)


def test_a_reused_workspace_gives_the_same_plans_as_fresh_buffers():
    ws = A.AStarWorkspace()
    for seed in range(24):
        n = (17, 30, 41)[seed % 3]                              # shape changes reallocate
        mult = random_grid(seed, n=n, density=0.2, soft=seed % 2 == 0)
        heuristic = ('octile', 'euclidean', 'paper')[seed % 3]
        try:
            fresh = A.astar(mult, (0, 0), (n - 1, n - 1), heuristic)
        except A.NoPath:
            with pytest.raises(A.NoPath):
                A.astar(mult, (0, 0), (n - 1, n - 1), heuristic, workspace=ws)
            continue
        reused = A.astar(mult, (0, 0), (n - 1, n - 1), heuristic, workspace=ws)
        assert np.array_equal(reused.cells, fresh.cells)
        assert reused.cost == fresh.cost and reused.expansions == fresh.expansions


def test_workspace_generation_wraps_without_stale_cells():
    ws = A.AStarWorkspace()
    mult = np.ones((12, 12))
    A.astar(mult, (0, 0), (11, 11), workspace=ws)
    ws._generation = np.iinfo(np.int32).max - 2                 # the next search reallocates
    mult[:, 6] = np.inf
    mult[11, 6] = 1.0
    res = A.astar(mult, (0, 0), (0, 11), workspace=ws)
    assert res.cost == pytest.approx(dijkstra_cost(mult, (0, 0), (0, 11)))


def test_large_open_list_grows_the_heap_and_stays_optimal():
    rng = np.random.default_rng(7)
    mult = 1.0 + rng.random((120, 120)) * 3.0                   # all distinct f: every push heaps
    mult[rng.random(mult.shape) < 0.1] = np.inf
    mult[0, 0] = mult[-1, -1] = 1.0
    ws = A.AStarWorkspace()
    ws.heap = np.empty(32, np.int64)
    res = A.astar(mult, (0, 0), (119, 119), 'dijkstra', workspace=ws)
    assert ws.heap.shape[0] > 32
    assert res.cost == pytest.approx(dijkstra_cost(mult, (0, 0), (119, 119)), rel=1e-12)


def test_margin_gives_way_where_only_the_passing_distance_fits():
    cm = np.zeros((40, 60), np.int8)
    cm[:, 30] = LETHAL
    cm[18:22, 30] = 0                                           # a 4-cell gap in a wall
    near = np.zeros(cm.shape, bool)
    near[:, 25:36] = True
    near[19:21, :] = False                                      # the margin leaves only rows 19-20 ...
    res = A.plan_on_costmap(cm, (20, 0), (20, 59), 0.1, A.AStarConfig(), extra_blocked=near)
    assert not res.ignored_extra_blocked                        # ... which is still a way through
    assert not np.any(near[res.cells[:, 0], res.cells[:, 1]])
    near[:, 25:36] = True                                       # now the margin closes the gap
    res = A.plan_on_costmap(cm, (20, 0), (20, 59), 0.1, A.AStarConfig(), extra_blocked=near)
    assert res.ignored_extra_blocked
    assert np.all(cm[res.cells[:, 0], res.cells[:, 1]] != LETHAL)
    assert res.cost == pytest.approx(A.path_cost(A.step_multipliers(cm, A.AStarConfig()), res.cells))


@pytest.mark.parametrize('marks_block', [True, False])
def test_compiled_step_multipliers_equal_numpy(marks_block):
    """The compiled multipliers are numpy's, bit for bit, on every int8 code, in 2-D and 3-D."""
    from uv_planning.astar import step_multipliers_numpy
    rng = np.random.default_rng(9)
    grids = [np.arange(-128, 128, dtype=np.int8).reshape(16, 16),
             rng.integers(-1, 101, (40, 33)).astype(np.int8), rng.integers(-1, 101, (4, 9, 7)).astype(np.int8)]
    for cfg in (A.AStarConfig(), A.AStarConfig(soft_cost_weight=3.7, unknown_cost=1.3)):
        for g in grids:
            for dtype in (np.float64, np.float32):
                got = A.step_multipliers(g, cfg, marks_block, dtype)
                want = step_multipliers_numpy(g, cfg, marks_block, dtype)
                assert got.shape == want.shape and got.dtype == want.dtype == dtype
                assert got.tobytes() == want.tobytes()
