"""The incremental distance field against scipy's whole-grid transform: the same floats, cell for
cell, through sequences of added and removed obstacle cells.
"""

import numpy as np
import pytest

from uv_planning.grid import GridSpec, ObstacleDistance, obstacle_distance_m
from uv_planning.mapping import MapperConfig, OccupancyMapper


@pytest.mark.parametrize('shape', [(1, 1), (1, 7), (9, 1), (23, 31), (64, 40)])
def test_incremental_field_equals_whole_grid_transform(shape):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    spec = GridSpec(-1.0, 2.0, 0.1, shape[1], shape[0])
    field = ObstacleDistance(spec)
    occ = np.zeros(shape, bool)
    for step in range(60):
        kind = step % 4
        if kind == 0:                                  # a few cells appear
            occ[rng.integers(0, shape[0], 3), rng.integers(0, shape[1], 3)] = True
        elif kind == 1:                                # a few disappear
            on = np.argwhere(occ)
            if len(on):
                drop = on[rng.integers(0, len(on), min(2, len(on)))]
                occ[drop[:, 0], drop[:, 1]] = False
        elif kind == 2:                                # a random mask, sometimes empty
            occ = rng.random(shape) < (0.0 if step % 12 == 2 else 0.05)
        # kind 3: unchanged
        got = field.distances(occ)
        want = obstacle_distance_m(occ, spec)
        np.testing.assert_array_equal(got, want)       # bit for bit, inf included


def test_incremental_field_rejects_another_shape():
    field = ObstacleDistance(GridSpec(0.0, 0.0, 1.0, 4, 3))
    with pytest.raises(ValueError):
        field.update(np.zeros((4, 3), bool))


def test_mapper_field_equals_capped_whole_grid_transform():
    """The mapper's float32 field is min(exact distance, max) everywhere after every scan."""
    spec = GridSpec(0.0, 0.0, 0.1, 120, 100)
    m = OccupancyMapper(spec, MapperConfig())
    rng = np.random.default_rng(3)
    angles = np.linspace(-np.pi, np.pi, 180, endpoint=False)
    for k in range(40):
        x, y = 2.0 + 0.15 * k, 5.0 + 0.05 * k
        ranges = np.where(rng.random(180) < 0.3, np.inf, rng.uniform(0.5, 4.0, 180))
        m.integrate_scan(x, y, 0.1 * k, angles, ranges, 10.0)
        want = np.minimum(obstacle_distance_m(m.occupied, spec), m.max_distance_m).astype(np.float32) \
            if m.occupied.any() else np.full(spec.shape, m.max_distance_m, np.float32)
        np.testing.assert_array_equal(m.distance_m, want)
