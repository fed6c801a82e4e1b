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
