import itertools

import numpy as np
import pytest

from uv_common.frames import PlanarPoseHistory as PoseHistory
from uv_planning.grid import LETHAL, VIRTUAL, VISITED, GridSpec
from uv_planning.mapping import MapperConfig, OccupancyMapper
from uv_sim.radar import Radar, RadarConfig
from uv_sim.scene import parse_scene

SPEC = GridSpec.from_bounds(0.0, 0.0, 10.0, 10.0, 0.1)


def wall_scene(x=6.05):
    return parse_scene({'bounds': {'x_min': 0, 'y_min': 0, 'x_max': 10, 'y_max': 10},
                        'start': {'x': 2, 'y': 5}, 'goal': {'x': 9, 'y': 5},
                        'obstacles': [{'type': 'polyline', 'points': [[x, 2], [x, 8]],
                                       'thickness': 0.02}]})


def scan(mapper, geometry, pose=(2.0, 5.0, 0.0), radar=None):
    radar = radar or Radar(RadarConfig(beams=720, range_max_m=8.0))
    r = radar.scan(geometry, *pose)
    return mapper.integrate_scan(*pose, radar.body_angles_rad, r, 8.0)


def test_grid_round_trip_and_message_convention():
    r, c = SPEC.world_to_cell(np.array([0.05, 9.95]), np.array([0.05, 0.15]))
    assert list(r) == [0, 1] and list(c) == [0, 99]
    x, y = SPEC.cell_to_world(1, 99)
    assert (x, y) == pytest.approx((9.95, 0.15))


def test_wall_scan_marks_the_wall_and_frees_up_to_it():
    m = OccupancyMapper(SPEC, MapperConfig())
    g = wall_scene().geometry
    scan(m, g)
    assert not m.occupied.any()                             # one return is not an obstacle
    scan(m, g)
    occ = m.occupancy()
    rows, cols = np.nonzero(occ == LETHAL)
    assert len(rows) > 30
    assert np.all(np.abs(cols - 60) <= 1)                   # the wall is in column 60 (x 6.0-6.1)
    row = 50
    assert np.all(occ[row, 21:59] == 0)                     # free from the vehicle up to the wall


def test_wall_removed_is_cleared_after_the_expected_misses():
    cfg = MapperConfig()
    m = OccupancyMapper(SPEC, cfg)
    g = wall_scene().geometry
    for _ in range(10):
        scan(m, g)                                          # saturate at log_odds_max
    empty = parse_scene({'bounds': {'x_min': 0, 'y_min': 0, 'x_max': 10, 'y_max': 10},
                         'start': {'x': 2, 'y': 5}, 'goal': {'x': 9, 'y': 5}}).geometry
    needed = int(np.floor((cfg.log_odds_max - cfg.occupied_threshold) / -cfg.log_odds_miss)) + 1
    for k in range(needed):
        assert m.occupied[50, 60], f'cleared too early, after {k} misses'
        scan(m, empty)
    assert not m.occupied[50, 60]


def test_virtual_obstacles_are_exactly_the_cells_within_the_passing_distance():
    spec = GridSpec.from_bounds(0, 0, 4, 4, 0.1)
    cfg = MapperConfig(passing_distance_m=0.75, soft_cost_distance_m=0.0)
    m = OccupancyMapper(spec, cfg)
    rng = np.random.default_rng(4)
    occ = rng.random(spec.shape) < 0.01
    m.occupied[:] = occ
    m._update_distance(0, spec.height, 0, spec.width)
    cost = m.costmap()
    orr, occ_c = np.nonzero(occ)
    for r, c in itertools.product(range(spec.height), range(spec.width)):
        d = np.min(np.hypot(orr - r, occ_c - c)) * spec.resolution
        want = LETHAL if d == 0 else (VIRTUAL if d < cfg.passing_distance_m else None)
        if want is None:
            assert cost[r, c] < VISITED
        else:
            assert cost[r, c] == want, (r, c, d)


def test_windowed_distance_update_equals_full_recompute():
    m = OccupancyMapper(SPEC, MapperConfig())
    g = wall_scene().geometry
    for pose in [(2.0, 5.0, 0.0), (3.0, 2.0, 0.5), (4.0, 8.0, -0.5)]:
        scan(m, g, pose)
        scan(m, g, pose)
    windowed = m.distance_m.copy()
    m._update_distance(0, SPEC.height, 0, SPEC.width)
    np.testing.assert_allclose(windowed, m.distance_m, atol=1e-6)


def test_nan_and_inf_beams():
    m = OccupancyMapper(SPEC, MapperConfig())
    ang = np.array([0.0, 0.5, 1.0])
    assert not m.integrate_scan(2, 5, 0, ang, np.array([np.nan, np.nan, np.nan]), 5.0)
    m.integrate_scan(2, 5, 0, ang, np.array([np.inf, np.nan, -np.inf]), 5.0)
    assert m.log_odds[50, 60] < 0 and m.log_odds[50, 69] < 0      # inf clears to range_max
    assert m.log_odds[50, 71] == 0


def test_visit_marks_after_threshold_entries_never_on_the_current_cell():
    cfg = MapperConfig(visit_cell_size_m=1.0, visit_mark_threshold=3)
    m = OccupancyMapper(SPEC, cfg)
    # Go back and forth between cells (5, 5) and (6, 5) of 1 m.
    for k in range(6):
        m.update_pose(5.5 if k % 2 == 0 else 6.5, 5.5)
    # Entered (5,5) three times, (6,5) three times; the vehicle is in (6,5) now.
    cost = m.costmap()
    assert np.all(cost[50:60, 50:60] == VISITED)
    assert not np.any(cost[50:60, 60:70] == VISITED)
    m.update_pose(7.5, 5.5)
    assert np.all(m.costmap()[50:60, 60:70] == VISITED)
    # Wobbling on a border does not count.
    m2 = OccupancyMapper(SPEC, cfg)
    for k in range(20):
        m2.update_pose(2.99 if k % 2 else 3.01, 5.5)
    assert max(m2.visits.counts.values()) <= 2


def test_pose_history_interpolates_and_refuses_far_stamps():
    h = PoseHistory()
    h.add(1.0, 0.0, 0.0, 3.0)
    h.add(2.0, 2.0, 4.0, -3.0)
    x, y, yaw = h.at(1.5, 0.1)
    assert (x, y) == pytest.approx((1.0, 2.0))
    assert abs(yaw) == pytest.approx(np.pi, abs=0.15)                   # wrapped through ±π
    assert h.at(2.05, 0.1) == (2.0, 4.0, -3.0)
    assert h.at(3.0, 0.1) is None


# ---- log-odds and the soft-cost ramp by hand -----------------------------------------------------

def one_beam(m: OccupancyMapper, range_m: float = 3.0) -> None:
    """One beam east along row 50 from the centre of cell (50, 20); a return at 3 m is cell (50, 50)."""
    m.integrate_scan(2.05, 5.05, 0.0, np.array([0.0]), np.array([range_m]), 8.0)


def test_log_odds_of_one_hit_and_one_miss_and_the_map_values():
    m = OccupancyMapper(SPEC, MapperConfig())
    one_beam(m)
    lo = m.log_odds
    assert lo[50, 50] == pytest.approx(0.85)                          # the return: + log_odds_hit
    np.testing.assert_allclose(lo[50, 20:50], -0.4, rtol=1e-6)        # the cells passed: + log_odds_miss
    assert np.count_nonzero(lo) == 31
    occ = m.occupancy()
    assert occ[50, 50] == -1                                          # 0.85: neither occupied (> 1.2) nor free (< −0.3)
    assert np.all(occ[50, 20:50] == 0)                                # −0.4 < −0.3: free
    assert np.count_nonzero(occ != -1) == 30                          # the rest unseen: unknown
    one_beam(m)
    assert lo[50, 50] == pytest.approx(1.7) and m.occupancy()[50, 50] == LETHAL   # 1.7 > 1.2


@pytest.mark.parametrize('hit, miss, occupied, free, hits_to_occupy, misses_to_free', [
    (0.85, -0.4, 1.2, -0.3, 2, 1),            # the defaults
    (0.85, -0.29, 1.75, -0.3, 3, 2),          # 2·0.85 = 1.7 ≤ 1.75; 2·0.29 = 0.58 > 0.3
    (0.5, -0.1, 1.2, -0.35, 3, 4),
])
def test_thresholds_need_the_hand_counted_hits_and_misses(hit, miss, occupied, free, hits_to_occupy, misses_to_free):
    m = OccupancyMapper(SPEC, MapperConfig(log_odds_hit=hit, log_odds_miss=miss, occupied_threshold=occupied,
                                           free_threshold=free))
    seen = []
    for _ in range(5):
        one_beam(m)
        seen.append((m.occupancy()[50, 50], m.occupancy()[50, 30]))
    assert [s[0] for s in seen] == [-1] * (hits_to_occupy - 1) + [LETHAL] * (6 - hits_to_occupy)
    assert [s[1] for s in seen] == [-1] * (misses_to_free - 1) + [0] * (6 - misses_to_free)


def test_log_odds_clamp_at_min_and_max():
    m = OccupancyMapper(SPEC, MapperConfig())
    for _ in range(10):
        one_beam(m)
    assert m.log_odds[50, 50] == pytest.approx(3.5)                   # 10 · 0.85 clamped at log_odds_max
    assert m.log_odds[50, 30] == pytest.approx(-2.0)                  # 10 · −0.4 clamped at log_odds_min
    # From the clamp, a miss counts from 3.5: ⌊(3.5 − 1.2) / 0.4⌋ + 1 = 6 misses clear the cell.
    for k in range(6):
        assert m.occupied[50, 50], k
        one_beam(m, 8.5)                                              # no return within 8 m: all misses
    assert not m.occupied[50, 50] and m.log_odds[50, 50] == pytest.approx(3.5 - 6 * 0.4)


def test_soft_cost_ramp_by_hand():
    """97·(1 − (d − passing)/soft), rounded up, for passing ≤ d < passing + soft: one obstacle
    cell and its neighbours east along the row, and diagonally."""
    cfg = MapperConfig(passing_distance_m=1.0, soft_cost_distance_m=1.0, visit_mark_threshold=0)
    m = OccupancyMapper(SPEC, cfg)
    m.occupied[50, 50] = True
    m._update_distance(0, SPEC.height, 0, SPEC.width)
    cost = m.costmap()
    row = {0: LETHAL, 1: VIRTUAL, 9: VIRTUAL, 10: 97, 11: 88, 15: 49, 19: 10, 20: -1, 30: -1}
    assert {k: int(cost[50, 50 + k]) for k in row} == row             # d = 0.1 k m
    assert int(cost[57, 57]) == VIRTUAL                               # d = 0.99 m
    assert int(cost[58, 58]) == 85                                    # d = 1.131 m: ⌈97 · 0.8686⌉
    assert int(cost[50, 50 - 15]) == int(cost[50 + 15, 50]) == 49     # the same every way round
    # Everywhere: the formula from the exact distance.
    rr, cc = np.mgrid[0:SPEC.height, 0:SPEC.width]
    d = np.hypot(rr - 50, cc - 50) * 0.1
    frac = d - 1.0
    want = np.where(d == 0, LETHAL, np.where(d < 1.0, VIRTUAL, np.where(
        frac < 1.0, np.clip(np.ceil(97 * (1 - frac) - 1e-6), 1, 97), -1)))
    assert np.count_nonzero(cost != want) == 0
    # Soft cost off: nothing between the virtual obstacles and the free space.
    m.config = MapperConfig(passing_distance_m=1.0, soft_cost_distance_m=0.0)
    assert set(np.unique(m.costmap())) == {-1, VIRTUAL, LETHAL}


def test_beam_tracing_kernel_marks_exactly_the_cells_of_the_vectorised_form():
    """trace_beams against the vectorised reference it replaced, on random scans and windows."""
    from uv_planning.grid import GridSpec
    from uv_planning.mapping import trace_beams
    rng = np.random.default_rng(7)
    spec = GridSpec(-2.5, -2.5, 0.1, 250, 250)
    for _ in range(20):
        x, y = rng.uniform(-2, 22, 2)
        ang = rng.uniform(-np.pi, np.pi, 360)
        r = np.where(rng.random(360) < 0.3, np.inf, rng.uniform(0.1, 12.0, 360))
        hit = np.isfinite(r) & (r <= 10.0)
        free_len = np.minimum(np.where(np.isfinite(r), r, 10.0), 10.0)
        r0, c0, r1, c1 = 40, 30, 200, 230
        t = np.arange(int(np.ceil(free_len.max() / 0.07)) + 1) * 0.07
        cos, sin = np.cos(ang), np.sin(ang)
        want_miss = np.zeros((r1 - r0, c1 - c0), bool)
        want_hits = np.zeros_like(want_miss)
        for mask, px, py in ((want_miss, (x + cos[:, None] * t[None, :])[t[None, :] < free_len[:, None]],
                              (y + sin[:, None] * t[None, :])[t[None, :] < free_len[:, None]]),
                             (want_hits, x + cos[hit] * r[hit], y + sin[hit] * r[hit])):
            rows, cols = spec.world_to_cell(px, py)
            rows, cols = rows - r0, cols - c0
            ok = (rows >= 0) & (rows < mask.shape[0]) & (cols >= 0) & (cols < mask.shape[1])
            mask[rows[ok], cols[ok]] = True
        miss, hits = np.zeros_like(want_miss), np.zeros_like(want_hits)
        trace_beams(miss, hits, x, y, cos, sin, free_len, t, hit, r, spec.origin_x, spec.origin_y, 0.1, r0, c0)
        assert np.array_equal(miss, want_miss) and np.array_equal(hits, want_hits)
