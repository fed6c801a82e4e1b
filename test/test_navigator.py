"""The planner's behaviour without ROS: states, replanning, stale inputs, grids that change."""

import math

import numpy as np
import pytest

from uv_common.status import Level, NavState, PlannerStatus
from uv_planning.astar import AStarConfig
from uv_planning.dwa import DwaConfig
from uv_planning.grid import LETHAL, GridSpec
from uv_planning.grid_parts import FlatClearance, GridMap, GridPlanner
from uv_planning.navigator import Navigator, NavigatorConfig, Pose

SPEC = GridSpec(0.0, 0.0, 0.1, 100, 100)                          # 10 m × 10 m
FREE = np.zeros(SPEC.shape, np.int8)


def config(**kw):
    return NavigatorConfig(dwa=DwaConfig(passing_distance_m=0.5), planning_margin_m=0.1, **kw)


def grid_navigator(cfg):
    """The navigator with the 2-D parts (A* on the grid, its distance field)."""
    return Navigator(cfg, GridPlanner(), FlatClearance())


def published(st):
    """The status as a reader gets it: through its key/values."""
    return PlannerStatus.from_key_values(st.to_key_values(), st.level, st.message)


def pose(x, y, yaw=0.0, v=0.0, t=0.0):
    return Pose(x, y, yaw, v, 0.0, t)


def on_grid(spec, pts):
    r, c = spec.world_to_cell(pts[:, 0], pts[:, 1])
    return bool(np.all(spec.in_bounds(r, c)))


def following(t_s=0.0):
    """A navigator with a costmap taken at ``t_s``, a goal at (8, 8) and its plan from (1, 1)."""
    nav = grid_navigator(config())
    nav.take_map(t_s, GridMap(FREE, SPEC), t_s)
    out = nav.set_goal(8.0, 8.0, 0.0, (1.0, 1.0))
    assert out.plan is not None and len(out.plan) > 10
    return nav


def test_states_from_waiting_to_reached():
    nav = grid_navigator(config())
    assert nav.state is NavState.WAITING and published(nav.status()).state is NavState.WAITING
    assert nav.step(0.0, pose(1, 1)).local is None                # no goal: nothing to publish
    nav.take_map(0.0, GridMap(FREE, SPEC), 0.0)
    out = nav.set_goal(8.0, 8.0, 0.0, (1.0, 1.0))
    assert nav.state is NavState.FOLLOWING and nav.replans == 1
    assert out.plan[-1] == pytest.approx([8.0, 8.0])              # ends on the goal itself
    assert [(e.level, e.text) for e in out.events][0] == ('info', 'goal (8.00, 8.00)')
    step = nav.step(0.1, pose(1.0, 1.0, math.pi / 4, t=0.1))
    assert step.local is not None and len(step.local) > 2 and step.local[0] == pytest.approx([1.0, 1.0])
    assert nav.set_goal(8.0, 8.0, 0.2, (1.0, 1.0)).events == []   # the same goal again: nothing new
    near = nav.step(0.2, pose(7.8, 8.0, v=0.05, t=0.2))
    assert nav.state is NavState.REACHED and near.diagnostics and len(near.local) == 0
    st = published(nav.status())
    assert (st.level, st.message) == (Level.OK, 'goal reached')
    assert (st.state, st.result, st.replans, st.goal_tolerance_m) == (NavState.REACHED, 'reached', 1, 0.5)
    assert st.plans == 1 and 0.0 < st.planning_ms_median <= st.planning_ms_max


def test_unreachable_goal_fails_stops_and_recovers_when_the_wall_opens():
    nav = following()
    walled = FREE.copy()
    walled[:, 50] = LETHAL
    nav.take_map(0.5, GridMap(walled, SPEC), 0.5)
    out = nav.replan(0.5, (1.0, 1.0))
    assert nav.state is NavState.FAILED and nav.failure == 'NoPath'
    assert len(out.plan) == 0 and len(out.local) == 0 and out.diagnostics
    st = published(nav.status())
    assert (st.level, st.message, st.result) == (Level.ERROR, 'no path: NoPath', 'NoPath')
    assert len(nav.step(0.6, pose(1, 1, t=0.6)).local) == 0
    nav.take_map(1.0, GridMap(FREE, SPEC), 1.0)
    again = nav.replan(1.0, (1.0, 1.0))                           # a failure forces a plan
    assert nav.state is NavState.FOLLOWING and len(again.plan) > 10
    assert 'path found again' in [e.text for e in again.events]


def test_goal_stamped_after_the_costmap_waits_for_the_next_one():
    nav = following(t_s=10.0)
    assert nav.set_goal(8.0, 2.0, 10.5, (1.0, 1.0)).plan is None  # for a later map
    nav.take_map(10.25, GridMap(FREE, SPEC), 10.25)
    assert nav.replan(10.25, (1.0, 1.0)).plan is None
    nav.take_map(10.5, GridMap(FREE, SPEC), 10.5)
    assert nav.replan(10.5, (1.0, 1.0)).plan[-1] == pytest.approx([8.0, 2.0])


def test_grid_of_another_size_resolution_or_origin_is_planned_on_anew():
    nav = following()
    for t, spec in enumerate([GridSpec(0.0, 0.0, 0.2, 50, 50),      # coarser, same area
                              GridSpec(-5.0, -5.0, 0.1, 200, 200),  # larger, shifted origin
                              GridSpec(0.0, 0.0, 0.1, 100, 100)], start=1):
        nav.take_map(float(t), GridMap(np.zeros(spec.shape, np.int8), spec), float(t))
        out = nav.replan(float(t), (1.0, 1.0))
        assert out.plan is not None and on_grid(spec, out.plan) and out.plan[-1] == pytest.approx([8.0, 8.0])
        assert nav.state is NavState.FOLLOWING
    empty = GridSpec(0.0, 0.0, 0.1, 0, 0)                          # 0 × 0: nowhere to plan
    nav.take_map(4.0, GridMap(np.zeros(empty.shape, np.int8), empty), 4.0)
    out = nav.replan(4.0, (1.0, 1.0))
    assert nav.state is NavState.FAILED and len(out.plan) == 0
    assert len(nav.step(4.05, pose(1, 1, t=4.05)).local) == 0
    nav.take_map(4.5, GridMap(FREE, SPEC), 4.5)
    assert len(nav.replan(4.5, (1.0, 1.0)).plan) > 10 and nav.state is NavState.FOLLOWING


def test_static_map_is_replanned_on_by_the_control_step():
    nav = grid_navigator(config())
    nav.take_map(0.0, GridMap(FREE, SPEC), 0.0)                         # published once
    nav.set_goal(8.0, 8.0, 0.0)                                    # no pose yet: no plan
    assert nav.replans == 0
    early = nav.step(1.0, pose(1, 1, t=1.0))
    assert len(early.local) == 0 and nav.replans == 0              # costmap events may still come
    late = nav.step(2.0, pose(1, 1, t=2.0))                        # costmap_timeout_s: a static map
    assert late.plan is not None and len(late.local) > 2 and nav.stale is None
    for t in (30.0, 300.0):
        assert len(nav.step(t, pose(1, 1, t=t)).local) > 2 and nav.status().level is Level.OK


def test_a_mapper_that_stops_publishing_stops_the_vehicle_until_it_is_back():
    nav = following()
    for t in (0.5, 1.0):                                           # publishing regularly
        nav.take_map(t, GridMap(FREE, SPEC), t)
        nav.replan(t, (1.0, 1.0))
    assert len(nav.step(1.1, pose(1, 1, t=1.1)).local) > 2
    stale = nav.step(3.0, pose(1, 1, t=3.0))                      # 2 s without a costmap
    assert len(stale.local) == 0 and stale.plan is None and stale.diagnostics
    assert [e.level for e in stale.events] == ['warning'] and 'costmap' in stale.events[0].text
    assert nav.status().level is Level.ERROR and published(nav.status()).stale_input == 'costmap'
    assert nav.state is NavState.FOLLOWING                         # the goal is kept
    assert nav.step(3.1, pose(1, 1, t=3.1)).events == []           # said once
    nav.take_map(4.0, GridMap(FREE, SPEC), 4.0)                         # the mapper is back
    back = nav.step(4.1, pose(1, 1, t=4.1))
    assert len(back.local) > 2 and back.diagnostics and nav.stale is None and nav.status().level is Level.OK


def test_stale_or_missing_odometry_stops_the_vehicle():
    nav = following()
    assert len(nav.step(0.5, pose(1, 1, t=0.45)).local) > 2
    out = nav.step(1.5, pose(1, 1, t=0.45))                        # the last pose 1.05 s old
    assert len(out.local) == 0 and nav.stale == 'odometry' and 'odometry' in out.events[0].text
    assert len(nav.step(1.6, pose(1, 1, t=1.55)).local) > 2 and nav.stale is None
    blind = following()
    assert blind.step(0.0, None).local is None                     # no odometry yet
    assert len(blind.step(1.0, None).local) == 0 and blind.stale == 'odometry'


def test_no_admissible_rollout_then_recovery_turn_then_replan():
    cfg = NavigatorConfig(dwa=DwaConfig(passing_distance_m=0.5), planning_margin_m=0.1,
                          stuck_timeout_s=0.3, recovery_duration_s=0.5)
    nav = grid_navigator(cfg)
    wall = FREE.copy()
    wall[5:95, 25] = LETHAL                                        # 1 m ahead of (1.5, 5)
    nav.take_map(0.0, GridMap(wall, SPEC), 0.0)
    nav.set_goal(8.0, 5.0, 0.0, (1.5, 5.0))
    assert nav.reference is not None
    fast = pose(1.5, 5.0, yaw=0.0, v=1.0, t=0.0)                    # 1 m/s at the wall: cannot brake
    first = nav.step(0.0, fast)
    assert len(first.local) == 0 and nav.state is NavState.RECOVERING and first.diagnostics
    nav.step(0.1, Pose(1.5, 5.0, 0.0, 1.0, 0.0, 0.1))
    turn = nav.step(0.3, Pose(1.5, 5.0, 0.0, 1.0, 0.0, 0.3))       # stuck 0.3 s: recovery starts
    assert 'recovery' in turn.events[0].text
    spin = nav.step(0.4, Pose(1.5, 5.0, 0.0, 0.0, 0.0, 0.4))
    bearing = math.atan2(*(spin.local[1] - spin.local[0])[::-1])
    assert bearing == pytest.approx(2 * math.pi / 3) and nav.state is NavState.RECOVERING
    done = nav.step(0.8, Pose(1.5, 5.0, 0.0, 0.0, 0.0, 0.8))        # recovery over: forced replan
    assert 'recovery done, replanning' in [e.text for e in done.events] and done.plan is not None
    assert len(done.local) > 2 and nav.state is NavState.FOLLOWING


def test_configure_keeps_the_path_and_unknown_heuristics_are_refused():
    nav = following()
    cells = nav.planner.cells.copy()
    nav.configure(config(replan_rate_hz=5.0), AStarConfig(heuristic='euclidean'))
    assert np.array_equal(nav.planner.cells, cells) and nav.critics is not None and nav.policy.rate_hz == 5.0
    assert nav.planner.astar.heuristic == 'euclidean' and nav.planner.astar.goal_tolerance_m == 0.5
    with pytest.raises(ValueError, match='bogus'):
        AStarConfig(heuristic='bogus')


# ---- one navigator, either parts --------------------------------------------------------------
# The state machine, the replanning policy, stale inputs and the goal logic are written once; the
# same scenario runs on the 2-D grid parts and on the 3-D voxel parts.

def grid_case():
    """(navigator, free map, map walling the goal in, goal z) on a 10 m grid."""
    walled = FREE.copy()
    walled[:, 50] = LETHAL
    return grid_navigator(config()), GridMap(FREE, SPEC), GridMap(walled, SPEC), -2.0


def voxel_case():
    """The same on a 10 m × 10 m × 8 m voxel grid: a wall across x = 5 m at every depth."""
    from uv_planning.voxel import VoxelSpec
    from uv_planning.voxel_parts import DepthClearance, Nav3DConfig, VoxelPlanner
    spec = VoxelSpec.from_bounds(0.0, 0.0, 10.0, 10.0, 8.0, 0.25)
    k, r = np.mgrid[0:spec.nz, 0:spec.ny]
    x, y, z = spec.voxel_to_world(k.ravel(), r.ravel(), np.full(k.size, 20))
    wall = np.stack([x, y, z], axis=1)
    cfg3d = Nav3DConfig(spec=spec)
    nav = Navigator(config(), VoxelPlanner(cfg3d), DepthClearance(cfg3d))
    return nav, np.zeros((0, 3)), wall, -2.0


@pytest.mark.parametrize('case', [grid_case, voxel_case], ids=['grid', 'voxels'])
def test_the_same_navigator_follows_fails_recovers_and_stops_on_a_stale_map(case):
    nav, free, walled, z = case()
    columns = nav.planner.point_columns
    assert nav.state is NavState.WAITING
    nav.take_map(0.0, free, 0.0)
    out = nav.set_goal(8.0, 8.0, 0.0, (1.0, 1.0, 2.0), z=z)
    assert nav.state is NavState.FOLLOWING and out.plan.shape[1] == columns
    assert out.plan[-1][:2] == pytest.approx([8.0, 8.0])
    step = nav.step(0.1, Pose(1.0, 1.0, math.pi / 4, 0.0, 0.0, 0.1, depth_m=2.0))
    assert len(step.local) > 2
    nav.take_map(0.5, walled, 0.5)                                  # the goal walled in
    fail = nav.replan(0.5, (1.0, 1.0, 2.0))
    assert nav.state is NavState.FAILED and fail.plan.shape == (0, columns) and fail.diagnostics
    assert nav.status().level is Level.ERROR
    nav.take_map(1.0, free, 1.0)                                    # open again; regular now
    again = nav.replan(1.0, (1.0, 1.0, 2.0))
    assert nav.state is NavState.FOLLOWING and 'path found again' in [e.text for e in again.events]
    stale = nav.step(3.0, Pose(1.0, 1.0, 0.0, 0.0, 0.0, 3.0, depth_m=2.0))  # 2 s without a map
    assert len(stale.local) == 0 and nav.stale == 'costmap' and nav.state is NavState.FOLLOWING
    nav.take_map(3.5, free, 3.5)
    assert len(nav.step(3.6, Pose(1.0, 1.0, 0.0, 0.0, 0.0, 3.6, depth_m=2.0)).local) > 2
    near = nav.step(3.7, Pose(7.9, 8.0, 0.0, 0.05, 0.0, 3.7, depth_m=2.0))
    assert nav.state is NavState.REACHED and len(near.local) == 0 and near.diagnostics


def test_the_parts_are_chosen_once_from_the_mode_parameter():
    from uv_planning.planner_node import PARAMS
    from uv_planning.planner_setup import build_navigator
    from uv_planning.voxel_parts import DepthClearance, VoxelPlanner
    p = {row.name: row.default for row in PARAMS}
    flat = build_navigator(p)
    assert isinstance(flat.planner, GridPlanner) and isinstance(flat.clearance, FlatClearance)
    deep = build_navigator({**p, 'mode': '3d'})
    assert isinstance(deep.planner, VoxelPlanner) and isinstance(deep.clearance, DepthClearance)
    assert deep.planner.astar.max_expansions == flat.planner.astar.max_expansions == 5_000_000
    assert deep.planner.astar.goal_tolerance_m == flat.planner.astar.goal_tolerance_m == deep.cfg.goal_tolerance_m


def test_the_local_plan_never_runs_past_an_obstacle_sensed_after_the_path_was_planned():
    """The path was planned before a post was seen; the post, now sensed, stands 0.3 m from it,
    beyond the rollouts' reach but within the stretch of path the local plan continues with.  The
    regulator drives a local plan at full speed up to its end, so no point of it may pass the
    post closer than the passing distance (the truth: distance to the disc)."""
    passing = 1.0
    cfg = NavigatorConfig(dwa=DwaConfig(passing_distance_m=passing), planning_margin_m=0.1, replan_rate_hz=0.0)
    nav = grid_navigator(cfg)
    nav.take_map(0.0, GridMap(FREE, SPEC), 0.0)
    assert nav.set_goal(9.5, 5.05, 0.0, (0.5, 5.05)).plan is not None     # straight east along y = 5.05
    centre, radius = np.array([5.5, 5.65]), 0.3
    x, y = SPEC.cell_to_world(*np.indices(SPEC.shape))
    post = FREE.copy()
    post[np.hypot(x - centre[0], y - centre[1]) <= radius] = LETHAL
    nav.take_map(0.1, GridMap(post, SPEC), 0.1)                          # sensed now, no replan yet
    local = nav.step(0.1, Pose(0.5, 5.05, 0.0, 1.0, 0.0, 0.1)).local
    assert len(local) > 2 and local[-1][0] > 2.0                         # it goes on east ...
    clearance = np.hypot(local[:, 0] - centre[0], local[:, 1] - centre[1]) - radius
    assert clearance.min() >= passing - 0.1, (clearance.min(), local[-1])   # ... short of the post
