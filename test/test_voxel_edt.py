"""The windowed 3-D distance transform (uv_planning/voxel_edt.py) against the full transform
cropped (uv_planning.voxel.squared_distance_voxels, itself against brute force), and the 3-D
planner's and mapper's updates that use it against full rebuilds.
"""

from __future__ import annotations

import numpy as np

from uv_planning.voxel import squared_distance_voxels
from uv_planning.voxel_edt import squared_distance_in_box, squared_distance_window


def brute_d2(occ: np.ndarray, cap: float) -> np.ndarray:
    """Squared distance [voxels²] to the nearest occupied voxel by brute force, inf beyond the cap."""
    pts = np.argwhere(occ)
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in occ.shape], indexing='ij'), -1).reshape(-1, 3)
    if not len(pts):
        return np.full(occ.shape, np.inf, np.float32)
    d2 = ((grid[:, None, :] - pts[None, :, :]) ** 2).sum(-1).min(1).astype(np.float32)
    d2[d2 > np.float32(cap * cap)] = np.inf
    return d2.reshape(occ.shape)


def test_full_transform_is_the_brute_force():
    rng = np.random.default_rng(1)
    occ = rng.random((9, 11, 13)) < 0.02
    assert np.array_equal(squared_distance_voxels(occ, 4.2), brute_d2(occ, 4.2))


def test_window_equals_the_full_transform_cropped():
    rng = np.random.default_rng(7)
    for trial in range(150):
        shape = tuple(int(n) for n in rng.integers(1, 26, 3))
        occ = rng.random(shape) < rng.choice([0.0, 0.002, 0.02, 0.2])
        if trial % 3 == 0:
            occ[..., int(rng.integers(0, shape[2]))] = True          # a wall
        cap = float(rng.uniform(0.5, 12.0))
        lo = [int(rng.integers(0, n)) for n in shape]
        hi = [int(rng.integers(a + 1, n + 1)) for a, n in zip(lo, shape)]
        got = squared_distance_window(occ, cap, lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])
        want = squared_distance_voxels(occ, cap)[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
        assert np.array_equal(got, want), (trial, shape, cap, lo, hi)


def test_box_update_equals_the_new_grids_transform():
    """Voxels changed in a box: the field outside the grown box is unchanged, inside it is the new one."""
    rng = np.random.default_rng(3)
    shape, cap = (30, 40, 36), 6.6
    occ = rng.random(shape) < 0.003
    occ[-1] = True
    d2 = squared_distance_voxels(occ, cap)
    for _ in range(10):
        new = occ.copy()
        lo = [int(rng.integers(0, n - 4)) for n in shape]
        box = tuple(v for a in lo for v in (a, a + 4))
        sl = tuple(slice(box[2 * i], box[2 * i + 1]) for i in range(3))
        new[sl] = rng.random((4, 4, 4)) < 0.2
        where, sub = squared_distance_in_box(new, box, cap)
        d2[where] = sub
        assert np.array_equal(d2, squared_distance_voxels(new, cap))
        occ = new


def test_planner_costmap_equals_the_full_rebuild():
    """VoxelPlanner.take_map updated in boxes: costmap, distance and margin equal a fresh planner's."""
    from uv_planning.navigator import NavigatorConfig
    from uv_planning.voxel import VoxelSpec
    from uv_planning.voxel_parts import Nav3DConfig, VoxelPlanner

    spec = VoxelSpec.from_bounds(0.0, 0.0, 12.0, 10.0, 6.0, 0.25)
    cfg3d = Nav3DConfig(spec=spec)
    rng = np.random.default_rng(5)

    def planner() -> VoxelPlanner:
        p = VoxelPlanner(cfg3d)
        p.configure(NavigatorConfig(), cfg3d)
        return p

    live = planner()
    occ = np.zeros(spec.shape, bool)
    occ[4:12, 10:30, 16] = True
    for _ in range(10):
        occ = occ.copy()
        on = np.argwhere(occ)
        for k, r, c in on[rng.choice(len(on), size=min(3, len(on)), replace=False)]:
            occ[k, r, c] = False
        for _ in range(4):
            occ[tuple(int(rng.integers(0, n)) for n in spec.shape)] = True
        centres = np.stack(spec.voxel_to_world(*np.nonzero(occ)), axis=1)
        live.take_map(centres)
        fresh = planner()
        fresh.take_map(centres)
        assert np.array_equal(live.costmap3d, fresh.costmap3d)
        assert np.array_equal(live.distance3d, fresh.distance3d)
        assert np.array_equal(live.margin3d, fresh.margin3d)
