"""The navigator with its 3-D parts, against geometry: the voxel costmap and its windowed update, the
depth profile, the blocked-path trigger, the depth-aware field, and plans over a wall."""

import math

import numpy as np
import pytest
from scipy import ndimage

from uv_planning.astar3d import AStar3DConfig
from uv_planning.grid import LETHAL, VIRTUAL
from uv_planning.navigator import Navigator, NavigatorConfig, Pose
from uv_planning.replanning import path_blocked
from uv_planning.voxel import VoxelSpec
from uv_planning.voxel_parts import (
    DepthClearance,
    Nav3DConfig,
    VoxelPlanner,
    anticipate_depth,
    occupied_from_centres,
    resample_polyline,
    update_voxel_costmap,
    voxel_costmap,
)

SPEC = VoxelSpec.from_bounds(0.0, 0.0, 10.0, 10.0, 8.0, 0.25)


def wall_centres(spec, x_m, top_depth_m):
    """Occupied voxel centres of a wall across y at x = x_m from top_depth_m down."""
    k, r = np.mgrid[0:spec.nz, 0:spec.ny]
    c = np.full(k.shape, int((x_m - spec.origin_x) / spec.resolution))
    keep = spec.layer_depth(k) >= top_depth_m
    x, y, z = spec.voxel_to_world(k[keep], r[keep], c[keep])
    return np.stack([x, y, z], axis=1)


def test_costmap_codes_follow_the_exact_distance_transform():
    rng = np.random.default_rng(0)
    occ = rng.random(SPEC.shape) < 0.002
    cost, dist = voxel_costmap(SPEC, occ, 1.0, 0.5, 2.0)
    exact = ndimage.distance_transform_edt(~occ) * SPEC.resolution
    np.testing.assert_allclose(dist, np.minimum(exact, 2.0), atol=1e-5)
    assert (cost[occ] == LETHAL).all()
    assert (cost[~occ & (exact < 1.0)] == VIRTUAL).all()
    assert (cost[exact >= 1.5] == 0).all()


def test_windowed_update_equals_a_full_rebuild():
    rng = np.random.default_rng(1)
    occ = rng.random(SPEC.shape) < 0.002
    cost, dist = voxel_costmap(SPEC, occ, 1.0, 0.5, 2.0)
    occ2 = occ.copy()
    occ2[10:13, 20:22, 5:9] = True
    occ2[3, 30, 30] = False
    changed = np.nonzero(occ2 != occ)
    box = tuple(v for a in changed for v in (int(a.min()), int(a.max()) + 1))
    update_voxel_costmap(SPEC, occ2, cost, dist, box, 1.0, 0.5, 2.0)
    cost_full, dist_full = voxel_costmap(SPEC, occ2, 1.0, 0.5, 2.0)
    np.testing.assert_array_equal(cost, cost_full)
    np.testing.assert_allclose(dist, dist_full, atol=1e-6)


def test_centres_round_trip_to_their_voxels():
    occ = np.zeros(SPEC.shape, bool)
    occ[2, 5, 7] = occ[30, 39, 0] = True
    k, r, c = np.nonzero(occ)
    pts = np.stack(SPEC.voxel_to_world(k, r, c), axis=1)
    np.testing.assert_array_equal(occupied_from_centres(SPEC, np.vstack([pts, [[99.0, 0, 0]]])), occ)


def test_anticipated_depth_is_slope_limited_and_reaches_each_depth_in_time():
    arc = np.linspace(0.0, 20.0, 81)
    for depth in (np.where(arc >= 10.0, 2.0, 9.0), np.where(arc >= 10.0, 9.0, 2.0)):   # a climb, a dive
        out = anticipate_depth(arc, depth, 0.4)
        assert np.all(np.abs(np.diff(out)) <= 0.4 * np.diff(arc) + 1e-9)
        np.testing.assert_allclose(out[arc >= 10.0], depth[arc >= 10.0])    # reached where needed
        i = np.searchsorted(arc, 10.0) - 1
        assert abs(out[i] - depth[-1]) == pytest.approx(0.4 * (arc[i + 1] - arc[i]))
        assert abs(out[0] - depth[-1]) == pytest.approx(min(abs(depth[0] - depth[-1]), 0.4 * 10.0))


def test_resampled_polyline_keeps_vertices_and_spacing():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, -1.0]])
    out = resample_polyline(pts, 0.25)
    assert np.all(np.linalg.norm(np.diff(out, axis=0), axis=1) <= 0.25 + 1e-9)
    for p in pts:
        assert np.min(np.linalg.norm(out - p, axis=1)) < 1e-12


def test_blocked_path_only_for_newly_impassable_voxels_ahead():
    cost = np.zeros(SPEC.shape, np.int8)
    cells = np.array([[4, 1, 1], [4, 1, 2], [4, 1, 3]])
    planned = cost[cells[:, 0], cells[:, 1], cells[:, 2]]
    assert not path_blocked(cost, cells, planned, 0)
    cost[4, 1, 3] = VIRTUAL
    assert path_blocked(cost, cells, planned, 1)
    cost[4, 1, 3] = 0
    cost[4, 1, 1] = LETHAL
    assert not path_blocked(cost, cells, planned, 1)          # behind the vehicle


def navigator(min_depth=1.0):
    """The navigator with the 3-D parts; the vehicle is at 5 m depth in the calls below."""
    cfg3d = Nav3DConfig(spec=SPEC, astar=AStar3DConfig(min_depth_m=min_depth))
    return Navigator(NavigatorConfig(planning_margin_m=0.3), VoxelPlanner(cfg3d), DepthClearance(cfg3d))


def pose3d(x, y, depth, t=0.0):
    return Pose(x, y, 0.0, 0.0, 0.0, t, depth_m=depth)


def test_plan_goes_over_a_wall_with_clearance_and_below_the_minimum_depth():
    nav = navigator()
    centres = wall_centres(SPEC, 5.0, 4.0)
    nav.set_goal(9.0, 5.0, z=-5.0)
    nav.take_map(0.0, centres, 0.0)
    out = nav.replan(0.0, (1.0, 5.0, 5.0))
    pts = out.plan
    assert pts is not None and pts.shape[1] == 3 and len(pts) > 2
    np.testing.assert_allclose(pts[-1], [9.0, 5.0, -5.0])
    d = np.min(np.linalg.norm(pts[:, None, :] - centres[None, :, :], axis=2), axis=1)
    assert d.min() >= 2.0 - 1e-6                               # the passing distance to sensed voxels
    assert (-pts[:, 2] >= 1.0 - SPEC.resolution / 2).all()     # min_depth_m (layer centres)
    assert (-pts[:, 2]).min() <= 4.0 - 2.0                       # over the top


def test_goal_z_zero_keeps_the_depth_and_reached_is_3d():
    nav = navigator()
    nav.set_goal(2.0, 2.0, at=(2.0, 2.0, 5.0), z=0.0)
    assert nav.goal_depth_m == 5.0
    nav.take_map(0.0, np.zeros((0, 3)), 0.0)
    nav.step(0.0, pose3d(2.0, 2.0, 5.0))
    assert nav.reached
    nav.set_goal(2.0, 2.0, z=-7.0)
    assert nav.goal_depth_m == 7.0 and not nav.reached
    nav.step(0.1, pose3d(2.0, 2.0, 5.0, t=0.1))
    assert not nav.reached                                      # 2 m above the goal


def test_a_depth_keeping_goal_sent_before_any_pose_takes_the_first_depth():
    nav = navigator()
    nav.set_goal(9.0, 5.0)                                      # z = 0, the depth not known yet
    assert math.isnan(nav.goal_depth_m)
    nav.take_map(0.0, np.zeros((0, 3)), 0.0)
    out = nav.replan(0.0, (1.0, 5.0, 4.0))
    assert nav.goal_depth_m == 4.0 and out.plan is not None
    np.testing.assert_allclose(out.plan[-1], [9.0, 5.0, -4.0])


def test_local_plan_carries_the_path_depth_and_the_field_reads_3d_distance():
    nav = navigator()
    centres = wall_centres(SPEC, 5.0, 4.0)
    nav.set_goal(9.0, 5.0, z=-5.0)
    nav.take_map(0.0, centres, 0.0)
    nav.replan(0.0, (1.0, 5.0, 5.0))
    out = nav.step(0.0, pose3d(1.0, 5.0, 5.0))
    assert out.local is not None and out.local.shape[1] == 3
    j = nav.reference.tree.query(out.local[:, :2])[1]
    np.testing.assert_allclose(out.local[:, 2], -nav.path_depth_m[j])
    # The field: 3-D distance to the wall at the vehicle's depth (the wall's voxel centres at x = 5.125).
    field = nav.clearance.field_now
    d = field.at(np.array([3.0]), np.array([5.0]), np.array([1.0]))
    assert d[0] == pytest.approx(min(math.hypot(5.125 - 3.125, 4.125 - 1.125), field.distance_m.max()), abs=1e-5)


def test_speed_limit_falls_with_the_depth_error():
    nav = navigator()
    nav.set_goal(9.0, 5.0, z=-5.0)
    nav.take_map(0.0, wall_centres(SPEC, 5.0, 4.0), 0.0)
    nav.replan(0.0, (1.0, 5.0, 5.0))
    i = nav.reference.nearest_index(1.0, 5.0)
    on_path = pose3d(1.0, 5.0, nav.path_depth_m[i])
    assert nav.clearance.speed_limit_mps(on_path, nav.route) == nav.cfg.dwa.max_speed_mps
    below = pose3d(1.0, 5.0, nav.path_depth_m[i] + 5.0)
    assert nav.clearance.speed_limit_mps(below, nav.route) == pytest.approx(nav.cfg.dwa.max_speed_mps * 0.15)


def test_unreachable_goal_fails_typed_with_an_empty_3d_plan():
    nav = navigator()
    k, r, c = np.mgrid[0:SPEC.nz, 0:SPEC.ny, 0:SPEC.nx]
    x, y, z = SPEC.voxel_to_world(k, r, c)
    shell = (np.abs(np.maximum(np.abs(x - 8.0), np.abs(y - 8.0)) - 1.5) < 0.2)
    centres = np.stack([x[shell], y[shell], z[shell]], axis=1)   # a box around the goal, every depth
    nav.set_goal(8.0, 8.0, z=-5.0)
    nav.take_map(0.0, centres, 0.0)
    out = nav.replan(0.0, (1.0, 1.0, 5.0))
    assert nav.failure in ('NoPath', 'GoalOccupied')
    assert out.plan is not None and out.plan.shape == (0, 3)
