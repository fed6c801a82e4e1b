"""The incremental distance field against scipy's whole-grid transform: the same floats, cell for
cell, through sequences of added and removed obstacle cells.
"""

import numpy as np
import pytest

from uv_planning.grid import GridSpec, ObstacleDistance, obstacle_distance_m
from uv_planning.mapping import MapperConfig, OccupancyMapper


def capped(exact: np.ndarray, reach_m: float) -> np.ndarray:
    """The capped field's truth: the exact distance where it is below the reach, the reach beyond."""
    return np.minimum(exact, reach_m)


@pytest.mark.parametrize('cap_m', [np.inf, 0.35, 1.2])
@pytest.mark.parametrize('shape', [(1, 1), (1, 7), (9, 1), (23, 31), (64, 40)])
def test_incremental_field_equals_whole_grid_transform(shape, cap_m):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    spec = GridSpec(-1.0, 2.0, 0.1, shape[1], shape[0])
    field = ObstacleDistance(spec, cap_m)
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
        want = capped(obstacle_distance_m(occ, spec), field.reach_m)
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


def test_capped_field_reach_is_the_cap_in_whole_cells():
    spec = GridSpec(0.0, 0.0, 0.1, 50, 40)
    assert ObstacleDistance(spec).reach_m == np.inf
    assert ObstacleDistance(spec, 1.2).reach_m == pytest.approx(1.2)
    assert ObstacleDistance(spec, 1.25).reach_m == pytest.approx(1.3)     # rounded up to whole cells
    assert ObstacleDistance(spec, 100.0).reach_m == np.inf                # beyond the grid: no cap
    field = ObstacleDistance(spec, 0.5)
    np.testing.assert_array_equal(field.distance_m, 0.5)                  # empty: every cell at the reach


@pytest.mark.parametrize('cap_m', [np.inf, 0.45, 2.0])
@pytest.mark.parametrize('density', [0.0005, 0.01, 0.08])
def test_incremental_field_with_few_changes_and_shifts_equals_whole_grid_transform(density, cap_m):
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
    field = ObstacleDistance(spec, cap_m)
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
        np.testing.assert_array_equal(field.distance_m, capped(obstacle_distance_m(occ, spec), field.reach_m))


@pytest.mark.parametrize('cap_m', [np.inf, 0.6, 3.0])
def test_field_updated_in_boxes_equals_capped_whole_grid_transform(cap_m):
    """Changes told by their box (``update_box``, as the mapper tells them after each scan): after
    every step the field is scipy's transform capped at the reach, cell for cell.
    """
    rng = np.random.default_rng(11)
    shape = (120, 100)
    spec = GridSpec(0.0, 0.0, 0.1, shape[1], shape[0])
    field = ObstacleDistance(spec, cap_m)
    occ = np.zeros(shape, bool)
    for _ in range(80):
        r0, c0 = int(rng.integers(0, shape[0] - 1)), int(rng.integers(0, shape[1] - 1))
        r1, c1 = r0 + int(rng.integers(1, 30)), c0 + int(rng.integers(1, 30))
        box = occ[r0:r1, c0:c1]
        box[rng.random(box.shape) < 0.05] = True
        box[rng.random(box.shape) < 0.3] = False
        field.update_box(occ, r0, r1, c0, c1)
        np.testing.assert_array_equal(field.distance_m, capped(obstacle_distance_m(occ, spec), field.reach_m))


@pytest.mark.parametrize('cap_m', [np.inf, 1.5])
def test_field_taking_codes_equals_capped_whole_grid_transform(cap_m):
    """``take_codes`` (the planner's intake: int8 costmap codes, the mask updated in one pass)."""
    rng = np.random.default_rng(12)
    shape = (80, 90)
    spec = GridSpec(0.0, 0.0, 0.1, shape[1], shape[0])
    field = ObstacleDistance(spec, cap_m)
    codes = np.zeros(shape, np.int8)
    for step in range(60):
        n = int(rng.integers(0, 6))
        codes[rng.integers(0, shape[0], n), rng.integers(0, shape[1], n)] = rng.choice([-1, 0, 50, 99, 100], n)
        if step % 20 == 19:
            codes[:] = 0                                   # everything gone
        field.take_codes(codes, 100)
        assert np.array_equal(field.occupied, codes == 100) and field.count == np.count_nonzero(codes == 100)
        np.testing.assert_array_equal(field.distance_m, capped(obstacle_distance_m(codes == 100, spec), field.reach_m))


@pytest.mark.parametrize('cap_m', [0.3, 1.1])
def test_capped_field_moved_every_step_equals_capped_whole_grid_transform(cap_m):
    """A capped field moved at every step, sideways, up and down and both (a sideways move redoes only
    the cells within the cap of the edges), with a few cells changing: exact after every step.
    """
    from uv_planning.tiles import shift_window
    rng = np.random.default_rng(int(cap_m * 10))
    shape = (50, 64)
    spec = GridSpec(0.0, 0.0, 0.1, shape[1], shape[0])
    occ = rng.random(shape) < 0.02
    field = ObstacleDistance(spec, cap_m)
    field.update(occ)
    for _ in range(60):
        move = (int(rng.integers(-4, 5)), int(rng.integers(-15, 16)))
        spec = GridSpec(spec.origin_x + move[1] * 0.1, spec.origin_y + move[0] * 0.1, 0.1, shape[1], shape[0])
        field.shift(move[0], move[1], spec)
        occ = shift_window(occ, move, False)
        np.testing.assert_array_equal(field.distance_m, capped(obstacle_distance_m(occ, spec), field.reach_m))
        occ[rng.integers(0, shape[0], 3), rng.integers(0, shape[1], 3)] = True
        field.update(occ)
        np.testing.assert_array_equal(field.distance_m, capped(obstacle_distance_m(occ, spec), field.reach_m))
