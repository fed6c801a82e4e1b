"""Issue 26, 2-D: the rolling map (a window of the scene's grid round the vehicle) holds exactly what
a fixed grid over the whole scene holds in the same cells; the visit counts are sparse; a 2 km world
is accepted and costs what its window costs.
"""

import math

import numpy as np
import pytest

from uv_planning.grid import GridSpec, coarse_step_problem, grid_size_problem, layer_costmap, obstacle_distance_m, rolling_grid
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
                             fixed.log_odds[win], cfg.free_threshold, rolling.visits.cell_marks(cfg.visit_mark_threshold))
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
    assert len(m.visits.counts) == 3 and m.visits.counts.nbytes < 1000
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
