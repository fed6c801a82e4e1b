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


@pytest.mark.parametrize('density', [0.0005, 0.01, 0.08])
def test_incremental_field_with_few_changes_and_shifts_equals_whole_grid_transform(density):
    """A few cells appear and vanish at each step (the rows a grown column reaches redone cell by
    cell, or whole when that costs more; rows no change can reach skipped), and the grid moves now
    and then: after every step the field is scipy's transform of the cells, bit for bit.
    """
    from uv_planning.tiles import shift_window
    rng = np.random.default_rng(int(density * 1e4))
    shape = (90, 70)
    spec = GridSpec(0.0, 0.0, 0.1, shape[1], shape[0])
    occ = rng.random(shape) < density
    occ[45, 35] = True
    field = ObstacleDistance(spec)
    field.update(occ)
    for step in range(120):
        if step % 17 == 16:
            move = (int(rng.integers(-3, 4)), int(rng.integers(-3, 4)))
            spec = GridSpec(spec.origin_x + move[1] * 0.1, spec.origin_y + move[0] * 0.1, 0.1, shape[1], shape[0])
            field.shift(move[0], move[1], spec)
            occ = shift_window(occ, move, False)
        else:
            on = np.argwhere(occ)
            for r, c in on[rng.permutation(len(on))[:int(rng.integers(0, 3))]]:
                occ[r, c] = False                      # vanish (a column's distances grow)
            for _ in range(int(rng.integers(0, 3))):
                occ[rng.integers(0, shape[0]), rng.integers(0, shape[1])] = True
            field.update(occ)
        np.testing.assert_array_equal(field.distance_m, obstacle_distance_m(occ, spec))
