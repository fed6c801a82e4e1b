"""The dynamic window and A* against moving obstacles' predicted tracks (no ROS).

The truths are geometric: closest approaches of straight rollouts to constant-velocity tracks
computed in closed form, corridors that stay open, the safest rollout found by brute force.
"""

import math

import numpy as np
import pytest

from uv_planning import astar as A
from uv_planning.dwa import (
    BrakingClearance,
    Critics,
    DistanceField,
    DwaConfig,
    PathReference,
    RolloutContext,
    dwa_step,
    make_critics,
    rollout,
)
from uv_planning.grid import LETHAL, VIRTUAL, GridSpec, obstacle_distance_m
from uv_planning.grid_parts import FlatClearance, GridMap, GridPlanner
from uv_planning.moving import (
    MovingConfig,
    MovingObstacles,
    PredictedClearance,
    PredictedClearanceCritic,
    SafestRollout,
    band_cells,
    band_mask,
    band_voxels,
    predicted_clearance_numpy,
    with_band,
)
from uv_planning.navigator import Navigator, NavigatorConfig, Pose
from uv_planning.tracks import Track, TrackSet
from uv_planning.voxel import VoxelSpec

SPEC = GridSpec.from_bounds(-10, -20, 40, 20, 0.25)
FREE_FIELD = DistanceField(SPEC, obstacle_distance_m(np.zeros(SPEC.shape, bool), SPEC))
PASSING_M = 2.0
CFG = DwaConfig()


def straight_path():
    return PathReference(np.stack([np.linspace(0, 35, 141), np.zeros(141)], axis=1))


def context(ro, cfg=CFG):
    path = straight_path()
    return RolloutContext(rollouts=ro, rollout_dt_s=cfg.rollout_dt_s, path=path, target_xy=path.points[8],
                          arc_now_m=0.0, field=FREE_FIELD, here_m=100.0, limit_m=PASSING_M)


def moving_with(tracks, now_s=0.0, at=(0.0, 0.0, 2.0), vertical=False, depths=None, margin_m=0.0):
    m = MovingObstacles(MovingConfig(track_margin_m=margin_m), PASSING_M, vertical)
    assert m.take(tracks, now_s)
    m.begin(now_s, at, depths)
    return m


def straight(v_mps=1.0, cfg=CFG):
    return rollout(0.0, 0.0, 0.0, np.array([v_mps]), np.array([0.0]), cfg.predict_time_s, cfg.rollout_dt_s)


def closest_approach_straight(v_mps, p0, vel, horizon_s, radius_m):
    """Least distance [m] over t in [0, horizon] between (v t, 0) and p0 + vel t, less the radius."""
    r0 = np.asarray(p0[:2], float)
    dv = np.asarray(vel[:2], float) - np.array([v_mps, 0.0])
    t = np.clip(-(r0 @ dv) / (dv @ dv), 0.0, horizon_s) if dv @ dv > 0 else 0.0
    return float(np.linalg.norm(r0 + t * dv)) - radius_m


def test_a_rollout_toward_where_the_obstacle_will_be_is_inadmissible_although_it_is_far_now():
    # A vessel 6.7 m away now, crossing at 2 m/s, reaches (3, 0) at t = 3 s, when the vehicle
    # going straight at 1 m/s does: closest approach 0 (analytic), at the rollout's last point.
    track = Track(7, 0.0, (3.0, -6.0, 0.0), (0.0, 2.0, 0.0), 0.5)
    moving = moving_with(TrackSet.of(0.0, [track]))
    assert math.hypot(3.0, 6.0) - 0.5 > 3 * PASSING_M          # far now
    ctx = context(straight(1.0))
    truth = closest_approach_straight(1.0, track.position_m, track.velocity_mps, 3.0, 0.5)
    assert truth == pytest.approx(-0.5)
    clear, which = moving.clearance(ctx)
    assert clear.min() == pytest.approx(truth, abs=1e-3)        # the 'straight' arc bends < 0.5 mm
    assert which.max() == 0
    verdict = PredictedClearance(moving).check(ctx)
    assert not verdict.admissible[0]
    # Against where it is now (the static view), the same rollout would be clear all along.
    now = np.hypot(ctx.rollouts.x - 3.0, ctx.rollouts.y + 6.0) - 0.5
    assert now.min() > PASSING_M


def test_a_rollout_that_passes_behind_a_crossing_obstacle_is_admissible():
    # Crossing at x = 3 from y = -1 at 2 m/s: it is past the vehicle's line before the vehicle
    # comes; closest approach at t = 1 s, sqrt(5) less the radius (analytic) > passing distance.
    track = Track(3, 0.0, (3.0, -1.0, 0.0), (0.0, 2.0, 0.0), 0.1)
    moving = moving_with(TrackSet.of(0.0, [track]))
    ctx = context(straight(1.0))
    truth = closest_approach_straight(1.0, track.position_m, track.velocity_mps, 3.0, 0.1)
    assert truth == pytest.approx(math.sqrt(5.0) - 0.1)
    clear, _ = moving.clearance(ctx)
    assert clear.min() == pytest.approx(truth, abs=1e-3)        # t = 1 s is a rollout point
    assert PredictedClearance(moving).check(ctx).admissible[0]
    # Now, the same vessel is within the passing distance of the rollout's start region: a
    # clearance against its present position would have refused the rollout.
    now = np.hypot(ctx.rollouts.x - 3.0, ctx.rollouts.y + 1.0) - 0.1
    assert now.min() < PASSING_M


def test_the_compiled_clearance_equals_the_numpy_one_with_time_offsets_and_margins():
    rng = np.random.default_rng(3)
    cfg = DwaConfig()
    ro = rollout(0.5, -0.2, 0.3, rng.uniform(0, 1, 60), rng.uniform(-0.8, 0.8, 60), cfg.predict_time_s,
                 cfg.rollout_dt_s)
    tracks = TrackSet.of(9.6, [Track(i, 9.6, tuple(rng.uniform(-8, 8, 3)), tuple(rng.uniform(-1, 1, 3)),
                                     float(rng.uniform(0.2, 2))) for i in range(5)])
    depths = np.full(ro.x.shape, 2.0) + 0.1 * np.arange(ro.x.shape[1])[None, :]

    class Depths:
        def rollout_depths(self, x, y):
            return depths

    for vertical in (False, True):
        m = moving_with(tracks, now_s=10.0, vertical=vertical, depths=Depths(), margin_m=0.3)
        clear, _ = m.clearance(context(ro))
        t = 10.0 + cfg.rollout_dt_s * np.arange(1, ro.x.shape[1] + 1)
        ref = predicted_clearance_numpy(ro.x, ro.y, -depths if vertical else None, t, tracks, 0.3)
        np.testing.assert_allclose(clear, ref, rtol=0, atol=1e-9)


def test_3d_a_vessel_passing_overhead_is_admissible_by_depth_but_not_in_2d():
    # Head-on along the vehicle's line, at the surface (z = 0), radius 1 m; the vehicle at 4.5 m:
    # 3-D clearance 4.5 − 1 = 3.5 m at the crossing (> passing), horizontal 0.
    track = Track(1, 0.0, (6.0, 0.0, 0.0), (-1.0, 0.0, 0.0), 1.0)

    class Depths:
        def rollout_depths(self, x, y):
            return np.full(np.shape(x), 4.5)

    ctx = context(straight(1.0))
    m3 = moving_with(TrackSet.of(0.0, [track]), at=(0.0, 0.0, 4.5), vertical=True, depths=Depths())
    clear3, _ = m3.clearance(ctx)
    assert clear3.min() == pytest.approx(4.5 - 1.0, abs=1e-6)
    assert PredictedClearance(m3).check(ctx).admissible[0]
    m2 = moving_with(TrackSet.of(0.0, [track]), at=(0.0, 0.0, 4.5), vertical=False)
    assert not PredictedClearance(m2).check(ctx).admissible[0]
    # At 2.5 m (1.5 m under its keel) the 3-D check refuses it too.

    class Shallow:
        def rollout_depths(self, x, y):
            return np.full(np.shape(x), 2.5)

    m_shallow = moving_with(TrackSet.of(0.0, [track]), at=(0.0, 0.0, 2.5), vertical=True, depths=Shallow())
    assert not PredictedClearance(m_shallow).check(ctx).admissible[0]


def moving_critics(moving, cfg=CFG):
    return Critics(cfg, FREE_FIELD, parts=[*make_critics(cfg), PredictedClearanceCritic(2.0, moving, 4.0)],
                   checks=[BrakingClearance(cfg.accel_mps2, cfg.control_period_s), PredictedClearance(moving)],
                   fallback=SafestRollout(moving))


def test_the_dwa_prefers_rollouts_that_keep_clear_of_a_crossing_obstacle():
    # A crossing track that the straight rollout would meet: the window chooses an admissible
    # rollout (slower, or turning), whose predicted clearance keeps the passing distance.
    track = Track(7, 0.0, (3.0, -4.5, 0.0), (0.0, 1.0, 0.0), 0.1)
    moving = moving_with(TrackSet.of(0.0, [track]))
    straight_ctx = context(straight(1.0))
    assert not PredictedClearance(moving).check(straight_ctx).admissible[0]
    moving.begin(0.0, (0.0, 0.0, 2.0), None)
    res = dwa_step(0.0, 0.0, 0.0, 1.0, 0.0, straight_path(), moving_critics(moving))
    assert not res.fallback and res.admissible.any() and not res.admissible.all()
    traj = res.trajectory
    t = 0.1 * np.arange(len(traj))
    px, py = 3.0 + 0 * t, -4.5 + 1.0 * t
    assert (np.hypot(traj[:, 0] - px, traj[:, 1] - py) - 0.1).min() >= PASSING_M - 1e-6
    assert res.w_radps > 0.0                                   # away from it: to port, ahead of its path


def test_the_safe_action_when_nothing_is_admissible_maximises_the_predicted_clearance():
    # A vessel faster than the vehicle comes straight at it (3 m/s, 5 m away): no rollout keeps
    # 2 m; the fallback takes the rollout of the largest least predicted clearance (brute force).
    cfg = DwaConfig()
    track = Track(42, 0.0, (5.5, 0.0, 0.0), (-3.0, 0.0, 0.0), 0.5)
    moving = moving_with(TrackSet.of(0.0, [track]))
    res = dwa_step(0.0, 0.0, 0.0, 1.0, 0.0, straight_path(), moving_critics(moving))
    assert res.fallback and not res.admissible.any()
    assert moving.avoiding is not None and moving.avoiding.track_id == 42
    # The brute force over the same window.
    vs = np.linspace(1.0 - cfg.accel_mps2 * cfg.control_period_s, 1.0, cfg.v_samples)
    ws = np.linspace(-cfg.yaw_accel_radps2 * cfg.control_period_s, cfg.yaw_accel_radps2 * cfg.control_period_s,
                     cfg.w_samples)
    vv, ww = (a.ravel() for a in np.meshgrid(vs, ws, indexing='ij'))
    ro = rollout(0.0, 0.0, 0.0, vv, ww, cfg.predict_time_s, cfg.rollout_dt_s)
    t = cfg.rollout_dt_s * np.arange(1, ro.x.shape[1] + 1)
    least = predicted_clearance_numpy(ro.x, ro.y, None, t, TrackSet.of(0.0, [track]), 0.0).min(axis=1)
    assert moving.avoiding.predicted_clearance_m == pytest.approx(least.max(), abs=1e-9)
    straight_i = int(np.argmin(np.abs(ww) + np.abs(vv - 1.0)))
    assert least[res.best] > least[straight_i] + 0.1          # it turns away, not on
    assert abs(res.w_radps) > 0.1


def test_the_safe_action_moves_away_step_after_step():
    # Closed loop of the window alone: a 2 m/s vessel head-on; the vehicle turns away each period;
    # its clearance to the vessel's true position stays above what driving on gives (collision).
    track0 = Track(5, 0.0, (9.0, 0.3, 0.0), (-2.0, 0.0, 0.0), 0.5)
    x, y, yaw, v, w = 0.0, 0.0, 0.0, 1.0, 0.0
    closest = np.inf
    for i in range(60):
        now = 0.1 * i
        seen = Track(5, now, tuple(track0.position_at(now)), track0.velocity_mps, 0.5)
        moving = moving_with(TrackSet.of(now, [seen]), now_s=now, at=(x, y, 2.0))
        res = dwa_step(x, y, yaw, v, w, straight_path(), moving_critics(moving))
        v, w = res.v_mps, res.w_radps
        ro = rollout(x, y, yaw, np.array([v]), np.array([w]), 0.1, 0.1)
        x, y, yaw = ro.x[0, -1], ro.y[0, -1], ro.yaw[0, -1]
        q = np.asarray(track0.position_at(now + 0.1))
        closest = min(closest, math.hypot(x - q[0], y - q[1]) - 0.5)
    assert closest > 0.5 * PASSING_M                          # driving straight on: 0 (collision)


def test_a_soft_band_does_not_close_a_corridor():
    # A 6 m wide corridor (walls at y = ±3) that a track crosses: its band covers the corridor's
    # width, yet A* plans through it (soft cost, never a wall), and costlier than without it.
    spec = GridSpec.from_bounds(0, -10, 40, 10, 0.25)
    vals = np.zeros((spec.height, spec.width), np.int8)
    _, ys = spec.cell_to_world(np.arange(spec.height), 0)
    vals[np.abs(ys) >= 3.0, :] = LETHAL
    planner = GridPlanner(A.AStarConfig())
    cfg = NavigatorConfig(dwa=DwaConfig(passing_distance_m=1.0), planning_margin_m=0.0)
    planner.configure(cfg)
    planner.take_map(GridMap(vals, spec))
    bare = planner.plan((2.0, 0.0, 0.0), (38.0, 0.0, 0.0), 0, False)
    track = Track(1, 0.0, (20.0, -2.0, 0.0), (0.0, 1.0, 0.0), 0.5)
    planner.take_tracks(TrackSet.of(0.0, [track]))
    rows, cols = planner.band
    x, y = spec.cell_to_world(rows, cols)
    corridor_rows = set(np.flatnonzero(np.abs(ys) < 3.0))
    assert corridor_rows <= set(rows[np.abs(y) < 3.0])           # the band spans the corridor's width
    banded = planner.planning_costmap()
    was = vals[rows, cols]
    assert (banded[rows, cols] == np.where(was < 80, 80, was)).all()   # soft cost where free; walls as they were
    assert ((banded >= VIRTUAL) == (vals >= VIRTUAL)).all()             # no new wall
    with_it = planner.plan((2.0, 0.0, 0.0), (38.0, 0.0, 0.0), 0, False)
    assert np.hypot(*(with_it.points[-1] - np.array([38.0, 0.0]))) < 1e-9
    assert with_it.cost > bare.cost
    planner.adopt(with_it)
    assert planner.band_crosses(0)


def test_a_band_in_open_water_is_gone_round_when_that_is_cheap():
    spec = GridSpec.from_bounds(0, -15, 40, 15, 0.25)
    vals = np.zeros((spec.height, spec.width), np.int8)
    planner = GridPlanner(A.AStarConfig())
    planner.configure(NavigatorConfig())
    planner.take_map(GridMap(vals, spec))
    # A vessel on the vehicle's line, coming head-on: its band lies along the line ahead.
    planner.take_tracks(TrackSet.of(0.0, [Track(1, 0.0, (30.0, 0.0, 0.0), (-0.6, 0.0, 0.0), 1.0)]))
    plan = planner.plan((2.0, 0.0, 0.0), (38.0, 0.0, 0.0), 0, False)
    off = np.abs(plan.points[:, 1])
    near = (plan.points[:, 0] > 27.0) & (plan.points[:, 0] < 31.0)
    assert off[near].min() >= 1.0 + 2.0 + 0.3 - 0.25          # radius + passing + margin, a cell


def test_3d_band_voxels_follow_the_track_in_depth():
    spec = VoxelSpec.from_bounds(0, -5, 20, 5, 10.0, 0.5)
    track = Track(2, 0.0, (5.0, 0.0, -1.0), (1.0, 0.0, 0.0), 0.5)
    k, r, c = band_voxels(spec, TrackSet.of(0.0, [track]), 4.0, 1.0)
    x, y, z = spec.voxel_to_world(k, r, c)
    # Every voxel within 1.5 m of the segment (5, 0, −1) → (9, 0, −1), and none farther.
    u = np.clip((x - 5.0) / 4.0, 0.0, 1.0)
    d = np.sqrt((x - 5.0 - 4.0 * u) ** 2 + y ** 2 + (z + 1.0) ** 2)
    assert len(k) and (d <= 1.5 + 1e-9).all()
    xs, ys, zs = spec.voxel_to_world(*np.indices(spec.shape).reshape(3, -1))
    us = np.clip((xs - 5.0) / 4.0, 0.0, 1.0)
    ds = np.sqrt((xs - 5.0 - 4.0 * us) ** 2 + ys ** 2 + (zs + 1.0) ** 2)
    assert int((ds <= 1.5).sum()) == len(k)
    cost = with_band(np.zeros(spec.shape, np.int8), (k, r, c), 80)
    assert cost.max() == 80


def test_3d_band_voxels_equal_band_mask_over_the_grid():
    """The compiled band (a box per track) holds the voxels :func:`band_mask` finds over the whole
    grid, in the same order, for oblique, vertical and standing tracks near the grid's edges.
    """
    spec = VoxelSpec.from_bounds(-3.0, -4.0, 17.0, 6.0, 8.0, 0.25)
    tracks = [Track(1, 0.0, (5.0, 0.3, -2.1), (0.7, -0.4, -0.2), 0.6),
              Track(2, 0.0, (16.0, 5.5, -7.5), (0.0, 0.0, 0.3), 1.1),
              Track(3, 0.0, (-2.0, -3.7, -0.4), (0.0, 0.0, 0.0), 0.4)]
    xs, ys, zs = spec.voxel_to_world(*np.indices(spec.shape).reshape(3, -1))
    centres = np.stack([xs, ys, zs], axis=1)
    for t in tracks:
        one = TrackSet.of(0.0, [t])
        k, r, c = band_voxels(spec, one, 5.0, 1.7)
        want = np.flatnonzero(band_mask(centres, one, 5.0, 1.7, vertical=True))
        np.testing.assert_array_equal(np.ravel_multi_index((k, r, c), spec.shape), want)
    k, r, c = band_voxels(spec, TrackSet.of(0.0, tracks), 5.0, 1.7)
    assert len(k) == sum(len(band_voxels(spec, TrackSet.of(0.0, [t]), 5.0, 1.7)[0]) for t in tracks)


def test_band_cells_equal_the_brute_force_band():
    track = Track(2, 0.0, (5.0, 1.0, 0.0), (0.5, -0.5, 0.0), 0.7)
    rows, cols = band_cells(SPEC, TrackSet.of(0.0, [track]), 6.0, 2.0)
    rr, cc = np.indices((SPEC.height, SPEC.width)).reshape(2, -1)
    x, y = SPEC.cell_to_world(rr, cc)
    seg = np.array([3.0, -3.0])
    q = np.stack([x - 5.0, y - 1.0], axis=1)
    u = np.clip(q @ seg / (seg @ seg), 0, 1)
    d = np.linalg.norm(q - u[:, None] * seg, axis=1)
    want = set(zip(rr[d <= 2.7], cc[d <= 2.7]))
    assert set(zip(rows, cols)) == want


def navigator_with_map():
    spec = GridSpec.from_bounds(-5, -15, 55, 15, 0.25)
    nav = Navigator(NavigatorConfig(), GridPlanner(), FlatClearance())
    nav.take_map(0.0, GridMap(np.zeros((spec.height, spec.width), np.int8), spec), 0.0)
    nav.set_goal(45.0, 0.0, 0.0, at=(0.0, 0.0, 2.0))
    nav.replan(0.0, (0.0, 0.0, 2.0))
    return nav, spec


def test_stale_tracks_are_ignored_and_a_band_crossing_replans_once():
    nav, spec = navigator_with_map()
    old = TrackSet.of(0.0, [Track(1, 0.0, (20.0, 0.0, 0.0), (-0.6, 0.0, 0.0), 1.0)])
    nav.take_tracks(old, 10.0, (0.0, 0.0, 2.0))
    assert nav.moving.stale_tracks == 1 and not nav.moving.active()
    fresh = TrackSet.of(10.0, [Track(1, 10.0, (20.0, 0.0, 0.0), (-0.6, 0.0, 0.0), 1.0)])
    nav.take_tracks(fresh, 10.0, (0.0, 0.0, 2.0))
    assert nav.force and nav.band_crossing                       # the band lies across the path
    replans = nav.replans
    nav.take_map(10.0, GridMap(np.zeros((spec.height, spec.width), np.int8), spec), 10.0)
    nav.replan(10.0, (0.0, 0.0, 2.0))
    assert nav.replans == replans + 1 and not nav.force
    nav.take_tracks(fresh, 10.1, (0.0, 0.0, 2.0))             # the same again: no new replan due
    assert not nav.force
    assert nav.status().tracks == 1


def test_the_navigator_reports_the_safe_action_in_its_status():
    nav, _ = navigator_with_map()
    nav.take_tracks(TrackSet.of(0.0, [Track(9, 0.0, (5.5, 0.0, 0.0), (-3.0, 0.0, 0.0), 0.5)]), 0.0,
                    (0.0, 0.0, 2.0))
    out = nav.step(0.0, Pose(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0))
    assert out.local is not None and len(out.local)
    st = nav.status()
    assert st.avoiding == 9 and st.predicted_clearance_m < PASSING_M
    assert 'avoiding track 9' in st.message and st.level.name == 'WARN'


@pytest.mark.parametrize('rel_xy, rel_v, expected', [
    ((20.0, 0.3), (-1.6, 0.0), True),          # head-on
    ((15.0, -10.0), (-1.0, 0.6), True),        # crossing from starboard, closing
    ((15.0, 10.0), (-1.0, -0.6), False),       # crossing from port: the other vessel gives way
    ((-10.0, 0.0), (0.6, 0.0), False),         # overtaking the vehicle from astern
    ((20.0, 0.0), (1.0, 0.0), False),          # opening
])
def test_colregs_encounters(rel_xy, rel_v, expected):
    from uv_planning.moving import encounter_needs_starboard
    assert encounter_needs_starboard(np.array(rel_xy), np.array(rel_v), 0.0, 8.0) is expected


def test_colregs_critic_prefers_turning_to_starboard_head_on():
    from uv_planning.moving import ColregsCritic
    moving = moving_with(TrackSet.of(0.0, [Track(1, 0.0, (20.0, 0.0, 0.0), (-0.6, 0.0, 0.0), 1.0)]))
    ro = rollout(0.0, 0.0, 0.0, np.full(3, 1.0), np.array([-0.2, 0.0, 0.2]), 3.0, 0.1)
    cost = ColregsCritic(1.0, moving, 0.8, 8.0).score(context(ro))
    assert cost[0] < cost[1] < cost[2]                          # right turn cheapest


class OpenColumn:
    """A 3-D static field of open water between the surface and a seabed at ``seabed_m`` [m] (the
    distance to it, capped at 5 m), depth rate 0.4 m/s (:class:`uv_planning.moving.DepthField`).
    """

    rate_mps = 0.4

    def __init__(self, seabed_m=40.0):
        self.seabed_m = seabed_m

    def at(self, x, y, depth_m):
        d = np.asarray(depth_m, float)
        return np.where((d < 0.0) | (d > self.seabed_m), 0.0, np.minimum(self.seabed_m - d, 5.0))


def ramp_depths(depth_now_m, target_m, rate_mps, dt_s):
    """Rollout depths (S, K) heading from depth_now to target at rate_mps (as the 3-D field gives them)."""
    class Depths:
        def rollout_depths(self, x, y):
            reach = rate_mps * dt_s * np.arange(1, np.shape(x)[1] + 1)
            return np.broadcast_to(np.clip(target_m, depth_now_m - reach, depth_now_m + reach), np.shape(x))
    return Depths()


def best_least_clearance(track, depth_now_m, target_m, cfg=CFG):
    """The largest least predicted clearance [m] over the window's rollouts (turning, slowing) at
    rollout depths heading to ``target_m``: what turning alone (target = now) can do, or with a depth change.
    """
    vs = np.linspace(1.0 - cfg.accel_mps2 * cfg.control_period_s, 1.0, cfg.v_samples)
    ws = np.linspace(-cfg.yaw_accel_radps2 * cfg.control_period_s, cfg.yaw_accel_radps2 * cfg.control_period_s,
                     cfg.w_samples)
    vv, ww = (a.ravel() for a in np.meshgrid(vs, ws, indexing='ij'))
    ctx = context(rollout(0.0, 0.0, 0.0, vv, ww, cfg.predict_time_s, cfg.rollout_dt_s))
    m = moving_with(TrackSet.of(0.0, [track]), at=(0.0, 0.0, depth_now_m), vertical=True,
                    depths=ramp_depths(depth_now_m, target_m, 0.4, cfg.rollout_dt_s))
    m.depth_target_m, m.depth_rate_mps = target_m, 0.4        # beyond the rollouts the depth goes on
    return float(m.long_least(ctx).max())


def test_3d_a_faster_vehicle_head_on_at_the_same_depth_is_passed_by_a_depth_change():
    # Another vehicle at 6 m, 14 m ahead, coming at 1.5 m/s (faster than ours, 1 m/s): the safe
    # action changes depth (away from it, within the column), and the depth change gives more
    # predicted clearance than any turn of the window at the same depth.
    track = Track(3, 0.0, (14.0, 0.0, -6.0), (-1.5, 0.0, 0.0), 0.8)
    m = moving_with(TrackSet.of(0.0, [track]), at=(0.0, 0.0, 6.0), vertical=True)
    shift = m.choose_depth_shift(0.0, 0.0, 0.0, 0.0, 1.0, 6.0, 6.0, OpenColumn())
    assert abs(shift) >= 0.5 * m.cfg.avoid_depth_m
    turning_alone = best_least_clearance(track, 6.0, 6.0)
    with_depth = best_least_clearance(track, 6.0, 6.0 + shift)
    assert turning_alone < PASSING_M                       # no turn of the window keeps the passing distance
    assert with_depth > turning_alone + 0.5
    # Held while the encounter lasts, back to the path's depth once the vehicle has passed.
    later = Track(3, 2.0, (11.0, 0.0, -6.0), (-1.5, 0.0, 0.0), 0.8)
    assert m.take(TrackSet.of(2.0, [later]), 2.0)
    assert m.choose_depth_shift(2.0, 2.0, 0.0, 0.0, 1.0, 6.0 + 0.8 * np.sign(shift), 6.0, OpenColumn()) == shift
    passed = Track(3, 12.0, (-10.0, 0.0, -6.0), (-1.5, 0.0, 0.0), 0.8)
    assert m.take(TrackSet.of(12.0, [passed]), 12.0)
    assert m.choose_depth_shift(12.0, 12.0, 0.0, 0.0, 1.0, 6.0 + shift, 6.0, OpenColumn()) == 0.0


def test_3d_the_depth_change_keeps_within_the_water_column():
    # Near the surface (1.5 m, avoid_min_depth_m 1 m) the change is a dive; over a seabed 8 m
    # down at 6 m (the static clearance would fall below the passing distance), a climb.
    track_shallow = Track(4, 0.0, (14.0, 0.0, -1.5), (-1.5, 0.0, 0.0), 0.8)
    m = moving_with(TrackSet.of(0.0, [track_shallow]), at=(0.0, 0.0, 1.5), vertical=True)
    assert m.choose_depth_shift(0.0, 0.0, 0.0, 0.0, 1.0, 1.5, 1.5, OpenColumn()) > 0.0
    track_deep = Track(5, 0.0, (14.0, 0.0, -6.0), (-1.5, 0.0, 0.0), 0.8)
    m = moving_with(TrackSet.of(0.0, [track_deep]), at=(0.0, 0.0, 6.0), vertical=True)
    assert m.choose_depth_shift(0.0, 0.0, 0.0, 0.0, 1.0, 6.0, 6.0, OpenColumn(seabed_m=8.0)) < 0.0
    # In 2-D, or with avoid_depth_m 0, never.
    m2 = moving_with(TrackSet.of(0.0, [track_deep]), at=(0.0, 0.0, 6.0), vertical=False)
    assert m2.choose_depth_shift(0.0, 0.0, 0.0, 0.0, 1.0, 6.0, 6.0, OpenColumn()) == 0.0
