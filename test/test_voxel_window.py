"""Issue 26 in 3-D: the rolling voxel window (mapper), the coarse layer and plans beyond the window
(planner), against fixed maps and known geometry (no ROS)."""

import math

import numpy as np
import pytest

from uv_planning.mapping import MapperConfig
from uv_planning.voxel import LogOddsVoxelMap, VoxelGridConfig, VoxelSpec, VoxelWindow, squared_distance_voxels

CONFIG = MapperConfig(passing_distance_m=1.0, soft_cost_distance_m=0.5, static_confirm_s=0.0,
                      decay_time_constant_s=5.0)


def _pings(rng, track, n_points=300):
    """Clouds around a vehicle moving along ``track`` (x, y, z) [m]: returns on a sphere of 1–6 m."""
    for i, p in enumerate(track):
        d = rng.normal(size=(n_points, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        pts = p + d * rng.uniform(1.0, 6.0, (n_points, 1))
        pts[:, 2] = np.clip(pts[:, 2], -7.9, -0.1)
        yield i * 0.2, np.asarray(p, float), pts


def test_window_geometry_from_the_config():
    small = VoxelGridConfig(resolution_m=0.25, x_min=0, y_min=0, x_max=40, y_max=40, window_size_m=50)
    assert small.window() is None
    big = VoxelGridConfig(resolution_m=0.25, x_min=0, y_min=0, x_max=2000, y_max=2000, depth_max_m=100,
                          window_size_m=50, coarse_resolution_m=1.0)
    win = big.window()
    assert (win.ny, win.nx, win.step, win.world.nz) == (200, 200, 4, 400)
    assert win.corner(1000.3, 500.0) == (1900, 3900)                 # centred, on whole steps
    assert win.corner(1000.3 + 0.9, 500.0, (1900, 3900)) == (1900, 3900)   # within a step: kept
    assert win.corner(1.0, 1.0) == (0, 0) and win.corner(1999.0, 1999.0) == (7800, 7800)   # clamped
    spec = win.spec((1900, 3900))
    assert (spec.origin_x, spec.origin_y, spec.shape) == (975.0, 475.0, (400, 200, 200))


def test_rolling_window_keeps_voxels_exact_against_a_fixed_map():
    """Same clouds into a fixed map over the whole bounds and a rolling window: on the voxels that
    stayed inside the window all along, log-odds, occupancy, evidence equal the fixed map's, the
    distance too away from the edges by the cap; the window moved several times."""
    world = VoxelSpec.from_bounds(0.0, 0.0, 40.0, 12.0, 8.0, 0.25)
    win = VoxelWindow.of(world, 16.0, 1.0)
    fixed = LogOddsVoxelMap(world, CONFIG)
    rolling = LogOddsVoxelMap(world, CONFIG, win)
    rng = np.random.default_rng(3)
    track = [(x, 6.0, -4.0) for x in np.linspace(8.0, 16.0, 25)]
    inside = np.ones((world.ny, world.nx), bool)             # world columns inside every window
    for t, origin, pts in _pings(rng, track):
        fixed.insert_cloud(pts, origin, 10.0, t_s=t)
        rolling.follow(origin[0], origin[1])
        rolling.insert_cloud(pts, origin, 10.0, t_s=t)
        r0, c0 = rolling.corner
        mask = np.zeros_like(inside)
        mask[r0:r0 + win.ny, c0:c0 + win.nx] = True
        inside &= mask
    assert rolling.shifts >= 3
    r0, c0 = rolling.corner
    rows, cols = np.nonzero(inside)
    box = (slice(None), slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    lbox = (slice(None), slice(rows.min() - r0, rows.max() + 1 - r0), slice(cols.min() - c0, cols.max() + 1 - c0))
    assert cols.max() - cols.min() > 20
    assert np.array_equal(rolling.log_odds[lbox], fixed.log_odds[box])
    assert np.array_equal(rolling.occupied[lbox], fixed.occupied[box])
    assert np.array_equal(rolling.evidence[lbox], fixed.evidence[box])
    assert rolling.occupied.sum() > 100
    n = int(math.ceil(CONFIG.max_distance_m / 0.25)) + 1
    inner = (slice(None), slice(n, -n), slice(n, -n))
    assert np.allclose(rolling.distance_m[lbox][inner], fixed.distance_m[box][inner], atol=2e-3)
    # and the whole window's distance is the field of its own voxels (the entering strips recomputed)
    d2 = squared_distance_voxels(np.ascontiguousarray(rolling.occupied), CONFIG.max_distance_m / 0.25)
    own = np.minimum(np.sqrt(d2) * 0.25, CONFIG.max_distance_m)
    cc = (slice(None), slice(None), slice(n, -n))            # away from the edge the window left behind
    assert np.allclose(rolling.distance_m[cc][:, :, -4 * n:], own[cc][:, :, -4 * n:], atol=2e-3)
    # the published layers' grid is the window's
    assert rolling.spec.origin_x == c0 * 0.25 and rolling.spec.grid.width == win.nx


# ---- the planner: the coarse layer and plans beyond the window -------------------------------------

def _planner(world, window_m=40.0, coarse_m=1.0):
    from uv_planning import astar3d as A3
    from uv_planning.dwa import DwaConfig
    from uv_planning.navigator import NavigatorConfig
    from uv_planning.voxel_parts import Nav3DConfig, VoxelPlanner
    cfg3d = Nav3DConfig(spec=world, window=VoxelWindow.of(world, window_m, coarse_m),
                        astar=A3.AStar3DConfig(min_depth_m=1.0))
    planner = VoxelPlanner(cfg3d)
    planner.configure(NavigatorConfig(dwa=DwaConfig(passing_distance_m=1.0), planning_margin_m=0.2))
    return planner


def _box_points(x0, x1, y0, y1, d0, d1, res=0.5):
    """Centres (N, 3) of the voxels of a box [m] (depths positive down)."""
    xs, ys, ds = (np.arange(a + res / 2, b, res) for a, b in ((x0, x1), (y0, y1), (d0, d1)))
    x, y, d = np.meshgrid(xs, ys, ds, indexing='ij')
    return np.column_stack([x.ravel(), y.ravel(), -d.ravel()])


WORLD = VoxelSpec.from_bounds(0.0, 0.0, 200.0, 80.0, 10.0, 0.5)
WALL = _box_points(100.0, 101.0, 20.0, 70.0, 0.0, 10.0)        # a wall across the way, all the water column


def test_coarse_layer_keeps_a_wall_after_it_leaves_the_window():
    planner = _planner(WORLD)
    planner.progress((90.0, 40.0, 5.0), None)                  # the wall is in the window: seen
    planner.take_map(WALL)
    assert planner.occupied3d.sum() > 0
    planner.progress((40.0, 40.0, 5.0), None)                  # far west: the window [20, 60] m
    planner.take_map(np.zeros((0, 3)))                         # the mapper's window forgot it too
    assert planner.shifts >= 1 and not planner.occupied3d.any()
    k, r, c = np.meshgrid(np.arange(10), np.arange(20, 60), np.arange(100, 101), indexing='ij')
    assert planner.coarse.at(k, r, c).all()                    # every coarse cell of the wall seen kept
    assert not planner.coarse.at(np.array([5]), np.array([40]), np.array([60])).any()
    # back to 18 m from it, beyond the replace radius: the window's unknown voxels there count as
    # occupied from the coarse layer
    planner.progress((82.0, 40.0, 5.0), None)
    planner.take_map(np.zeros((0, 3)))
    kk, rr, cc = planner.vspec.world_to_voxel(100.5, 45.0, -5.0)
    assert planner.occupied3d[kk, rr, cc] and planner.costmap3d[kk, rr, cc] == 100
    assert planner.coarse.memory_bytes < 200_000


def test_plan_beyond_the_window_goes_round_a_wall_seen_earlier():
    planner = _planner(WORLD)
    planner.progress((90.0, 40.0, 5.0), None)
    planner.take_map(WALL)
    start = (40.0, 40.0, 5.0)
    planner.progress(start, None)
    planner.take_map(np.zeros((0, 3)))
    goal = (180.0, 40.0, 5.0)
    found = planner.plan(start, goal, 0, False)
    pts = found.points
    assert np.allclose(pts[0, :2], start[:2], atol=0.5) and np.allclose(pts[-1], [180.0, 40.0, -5.0])
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert steps.max() <= 0.25 + 1e-6                          # one continuous /plan
    across = (pts[:, 0] > 100.0 - 1.2) & (pts[:, 0] < 101.0 + 1.2)
    assert across.any()
    y = pts[across, 1]
    assert np.all((y < 20.0 - 1.0) | (y > 60.0 + 1.0))         # round the end it saw (y 20-60 m), clear
    # the refined voxels are the window's; the held path's cost counts the coarse part
    planner.adopt(found)
    assert planner.tail_cost > 0 and found.cost > planner.tail_cost
    assert np.all(planner.vspec.in_bounds(*planner.cells.T))
    # shorter than twice the straight line (it goes round, not back and forth)
    length = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1).sum()
    assert 140.0 < length < 200.0


def test_held_path_is_reindexed_when_the_window_moves():
    planner = _planner(WORLD)
    start = (40.0, 40.0, 5.0)
    planner.progress(start, None)
    planner.take_map(np.zeros((0, 3)))
    found = planner.plan(start, (55.0, 42.0, 5.0), 0, False)   # inside the window
    planner.adopt(found)
    before = planner.vspec.voxel_to_world(*planner.cells.T)
    assert planner.follow((46.0, 41.0, 5.0))                   # the window moved
    after = planner.vspec.voxel_to_world(*planner.cells.T)
    assert np.allclose(before, after)                          # the same world voxels
    assert not planner.blocked(0)


def test_memory_does_not_grow_with_the_world():
    """A 2 km × 2 km × 100 m world costs what its window does (mapper and planner), the coarse layer
    what was seen."""
    cfg = MapperConfig()
    small = VoxelSpec.from_bounds(0.0, 0.0, 120.0, 120.0, 100.0, 0.5)
    big = VoxelSpec.from_bounds(0.0, 0.0, 2000.0, 2000.0, 100.0, 0.5)
    maps = [LogOddsVoxelMap(w, cfg, VoxelWindow.of(w, 50.0, 1.0)) for w in (small, big)]
    assert maps[0].memory_bytes == maps[1].memory_bytes
    voxels = 100 * 100 * 200
    assert maps[1].memory_bytes <= 11 * voxels                 # bytes per voxel of the window
    maps[1].follow(1000.0, 1000.0)
    assert maps[1].spec.origin_x == pytest.approx(975.0) and maps[1].memory_bytes == maps[0].memory_bytes
    planner = _planner(big, 50.0)
    planner.progress((1000.0, 1000.0, 5.0), None)
    planner.take_map(_box_points(1010.0, 1011.0, 990.0, 1010.0, 0.0, 20.0))
    found = planner.plan((1000.0, 1000.0, 5.0), (1700.0, 1700.0, 5.0), 0, False)    # ~1 km away
    assert np.allclose(found.points[-1], [1700.0, 1700.0, -5.0])
    assert planner.coarse.memory_bytes < 100_000


def test_refined_part_reaches_the_window_edge_on_an_open_route():
    """No obstacle: the voxel path runs to where the straight route leaves the window (its edge
    less the join inset), then the route goes on straight to the goal."""
    planner = _planner(WORLD)
    start = (20.0, 40.0, 5.0)
    planner.progress(start, None)
    planner.take_map(np.zeros((0, 3)))
    found = planner.plan(start, (180.0, 40.0, 5.0), 0, False)
    planner.adopt(found)
    x_end = planner.vspec.voxel_to_world(*planner.cells[-1])[0]
    x0, _, x1, _ = planner.vspec.grid.bounds
    assert x1 - 6.0 < x_end < x1 and x0 < start[0] < x1
    assert np.all(np.abs(found.points[:, 1] - 40.0) < 1.0)
    assert planner.blocked(len(planner.cells) - 5)              # the refined part used up: replan


def test_a_goal_walled_off_beyond_the_window_is_no_path():
    """Every box the coarse route tries, the whole world last, is closed by a wall across the world:
    A*'s typed failure, whatever the box (the widest one is the world's)."""
    from uv_planning import astar as A2
    planner = _planner(WORLD)
    wall = _box_points(100.0, 101.0, 0.0, 80.0, 0.0, 10.0)
    for y in (15.0, 40.0, 65.0):                                # the window (40 m) sees all of it in turn
        planner.progress((90.0, y, 5.0), None)
        planner.take_map(wall)
    start = (40.0, 40.0, 5.0)
    planner.progress(start, None)
    planner.take_map(np.zeros((0, 3)))
    with pytest.raises(A2.PlanningError):
        planner.coarse_route(start, (180.0, 40.0, 5.0))


# ---- 3-D routes: depth changes between waypoints over relief above the goal's depth (issue 26) ---------

DEEP = VoxelSpec.from_bounds(0.0, 0.0, 200.0, 80.0, 30.0, 0.5)
RIDGE = (100.0, 110.0, 0.0, 80.0, 8.0, 30.0)                   # x, y, depth ranges [m]: from the seabed up to 8 m


def _box_distance(points_xyz, box):
    """Exact distance [m] from ``map`` points (N, 3) to a solid box (x0, x1, y0, y1, d0, d1)."""
    x0, x1, y0, y1, d0, d1 = box
    p = np.column_stack([points_xyz[:, 0], points_xyz[:, 1], -points_xyz[:, 2]])
    lo, hi = np.array([x0, y0, d0]), np.array([x1, y1, d1])
    return np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0), axis=1)


def _seen(planner, points, places):
    """The planner's window at each place (x, y, depth) takes ``points`` (what its sonar would see there)."""
    for place in places:
        planner.progress(place, None)
        planner.take_map(points)


def test_route_climbs_over_a_ridge_above_the_goal_depth():
    """The seabed_transit_3d defect: the next waypoint lies at 16 m beyond a ridge across the whole
    world whose top is at 8 m. In plan view at the goal's depth every column is blocked (the 2.5-D
    route had no way: NoPath), but over the ridge there is water: the geometry says a path keeps
    the passing distance at depths 1–7 m. The plan climbs over it and comes down to the goal."""
    planner = _planner(DEEP)
    ridge = _box_points(*RIDGE)
    _seen(planner, ridge, [(95.0, y, 5.0) for y in (15.0, 40.0, 65.0)])
    start, goal = (40.0, 40.0, 16.0), (180.0, 40.0, 16.0)
    planner.progress(start, None)
    planner.take_map(np.zeros((0, 3)))
    route = planner.coarse_route(start, goal)
    assert route.shape[1] == 3
    over = (route[:, 0] > 100.0 - 2.0) & (route[:, 0] < 110.0 + 2.0)
    assert over.any() and route[over, 2].max() < 8.0 - 1.0       # over the top with the passing distance
    found = planner.plan(start, goal, 0, False)
    pts = found.points
    assert np.allclose(pts[-1], [180.0, 40.0, -16.0])
    assert np.linalg.norm(np.diff(pts, axis=0), axis=1).max() <= 0.25 + 1e-6
    assert _box_distance(pts, RIDGE).min() >= 1.0 - 1e-6        # the whole /plan keeps the passing distance


def test_a_seen_seabed_surface_is_not_passed_under():
    """The sonar sees only the top of the ridge (its surface at 8 m): what lies under it is unknown,
    and unknown is free. The route must not tunnel under the seen surface at the goal's 16 m (the
    seabed is rock): every cell below a seen one in its column counts solid for the coarse route."""
    planner = _planner(DEEP)
    top = _box_points(100.0, 110.0, 0.0, 80.0, 8.0, 8.5)
    _seen(planner, top, [(95.0, y, 5.0) for y in (15.0, 40.0, 65.0)])
    start, goal = (40.0, 40.0, 16.0), (180.0, 40.0, 16.0)
    planner.progress(start, None)
    planner.take_map(np.zeros((0, 3)))
    route = planner.coarse_route(start, goal)
    dense = np.vstack([a + t * (b - a) for a, b in zip(route[:-1], route[1:]) for t in np.linspace(0, 1, 20)])
    under = (dense[:, 0] > 100.0) & (dense[:, 0] < 110.0)
    assert under.any() and dense[under, 2].max() < 8.0 - 1.0


def test_plan_far_joins_where_the_fine_planner_reaches():
    """A route (given) whose stretch in the window ends inside a closed cage of walls the coarse
    route did not know: the refined part ends at the farthest route point the fine A* reached from
    the vehicle, on a passable voxel before the cage, not NoPath; the route goes on from there."""
    planner = _planner(DEEP)
    start, goal = (40.0, 40.0, 10.0), (180.0, 40.0, 10.0)
    planner.progress(start, None)
    outer = _box_points(48.0, 60.0, 34.0, 46.0, 4.0, 16.0)
    xyz = np.column_stack([outer[:, 0], outer[:, 1], -outer[:, 2]])
    hollow = ((xyz[:, 0] > 49.0) & (xyz[:, 0] < 59.0) & (xyz[:, 1] > 35.0) & (xyz[:, 1] < 45.0)
              & (xyz[:, 2] > 5.0) & (xyz[:, 2] < 15.0))
    planner.take_map(outer[~hollow])                           # a shell 1 m thick, 12 m across, round (54, 40, 10)
    route = np.array([[40.0, 40.0, 10.0], [180.0, 40.0, 10.0]])
    found = planner._plan_far(start, goal, 0, False, route)
    planner.adopt(found)
    end = _last_held(planner)
    assert end[0] < 48.0 - 1.0 and abs(end[1] - 40.0) < 1.0     # before the cage, on the route
    assert np.allclose(found.points[-1], [180.0, 40.0, -10.0])
    assert planner.blocked(0)                                  # a short refined part: replanned soon


def _last_held(planner):
    """The last held voxel's centre (x, y, z) [m]."""
    return np.array(planner.vspec.voxel_to_world(*planner.cells[-1]))


def test_seabed_transit_route_from_where_it_failed():
    """config/scenes/long/seabed_transit_3d.yaml, its coarse layer as the sonar would leave it (the
    seabed's surface and the solids, 1 m cells) between the first waypoint and the second: from the
    pose where the 2.5-D route ended the run with NoPath ((188, -1) at 10 m; at the waypoint's 16 m
    the hills close every column round it), the 3-D route reaches the waypoint, and the scene's own
    distance says every point of it keeps the passing distance (2 m)."""
    import yaml

    from uv_planning import astar3d as A3
    from uv_planning.dwa import DwaConfig
    from uv_planning.navigator import NavigatorConfig
    from uv_planning.voxel_parts import Nav3DConfig, VoxelPlanner, resample_polyline
    from uv_sim.scene import parse_scene
    with open('config/scenes/long/seabed_transit_3d.yaml') as f:
        scene = parse_scene(yaml.safe_load(f))
    b = scene.bounds
    world = VoxelSpec.from_bounds(b.x_min, b.y_min, b.x_max, b.y_max, 39.0, 0.25)
    planner = VoxelPlanner(Nav3DConfig(spec=world, window=VoxelWindow.of(world, 50.0, 1.0),
                                       astar=A3.AStar3DConfig(min_depth_m=1.0)))
    planner.configure(NavigatorConfig(dwa=DwaConfig(passing_distance_m=2.0), planning_margin_m=0.3))
    c0, c1 = 170 - 15, 350 - 15                                 # the coarse columns of x 170–350 m
    xs = b.x_min + np.arange(c0, c1) + 0.5
    ys = b.y_min + np.arange(90) + 0.5
    ds = np.arange(39) + 0.5
    seabed = scene.seabed.depth_at(*np.meshgrid(xs, ys))
    solid = ds[:, None, None] >= seabed[None] - 0.5
    occ = solid & ~np.roll(solid, 1, axis=0)                    # the surface the sonar sees
    k, r, c = np.nonzero(np.ones(occ.shape, bool))
    centres = np.column_stack([xs[c], ys[r], -ds[k]])
    occ |= (scene.distance_3d(centres, with_seabed=False) < 0.5).reshape(occ.shape)
    planner.coarse.write((0, 0, c0), occ, 'set')
    planner.deepest_seabed_m = 37.0
    at, goal = (188.0, -1.0, 10.0), (333.333, -8.422, 16.0)
    route = planner.coarse_route(at, goal)
    assert np.allclose(route[-1], [333.5, -8.5, 16.5])          # the waypoint's coarse cell
    dense = resample_polyline(route, 0.25)[3:]                  # from the first cell off the vehicle's
    clearance = scene.distance_3d(np.column_stack([dense[:, :2], -dense[:, 2]]))
    assert clearance.min() >= 2.0


def test_a_box_too_large_for_the_search_merges_layers(monkeypatch):
    """Over COARSE_SEARCH_CELLS the coarse layers are merged (a merged layer occupied where one of
    its own is): the route still climbs over the ridge, clear of it by the passing distance."""
    from uv_planning import voxel_parts
    monkeypatch.setattr(voxel_parts, 'COARSE_SEARCH_CELLS', 60_000)     # the box holds ~190 k cells
    planner = _planner(DEEP)
    _seen(planner, _box_points(*RIDGE), [(95.0, y, 5.0) for y in (15.0, 40.0, 65.0)])
    start, goal = (40.0, 40.0, 16.0), (180.0, 40.0, 16.0)
    planner.progress(start, None)
    planner.take_map(np.zeros((0, 3)))
    route = planner.coarse_route(start, goal)
    dense = np.vstack([a + t * (b - a) for a, b in zip(route[:-1], route[1:]) for t in np.linspace(0, 1, 20)])
    assert abs(dense[-1, 0] - 180.0) < 1.0
    assert _box_distance(np.column_stack([dense[:, :2], -dense[:, 2]]), RIDGE).min() >= 1.0


def test_seabed_bound_judges_only_goals_in_the_window():
    """The altimeter's seabed bound is local: over a hill (seabed at 15 m) the next waypoint at 16 m
    far beyond the window, over another seabed, is not refused (it was: the mission ended there);
    the same depth inside the window still is."""
    planner = _planner(DEEP)
    at = (40.0, 40.0, 7.0)
    planner.progress(at, None)
    planner.take_map(np.zeros((0, 3)))
    for _ in range(5):
        planner.observe_altitude(7.0, 8.0)                     # the seabed confirmed at 15 m
    assert planner.max_depth_m == pytest.approx(14.0)
    assert planner.goal_problem((180.0, 40.0, 16.0)) is None
    assert 'below the seabed bound' in planner.goal_problem((50.0, 40.0, 16.0))
    found = planner.plan(at, (180.0, 40.0, 16.0), 0, False)
    assert np.allclose(found.points[-1], [180.0, 40.0, -16.0])
    planner.adopt(found)
    refined = planner.vspec.voxel_to_world(*planner.cells.T)[2]
    assert -refined.min() <= 14.0 + 0.25                       # in the window, above the bound
