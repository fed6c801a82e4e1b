"""The compiled costmap against its numpy reference: the same values on every cell."""

import numpy as np
import pytest

from uv_planning.grid import GridSpec
from uv_planning.mapping import MapperConfig, OccupancyMapper


@pytest.mark.parametrize('config', [MapperConfig(), MapperConfig(soft_cost_distance_m=0.0, visit_mark_threshold=0),
                                    MapperConfig(passing_distance_m=1.3, soft_cost_distance_m=0.7,
                                                 visit_mark_threshold=1)])
def test_compiled_costmap_equals_numpy(config):
    spec = GridSpec(0.0, 0.0, 0.1, 90, 70)
    m = OccupancyMapper(spec, config)
    rng = np.random.default_rng(5)
    angles = np.linspace(-np.pi, np.pi, 120, endpoint=False)
    for k in range(25):
        x, y = 1.0 + 0.25 * k, 2.0 + 0.1 * k
        m.update_pose(x, y)
        ranges = np.where(rng.random(120) < 0.3, np.inf, rng.uniform(0.5, 4.0, 120))
        m.integrate_scan(x, y, 0.2 * k, angles, ranges, 10.0)
        np.testing.assert_array_equal(m.costmap(), m.costmap_numpy())
    # Values at the float32 thresholds: log-odds around the free threshold, distances around the
    # passing distance and the end of the soft band.
    for target, arr in ((config.free_threshold, m.log_odds),
                        (config.passing_distance_m, m.distance_m),
                        (config.passing_distance_m + config.soft_cost_distance_m, m.distance_m)):
        t = np.float32(target)
        near = np.array([np.nextafter(t, -np.inf), t, np.nextafter(t, np.inf)], np.float32)
        arr.ravel()[:3000] = np.resize(near, 3000)
        m.forget_costmap()                             # written directly: no scan marked the cells changed
        np.testing.assert_array_equal(m.costmap(), m.costmap_numpy())


def test_compiled_beam_update_equals_numpy():
    spec = GridSpec(0.0, 0.0, 0.1, 60, 50)
    cfg = MapperConfig()
    a, b = OccupancyMapper(spec, cfg), OccupancyMapper(spec, cfg)
    rng = np.random.default_rng(11)
    from uv_planning.mapping import _apply_beams
    for _ in range(200):
        r0, c0 = int(rng.integers(0, 20)), int(rng.integers(0, 20))
        h, w = int(rng.integers(1, 30)), int(rng.integers(1, 30))
        miss = rng.random((h, w)) < 0.5
        hits = rng.random((h, w)) < 0.2
        f32 = np.float32
        box = _apply_beams(a.log_odds, a.occupied, miss.copy(), hits, r0, c0, cfg.log_odds_miss, cfg.log_odds_hit,
                           f32(cfg.log_odds_min), f32(cfg.log_odds_max), f32(cfg.occupied_threshold))
        want = b.apply_beams_numpy((slice(r0, r0 + h), slice(c0, c0 + w)), miss.copy(), hits)
        assert (None if box[0] < 0 else tuple(box)) == (None if want is None else tuple(int(v) for v in want))
        np.testing.assert_array_equal(a.log_odds, b.log_odds)
        np.testing.assert_array_equal(a.occupied, b.occupied)


@pytest.mark.parametrize('window_m', [0.0, 6.0])
def test_costmap_drawn_where_it_changed_equals_the_whole_one(window_m):
    """The costmap redrawn only where cells changed (the scans' boxes, the distance updates, the
    visit marks) is the one drawn whole from the same cells, after every scan and pose, on a fixed
    grid and on a window that moves; with returns flagged moving, decay, marks that come and go
    with the vehicle's cell, and parameters changed on the way.
    """
    from uv_planning.grid import layer_costmap, obstacle_distance_m, rolling_grid
    world = GridSpec(0.0, 0.0, 0.1, 140, 90)
    cfg = MapperConfig(visit_mark_threshold=1, decay_time_constant_s=2.0)
    m = OccupancyMapper(world, cfg, rolling_grid(world, window_m, 1.0))
    rng = np.random.default_rng(7)
    angles = np.linspace(-np.pi, np.pi, 150, endpoint=False)
    posts = rng.uniform((0.5, 0.5), (13.5, 8.5), (25, 2))
    drawn = 0
    for k in range(70):
        x, y = 1.0 + 0.17 * k, 4.5 + 2.5 * np.sin(0.15 * k)
        m.update_pose(x, y)
        # ranges to the nearest post along each beam (a disc of 0.3 m), inf beyond 3 m
        d = posts[None, :, :] - np.array([x, y])
        along = d[..., 0] * np.cos(angles)[:, None] + d[..., 1] * np.sin(angles)[:, None]
        off2 = (d ** 2).sum(-1) - along ** 2
        hit = np.where((along > 0) & (off2 < 0.09), along - np.sqrt(np.maximum(0.09 - off2, 0.0)), np.inf)
        ranges = hit.min(axis=1)
        ranges[ranges > 3.0] = np.inf
        ranges[rng.random(150) < 0.05] = np.nan
        moving = rng.random(150) < 0.1
        m.integrate_scan(x, y, 0.05 * k, angles, ranges, 3.0, t_s=0.1 * k, moving=moving)
        if k == 40:
            m.configure(MapperConfig(passing_distance_m=1.2, soft_cost_distance_m=0.5, visit_mark_threshold=2,
                                     decay_time_constant_s=2.0))
        got = m.costmap()
        np.testing.assert_array_equal(got, m.costmap_numpy())
        # against the cells themselves: the exact distance to the occupied cells, capped
        c = m.config
        dist = (np.minimum(obstacle_distance_m(m.occupied, m.spec), m.max_distance_m).astype(np.float32)
                if m.occupied.any() else np.full(m.spec.shape, m.max_distance_m, np.float32))
        want = layer_costmap(dist, m.occupied, c.passing_distance_m, c.soft_cost_distance_m, m.log_odds,
                             c.free_threshold, m.visits.cell_marks(c.visit_mark_threshold))
        np.testing.assert_array_equal(got, want)
        got[:] = 0                                     # the caller's copy: the next one is not touched
        drawn += int((want == 100).sum() > 0)
    assert drawn >= 20                                 # posts were seen on many steps
    if window_m:
        assert m.shifts >= 5                           # the window moved along
