"""The planner's window-scale shortcuts (issue 26, session 10) against their plain definitions."""

import math

import numpy as np

from uv_planning.coarse import resample


def test_coarse_resample_keeps_corners_and_spacing():
    """Every corner kept in order, points at most a step apart along each segment, as many as the
    segments' lengths need (a zero-length segment one point).
    """
    rng = np.random.default_rng(5)
    for k in range(300):
        pts = rng.uniform(-50.0, 50.0, (int(rng.integers(1, 12)), 2))
        if k % 7 == 0 and len(pts) > 1:
            pts[1] = pts[0]
        step = float(rng.uniform(0.2, 4.0))
        out = resample(pts, step)
        seg = np.diff(pts, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        need = [max(math.ceil(d / step), 1) for d in lengths]
        assert len(out) == 1 + sum(need)
        ends = np.cumsum([0, *need])
        np.testing.assert_allclose(out[ends], pts, atol=1e-9)          # the corners, in order
        gaps = np.hypot(*np.diff(out, axis=0).T)
        assert (gaps <= step + 1e-9).all()
        for i, (a, d) in enumerate(zip(pts[:-1], seg)):             # on their segment
            part = out[ends[i]:ends[i + 1] + 1] - a
            cross = part[:, 0] * d[1] - part[:, 1] * d[0]
            assert np.allclose(cross, 0.0, atol=1e-7 * max(lengths[i], 1.0) ** 2)


def test_changed_box_is_the_box_of_the_differing_cells():
    from uv_planning.grid_parts import changed_box
    rng = np.random.default_rng(6)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 40, 2))
        last = rng.integers(-1, 3, (h, w)).astype(np.int8)
        new = last.copy()
        for _ in range(int(rng.integers(0, 4))):
            new[rng.integers(0, h), rng.integers(0, w)] = rng.integers(-1, 3)
        rows, cols = np.nonzero(last != new)
        want = (0, 0, 0, 0) if not len(rows) else (rows.min(), rows.max() + 1, cols.min(), cols.max() + 1)
        assert tuple(changed_box(last, new)) == tuple(int(v) for v in want)
    assert changed_box(None, new) is None
