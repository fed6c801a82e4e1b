"""The dynamic window's compiled loops (uv_planning.dwa_kernels) against their references: the path
walk of PathReference.nearest against the KD-tree, the grid sampling against indexing, the rollout
arcs against numpy: the same floats."""

import numpy as np
import pytest

from uv_planning.dwa import PathReference


def grid_path(rng, n):
    """An A*-like path: 8-connected steps between cell centres of 0.1 m."""
    steps = rng.integers(-1, 2, (n, 2))
    steps[np.all(steps == 0, axis=1)] = (1, 0)
    return (np.cumsum(steps, axis=0) + 0.5) * 0.1 + 3.0


@pytest.mark.parametrize('seed', range(12))
def test_nearest_equals_kd_tree(seed):
    rng = np.random.default_rng(seed)
    pts = grid_path(rng, int(rng.integers(1, 400))) if seed % 3 else rng.uniform(-20, 20, (int(rng.integers(1, 50)), 2))
    ref = PathReference(pts)
    c = pts[int(rng.integers(0, len(pts)))]
    qx, qy = c[0] + rng.normal(0, 3, 3000), c[1] + rng.normal(0, 3, 3000)
    d, i = ref.nearest(qx, qy)
    dk, ik = ref.tree.query(np.stack([qx, qy], axis=1))
    np.testing.assert_array_equal(d, dk)
    np.testing.assert_array_equal(i, ik)          # exact ties (a cell visited twice) included


def test_nearest_of_a_repeated_point_is_the_kd_trees_choice():
    ref = PathReference(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]]))
    d, i = ref.nearest(np.array([1.0, 1.9]), np.array([0.2, 0.0]))
    assert i[0] == ref.tree.query([1.0, 0.2])[1] and i[1] == 3 and d[0] == pytest.approx(0.2)


@pytest.mark.parametrize('dtype', [np.float64, np.float32])
def test_compiled_sample_equals_indexing(dtype):
    from uv_planning.dwa import DistanceField
    from uv_planning.grid import GridSpec
    rng = np.random.default_rng(7)
    spec = GridSpec(-2.5, -1.25, 0.1, 37, 23)
    field = DistanceField(spec, rng.uniform(0, 5, spec.shape).astype(dtype))
    x, y = rng.uniform(-4, 3, (50, 31)), rng.uniform(-3, 2, (50, 31))
    x[0, :3] = [-2.5, -2.4, 1.2]                      # cell borders
    r, c = spec.world_to_cell(x, y)
    inside = spec.in_bounds(r, c)
    want = np.where(inside, field.distance_m[np.clip(r, 0, 22), np.clip(c, 0, 36)], 0.0)
    got = field.sample(x, y)
    assert got.dtype == dtype
    np.testing.assert_array_equal(got, want.astype(got.dtype))
    np.testing.assert_array_equal(field.sample(np.array([np.nan, 0.0]), np.array([0.0, 0.0]))[1:],
                                  field.distance_m[12:13, 25])


@pytest.mark.parametrize('seed', range(6))
def test_compiled_rollout_equals_numpy(seed):
    from uv_planning.dwa import rollout
    from uv_planning.dwa_kernels import unicycle_arcs_numpy
    rng = np.random.default_rng(seed)
    vs, ws = np.linspace(0.0, 1.0, 21), np.linspace(-0.8, 0.8, 41)
    ws[20] = 0.0 if seed % 2 else 3e-5                   # a straight and a nearly straight sample
    v, w = (a.ravel() for a in np.meshgrid(vs, ws, indexing='ij'))
    x0, y0, yaw0 = rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-np.pi, np.pi)
    ro = rollout(x0, y0, yaw0, v, w, 3.0, 0.1)
    x, y, yaw = unicycle_arcs_numpy(x0, y0, yaw0, v, w, 0.1 * np.arange(1, 31))   # the numpy form
    np.testing.assert_array_equal(ro.x, x)
    np.testing.assert_array_equal(ro.y, y)
    np.testing.assert_array_equal(ro.yaw, yaw)


def test_nearest_index_is_the_kd_trees():
    rng = np.random.default_rng(9)
    pts = grid_path(rng, 300)
    ref = PathReference(pts)
    for x, y in rng.uniform(0, 10, (500, 2)):
        assert ref.nearest_index(x, y) == int(ref.tree.query([x, y])[1])
