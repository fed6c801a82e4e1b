"""The compiled lookahead point and path depth against their numpy reference: the same floats."""

import numpy as np
import pytest

from uv_control.regulator import (
    lookahead_target,
    lookahead_target_numpy,
    path_depth_at,
    path_depth_at_numpy,
)


@pytest.mark.parametrize('seed', range(40))
def test_compiled_lookahead_and_depth_equal_numpy(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    steps = rng.normal(0.0, 0.4, (n, 3))
    if seed % 5 == 0 and n > 3:
        steps[2] = 0.0                                 # a repeated point: a zero-length segment
    path = np.cumsum(steps, axis=0)
    for _ in range(20):
        x, y = path[int(rng.integers(0, n)), :2] + rng.normal(0.0, 1.0, 2)
        look = float(rng.choice([0.0, 0.3, 2.0, 50.0]))
        want = lookahead_target_numpy(path[:, :2], x, y, look)
        got = lookahead_target(path[:, :2], x, y, look)
        assert got.tolist() == want.tolist()
        assert path_depth_at(path, x, y, look) == path_depth_at_numpy(path, x, y, look)
