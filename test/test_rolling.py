"""Issue 26, 2-D: the rolling map (a window of the scene's grid round the vehicle) holds exactly what
a fixed grid over the whole scene holds in the same cells; the visit counts are sparse; a 2 km world
is accepted and costs what its window costs.
"""

import math

import numpy as np
import pytest

from uv_planning.dwa import DwaConfig
from uv_planning.grid import (
    GridSpec,
    coarse_step_problem,
    grid_size_problem,
    layer_costmap,
    obstacle_distance_m,
    rolling_grid,
)
from uv_planning.mapper import CONSTRAINTS, window_bounds
from uv_planning.mapping import MapperConfig, OccupancyMapper
from uv_sim.radar import Radar, RadarConfig
from uv_sim.scene import parse_scene

WORLD = GridSpec.from_bounds(0.0, -15.0, 80.0, 15.0, 0.1)


def corridor_scene():
    """Posts along a corridor 80 m long: more than the 20 m window holds."""
    obstacles = [{'type': 'circle', 'center': [x, y], 'radius': 0.6}
                 for x in range(6, 80, 7) for y in (-6.0, 5.0)]
    obstacles += [{'type': 'polyline', 'points': [[30, -2], [34, 1]], 'thickness': 0.2}]
    return parse_scene({'bounds': {'x_min': 0, 'y_min': -15, 'x_max': 80, 'y_max': 15},
                        'start': {'x': 2, 'y': 0}, 'goal': {'x': 75, 'y': 0}, 'obstacles': obstacles})


def drive(mappers, steps=90, dx=0.7, wobble=0.4):
    """The same scans and poses into every mapper, along the corridor; yields after each scan."""
    geometry = corridor_scene().geometry
    radar = Radar(RadarConfig(beams=360, range_max_m=8.0))
    for k in range(steps):
        x, y, yaw = 2.0 + dx * k, wobble * math.sin(0.2 * k), 0.1 * math.sin(0.13 * k)
        r = radar.scan(geometry, x, y, yaw)
        for m in mappers:
            m.update_pose(x, y)
            m.integrate_scan(x, y, yaw, radar.body_angles_rad, r, 8.0, t_s=0.1 * k)
        yield k


def window_of(m):
    """The world cells the rolling mapper's window covers, as slices."""
    (r, c), (h, w) = m.corner, m.spec.shape
    return slice(r, r + h), slice(c, c + w)


def test_rolling_window_keeps_cells_exact_against_a_fixed_grid():
    cfg = MapperConfig()
    fixed = OccupancyMapper(WORLD, cfg)
    rolling = OccupancyMapper(WORLD, cfg, rolling_grid(WORLD, 20.0, 1.0))
    assert rolling.spec.shape == (200, 200)
    for _ in drive([fixed, rolling]):
        win = window_of(rolling)
        assert np.array_equal(rolling.log_odds, fixed.log_odds[win])
        assert np.array_equal(rolling.occupied, fixed.occupied[win])
        assert np.array_equal(rolling.evidence, fixed.evidence[win])
        # the distance field: the one of a fixed grid over the window's cells (what left is gone)
        d = np.minimum(obstacle_distance_m(fixed.occupied[win], rolling.spec), rolling.max_distance_m)
        assert np.array_equal(rolling.distance_m, d.astype(np.float32))
        marks = fixed.visits.cell_marks(cfg.visit_mark_threshold).fine()[win]
        assert np.array_equal(rolling.visits.marks(cfg.visit_mark_threshold), marks)
        want = layer_costmap(d, fixed.occupied[win], cfg.passing_distance_m, cfg.soft_cost_distance_m,
                             fixed.log_odds[win], cfg.free_threshold,
                             rolling.visits.cell_marks(cfg.visit_mark_threshold))
        assert np.array_equal(rolling.costmap(), want)
    assert rolling.shifts >= 30                              # it moved all along
    assert rolling.corner[1] * WORLD.resolution > 45.0
    # the published grid moves with the window, on the scene's lattice, on whole coarse cells
    spec = rolling.layers(None, False).grid
    assert spec == rolling.spec and rolling.corner[1] % 10 == 0 and rolling.corner[0] % 10 == 0
    assert spec.origin_x == pytest.approx(WORLD.origin_x + rolling.corner[1] * 0.1)


def test_window_fitting_the_world_is_the_fixed_grid():
    assert rolling_grid(WORLD, 0.0, 1.0) is None
    assert rolling_grid(WORLD, 80.0, 1.0) is None
    r = rolling_grid(WORLD, 60.0, 1.0)
    assert r.shape == (300, 600) and r.step == 10          # the short side: the whole world


def test_visit_counts_are_sparse_and_marks_follow_the_window():
    world = GridSpec.from_bounds(-1000.0, -1000.0, 1000.0, 1000.0, 0.1)
    m = OccupancyMapper(world, MapperConfig(), rolling_grid(world, 60.0, 1.0))
    for k in range(6):                                      # in and out of the 1 m cell at (500.5, 500.5) ...
        m.update_pose(500.5 if k % 2 == 0 else 501.5, 500.5)
    m.update_pose(502.5, 500.5)                             # ... three times each
    counts = m.visits.counts
    r, c = m.visits.current
    assert (counts.count(r, c - 2), counts.count(r, c - 1), counts.count(r, c)) == (3, 3, 1)
    assert len(counts) == 1 and counts.nbytes == 64 * 64 * 4          # one tile, not the 2 km world
    marks = m.visits.marks(3)
    x, y = m.spec.cell_to_world(*np.nonzero(marks))
    assert marks.sum() == 200                               # the two marked 1 m cells, 100 fine cells each
    assert x.min() > 500.0 and x.max() < 502.0 and y.min() > 500.0 and y.max() < 501.0


def test_a_2km_world_at_10cm_is_accepted_and_costs_its_window():
    p = {'x_min': -1000.0, 'y_min': -1000.0, 'x_max': 1000.0, 'y_max': 1000.0, 'resolution_m': 0.1,
         'window_size_m': 60.0, 'coarse_resolution_m': 1.0, 'mode': '2d'}
    assert grid_size_problem(*window_bounds(p), 0.1) is None
    assert grid_size_problem(p['x_min'], p['y_min'], p['x_max'], p['y_max'], 0.1) is not None
    assert window_bounds({**p, 'window_size_m': 0.0}) == (-1000.0, -1000.0, 1000.0, 1000.0)
    world = GridSpec.from_bounds(-1000.0, -1000.0, 1000.0, 1000.0, 0.1)
    m = OccupancyMapper(world, MapperConfig(), rolling_grid(world, 60.0, 1.0))
    assert m.log_odds.shape == (600, 600)


def test_coarse_resolution_must_be_whole_cells():
    p = {'x_min': 0.0, 'y_min': 0.0, 'x_max': 10.0, 'y_max': 10.0, 'resolution_m': 0.1,
         'window_size_m': 60.0, 'coarse_resolution_m': 1.05, 'mode': '2d'}
    assert 'whole number' in coarse_step_problem(p['resolution_m'], p['coarse_resolution_m'])
    assert coarse_step_problem(0.1, 1.0) is None and coarse_step_problem(0.25, 1.0) is None
    assert any(c is not None and c.__code__.co_names and 'coarse_step_problem' in c.__code__.co_names
               for c in CONSTRAINTS)


# ---- the planner's side: moving windows, the coarse layer, the route over the whole mission ----

def world_costmap(world, walls):
    """/costmap codes of a fully seen world with wall segments ((x0, y0), (x1, y1)) 0.3 m thick."""
    x, y = world.cell_centres()
    occ = np.zeros(world.shape, bool)
    for (x0, y0), (x1, y1) in walls:
        d = np.array([x1 - x0, y1 - y0])
        t = np.clip(((x - x0) * d[0] + (y - y0) * d[1]) / (d @ d), 0.0, 1.0)
        occ |= np.hypot(x - x0 - t * d[0], y - y0 - t * d[1]) <= 0.15
    dist = obstacle_distance_m(occ, world)
    return layer_costmap(dist, occ, 2.0, 1.0), occ


def cut(full, world, corner, shape=(600, 600), unseen=None):
    """The window of ``full`` at world cell ``corner``; ``unseen`` (slices of the window): unknown."""
    from uv_planning.grid_parts import GridMap
    r, c = corner
    spec = GridSpec(world.origin_x + c * world.resolution, world.origin_y + r * world.resolution,
                    world.resolution, shape[1], shape[0])
    values = full[r:r + shape[0], c:c + shape[1]].copy()
    if unseen is not None:
        values[unseen] = -1
    return GridMap(values, spec)


def grid_planner(world):
    from uv_planning import astar as A
    from uv_planning.grid_parts import GridPlanner
    from uv_planning.navigator import NavigatorConfig
    gp = GridPlanner(A.AStarConfig(), world.bounds, 1.0)
    gp.configure(NavigatorConfig())
    return gp


def test_planner_window_moves_keep_the_path_cells_and_the_distance_field():
    world = GridSpec.from_bounds(0.0, -30.0, 300.0, 30.0, 0.1)
    full, occ = world_costmap(world, [((40.0, -10.0), (40.0, 3.0))])
    gp = grid_planner(world)
    gp.take_map(cut(full, world, (0, 0)))
    cand = gp.plan((5.0, 0.0), (50.0, 0.0), 0, False)
    gp.adopt(cand)
    x_before = gp.spec.cell_to_world(gp.cells[:, 0], gp.cells[:, 1])
    assert gp.take_map(cut(full, world, (0, 30))) is False       # goal in the window: no forced replan
    x_after = gp.spec.cell_to_world(gp.cells[:, 0], gp.cells[:, 1])
    assert np.allclose(x_before, x_after)                         # the same places, re-indexed
    assert not gp.blocked(0)
    want = np.minimum(obstacle_distance_m(occ[0:600, 30:630], gp.spec), gp.obstacle_field.reach_m)
    assert np.isfinite(gp.obstacle_field.reach_m)                 # capped at field_reach_m
    assert np.array_equal(gp.distance_m, want)


def test_coarse_layer_keeps_walls_after_they_leave_the_window():
    world = GridSpec.from_bounds(0.0, -30.0, 300.0, 30.0, 0.1)
    wall = ((40.0, -20.0), (40.0, 4.0))
    full, occ = world_costmap(world, [wall])
    gp = grid_planner(world)
    gp.take_map(cut(full, world, (0, 0)))                        # x 0 .. 60: the wall seen
    for c in range(100, 1001, 100):                               # then the window goes east, to x 100 .. 160
        gp.take_map(cut(full, world, (0, c)))
    r, col = gp.coarse.cell(40.0, -5.0)
    assert gp.coarse.read((r, col), (1, 1))[0, 0] == 100         # still held, 60 m out of the window
    assert gp.coarse.memory_bytes <= 4 * 64 * 64
    # a route planned from here back west goes round the wall's north end, as the fine optimum would
    route = __import__('uv_planning.coarse', fromlist=['coarse_route']).coarse_route(
        gp.coarse, (130.0, -5.0), (10.0, -5.0), gp.margin_m, gp.astar)
    assert route.points[:, 1].max() > 4.0 + 2.0                  # round the end (y 4) at the passing distance
    # the window comes back with the wall's cells unseen (the mapper forgot them): they count as sensed
    gp.take_map(cut(full, world, (0, 600)))                       # x 60 .. 120: the wall still out
    back = cut(full, world, (0, 200), unseen=(slice(None), slice(0, 300)))   # x 20 .. 80, west half unknown
    gp.take_map(back)
    rows, cols = gp.spec.world_to_cell(np.full(10, 40.05), np.linspace(-15.0, 0.0, 10))
    assert np.all(gp.costmap[rows, cols] == 100)
    assert np.all(back.values[rows, cols] == -1)
    # once the window sees the blocks again (the wall gone, say), what it sees replaces the memory
    seen_free = cut(np.zeros_like(full), world, (0, 200))
    gp.take_map(seen_free)
    assert not np.any(gp.costmap == 100)
    assert gp.coarse.read((r, col), (1, 1))[0, 0] == 0


def optimum_round_a_disc(s, g, centre, radius):
    """Length [m] of the shortest path from s to g round a disc (tangent, arc, tangent) when the
    straight line crosses it.
    """
    s, g, centre = (np.asarray(p, float) for p in (s, g, centre))
    ds, dg = np.linalg.norm(s - centre), np.linalg.norm(g - centre)
    ts, tg = math.sqrt(ds ** 2 - radius ** 2), math.sqrt(dg ** 2 - radius ** 2)
    a = math.acos(np.dot(s - centre, g - centre) / (ds * dg))
    arc = a - math.acos(radius / ds) - math.acos(radius / dg)
    return ts + tg + radius * max(arc, 0.0)


def test_a_1km_coarse_route_is_within_a_bound_of_the_exact_optimum():
    from uv_planning import astar as A
    from uv_planning.coarse import CoarseLayer, coarse_route
    layer = CoarseLayer(1.0, -1000.0, -1000.0)
    # a 300 m wall across the line at x = 0 (y -200 .. 100) seen once by a window
    spec = GridSpec(-10.0, -200.0, 0.1, 200, 3000)
    seen = np.full(spec.shape, -1, np.int8)
    seen[:, 100] = 100
    layer.write(seen, spec)
    margin = 2.3
    route = coarse_route(layer, (-500.0, 0.0), (500.0, 0.0), margin, A.AStarConfig())
    end = np.array([0.05, 100.0])                                # the wall's end cell centre
    best = optimum_round_a_disc((-500.5, 0.5), (500.0, 0.0), end, margin)
    assert best > 1019.0
    assert best - 1.0 <= route.length_m <= 1.005 * best + 2.0
    # it keeps the margin from the wall (to the wall's cells, less the half coarse cell it may cut)
    x, y = route.points.T
    near = np.abs(x) < 3.0
    assert np.all(np.hypot(x[near] - 0.05, np.maximum(y[near] - 100.0, 0.0)) >= margin - 0.5 * math.sqrt(2))


def test_a_2km_world_with_a_few_obstacles_costs_a_few_tiles():
    from uv_planning.coarse import CoarseLayer
    layer = CoarseLayer(1.0, -1000.0, -1000.0)
    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-990.0, 930.0, (20, 2)):              # 20 windows of 60 m, a post in each
        spec = GridSpec(float(np.floor(x)), float(np.floor(y)), 0.1, 600, 600)
        v = np.zeros(spec.shape, np.int8)
        v[300:310, 300:310] = 100
        layer.write(v, spec)
    # a dense 2 km × 2 km layer at 1 m would be 4 MB; each window wrote at most 4 tiles of 64 × 64
    assert layer.memory_bytes <= 20 * 4 * 64 * 64 < 4_000_000 / 2


def test_coarse_blocks_are_the_block_reduction_of_the_window():
    from uv_planning.coarse import CoarseLayer
    from uv_planning.tiles import block_reduce
    rng = np.random.default_rng(5)
    values = rng.choice(np.array([-1, 0, 5, 98, 99, 100], np.int8), (73, 61))
    spec = GridSpec(0.0, 0.0, 0.1, 61, 73)
    coarse, seen = CoarseLayer(1.0, 0.0, 0.0).blocks(values, spec)
    assert np.array_equal(coarse, block_reduce(values, 10, 'max', -1))
    assert np.array_equal(seen, block_reduce(values != -1, 10, 'any', False))


def test_trap_escape_with_visit_marks_to_a_goal_off_the_window():
    """The paper's trap: the vehicle inside a "⊓" whose inside it has marked as visited (98), the goal
    60 m beyond its back wall, off the window: marks never cut it off (A* retries without them), the
    coarse route and the fine part lead out of the mouth and round, at the passing distance.
    """
    world = GridSpec.from_bounds(0.0, -30.0, 200.0, 30.0, 0.1)
    walls = [((110.0, -6.0), (110.0, 6.0)), ((100.0, 6.0), (110.0, 6.0)), ((100.0, -6.0), (110.0, -6.0))]
    full, occ = world_costmap(world, walls)
    x, y = world.cell_centres()
    inside = (x > 100.0) & (x < 109.0) & (np.abs(y) < 5.0) & (full < 99)
    here = (np.floor(x) == 106.0) & (np.floor(y) == 0.0)              # the vehicle's own 1 m cell: never marked
    full[inside & ~here] = 98
    gp = grid_planner(world)
    gp.take_map(cut(full, world, (0, 760), shape=(600, 600)))        # x 76 .. 136: the goal at 190 is off it
    assert gp.goal_problem((190.0, 0.0, 0.0)) is None
    cand = gp.plan((106.5, 0.5), (190.0, 0.0), 0, False)
    pts = cand.points
    assert np.allclose(pts[-1], (190.0, 0.0))
    assert 'coarse points' in cand.summary                           # fine part to the join, then the route
    mouth = int(np.argmax(pts[:, 0] < 100.0))
    assert pts[mouth, 0] < 100.0 and pts[mouth:, 0].max() > 150.0      # out of the mouth, then on
    seg = np.array(walls)
    a, b = seg[:, 0][None], seg[:, 1][None]
    t = np.clip(np.sum((pts[:, None] - a) * (b - a), axis=2) / np.sum((b - a) ** 2, axis=2), 0.0, 1.0)
    gap = np.linalg.norm(pts[:, None] - (a + t[..., None] * (b - a)), axis=2).min(axis=1) - 0.15
    assert gap.min() >= 2.0 - 0.15, gap.min()                         # the passing distance, to a cell


def test_the_coarse_route_stays_within_the_scene_bounds():
    """A wall from the scene's south edge: the route goes round its north end, never off the map
    round the south one (unknown is free, but nothing is beyond the bounds).
    """
    from uv_planning import astar as A
    from uv_planning.coarse import CoarseLayer, coarse_route
    layer = CoarseLayer(1.0, -10.0, -50.0)
    spec = GridSpec(490.0, -50.0, 0.1, 200, 600)                  # the wall x = 500, y -50 .. 10, seen
    seen = np.full(spec.shape, -1, np.int8)
    seen[:, 100] = 100
    layer.write(seen, spec)
    bounds = (-10.0, -50.0, 1010.0, 50.0)
    free = coarse_route(layer, (440.0, -40.0), (560.0, -40.0), 2.3, A.AStarConfig())
    assert free.points[:, 1].min() < -50.0                        # without bounds: round the south end
    route = coarse_route(layer, (440.0, -40.0), (560.0, -40.0), 2.3, A.AStarConfig(), bounds)
    assert route.points[:, 1].min() >= -50.0 and route.points[:, 1].max() > 12.0


def test_a_route_along_the_scene_edge_is_refined_by_the_fine_astar():
    """The window spans the scene's whole width (20 m); the route north runs along the scene's
    west edge, past a post 2.6 m from it.  The edge the window shares with the scene is no window
    edge: the fine A* refines the route up to the window's north end, and every point of the plan
    in the window keeps the passing distance plus the planning margin from the post (the truth:
    distance to its segment), as the fine A* does, not the coarse route's 1 m cells.
    """
    world = GridSpec.from_bounds(0.0, 0.0, 20.0, 200.0, 0.1)
    post = ((2.6, 20.0), (2.6, 20.2))
    full, _ = world_costmap(world, [post])
    gp = grid_planner(world)
    gp.take_map(cut(full, world, (0, 0), shape=(600, 200)))          # x 0 .. 20, y 0 .. 60
    cand = gp.plan((0.8, 5.0), (0.8, 190.0), 0, False)
    assert 'coarse points' in cand.summary and np.allclose(cand.points[-1], (0.8, 190.0))
    fine = len(cand.cells.cells)
    assert cand.points[fine - 1, 1] > 50.0                            # joined near the window's north end
    pts = cand.points[cand.points[:, 1] < 60.0]
    (x0, y0), (x1, y1) = post
    t = np.clip((pts[:, 1] - y0) / (y1 - y0), 0.0, 1.0)
    gap = np.hypot(pts[:, 0] - x0, pts[:, 1] - (y0 + t * (y1 - y0))) - 0.15
    assert gap.min() >= gp.margin_m - 0.15, gap.min()


def test_a_post_sensed_on_the_held_route_beyond_the_join_blocks_the_path():
    """The route north leaves the window 2 m past the join; a post is sensed on it there while the
    vehicle stands still (its window does not move): the held path is blocked, so it is replanned.
    A post as near the join but off the route (the truth: its distance to the rest's points) does
    not block it.
    """
    world = GridSpec.from_bounds(0.0, 0.0, 20.0, 200.0, 0.1)
    free, _ = world_costmap(world, [])
    for post, blocks in (((10.3, 59.6), True), ((17.5, 59.6), False)):
        gp = grid_planner(world)
        gp.take_map(cut(free, world, (0, 0), shape=(600, 200)))
        cand = gp.plan((10.0, 5.0), (10.0, 190.0), 0, False)
        gp.adopt(cand)
        rest = cand.points[len(cand.cells.cells):]
        assert not gp.blocked(0) and rest[0, 1] < 60.0 < rest[-1, 1]
        seen, _ = world_costmap(world, [(post, (post[0], post[1] + 0.2))])
        gp.take_map(cut(seen, world, (0, 0), shape=(600, 200)))
        in_window = rest[rest[:, 1] < 60.0]
        near = np.hypot(in_window[:, 0] - post[0], in_window[:, 1] - post[1]).min() - 0.15
        assert bool(near < DwaConfig().passing_distance_m) is blocks
        assert gp.blocked(0) is blocks, (post, near)


def test_planner_intake_follows_changes_and_equals_the_whole_recomputation():
    """The planner takes each costmap where it changed (the distance field in place in the rows a
    changed sensed cell reaches, the margin in those rows, the coarse blocks in the changed box):
    after every costmap of a rolling mapper driven along the corridor — cells appearing, fading,
    the window moving — each equals its whole recomputation from that costmap, bit for bit, and
    the dynamic window's field samples what a field made anew samples (0 off the grid).
    """
    from uv_planning.dwa import DistanceField
    from uv_planning.grid import LETHAL
    from uv_planning.grid_parts import GridMap
    cfg = MapperConfig()
    rolling = OccupancyMapper(WORLD, cfg, rolling_grid(WORLD, 20.0, 1.0))
    gp = grid_planner(WORLD)
    rng = np.random.default_rng(2)
    moves = 0
    for _ in drive([rolling], steps=60):
        layers = rolling.layers(None, False)
        before = gp.spec
        gp.take_map(GridMap(layers.costmap, layers.grid))
        moves += before is not None and before != gp.spec
        spec = gp.spec
        occupied = gp.costmap == LETHAL
        want = np.minimum(obstacle_distance_m(occupied, spec), gp.obstacle_field.reach_m)   # capped there
        assert np.array_equal(gp.distance_m, want)
        assert np.array_equal(gp.margin_mask, want < gp.margin_m)
        coarse, seen = gp.coarse.blocks(gp.raw_costmap, spec)
        assert np.array_equal(gp.held_blocks[0], coarse) and np.array_equal(gp.held_blocks[1], seen)
        x = rng.uniform(spec.origin_x - 1.0, spec.origin_x + spec.width * spec.resolution + 1.0, 500)
        y = rng.uniform(spec.origin_y - 1.0, spec.origin_y + spec.height * spec.resolution + 1.0, 500)
        assert np.array_equal(gp.obstacle_distance.sample(x, y), DistanceField(spec, want).sample(x, y))
    assert moves >= 10                                 # the window moved along
