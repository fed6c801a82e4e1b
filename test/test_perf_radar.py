"""The compiled edge crossing of the radar against its numpy form: the same ranges."""

import numpy as np
import pytest

from uv_sim.radar import _edge_hits, cast_rays_edges_numpy


@pytest.mark.parametrize('seed', range(8))
def test_compiled_edge_hits_equal_numpy(seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-10, 10, 360) if seed % 2 else np.linspace(-np.pi, np.pi, 360, endpoint=False)
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    start = rng.uniform(-8, 8, (15, 2))
    e = rng.uniform(-4, 4, (15, 2))
    e[0] = d[3] * 2.0                                   # an edge parallel to a ray
    ao = start - rng.uniform(-1, 1, 2)
    best = np.full(360, np.inf)
    best[::7] = rng.uniform(0, 5, len(best[::7]))
    np.testing.assert_array_equal(_edge_hits(best, d, e, ao), np.minimum(best, cast_rays_edges_numpy(d, e, ao)))
