"""The 3-D dynamic window's distance lookup (uv_planning.voxel_parts.DepthProfileField.at, compiled
in session 10) against the grid's own indexing (VoxelSpec.world_to_voxel / in_bounds) in numpy.
"""

from __future__ import annotations

import numpy as np

from uv_planning.voxel import VoxelSpec
from uv_planning.voxel_parts import DepthProfileField


def reference_at(spec: VoxelSpec, dist: np.ndarray, x, y, depth, bias_m: float) -> np.ndarray:
    k, r, c = spec.world_to_voxel(x, y, -np.asarray(depth, float))
    ok = spec.in_bounds(k, r, c)
    out = np.zeros(np.shape(ok), np.float32)
    out[ok] = dist[k[ok], r[ok], c[ok]]
    return np.maximum(out - bias_m, 0.0)


def test_compiled_lookup_equals_the_grid_indexing():
    spec = VoxelSpec.from_bounds(-3.0, 2.0, 9.0, 14.0, 8.0, 0.25)
    rng = np.random.default_rng(2)
    dist = rng.uniform(0.0, 4.0, spec.shape).astype(np.float32)
    field = DepthProfileField(spec, dist, 0.1, 0.2)
    for trial in range(40):
        shape = (int(rng.integers(1, 30)), int(rng.integers(1, 20)))
        x = rng.uniform(-5.0, 11.0, shape)
        y = rng.uniform(0.0, 16.0, shape)
        depth = rng.uniform(-1.0, 10.0, shape)
        if trial % 4 == 0:                                    # on voxel faces exactly, and the grid's edges
            x = np.round(x * 4.0) / 4.0
            depth = np.round(depth * 4.0) / 4.0
        field.bias_m = float(rng.choice([0.0, 0.25]))
        got = field.at(x, y, depth)
        want = reference_at(spec, dist, x, y, depth, field.bias_m)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got, want), trial
    # not finite: off the grid (0), as the numpy indexing gives for a point it cannot place
    got = field.at(np.array([np.nan, np.inf, 1.0]), np.array([3.0, 3.0, 3.0]), np.array([1.0, 1.0, 1.0]))
    assert got[0] == 0.0 and got[1] == 0.0 and got[2] == max(dist[4, 4, 16] - np.float32(field.bias_m), 0.0)
