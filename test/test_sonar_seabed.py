"""The sonar's seabed cast over many hills (issue 26): the cells' bounds hold, and the hit ranges
are those of the plain march (the kernel before the cells: one Lipschitz bound for the region,
bisection), written out here as the reference, on random poses over seabed_transit_3d's seabed.
"""

import math

import numpy as np
from conftest import CONFIG
from numba import njit

from uv_common.frames import rotation_matrix_from_rpy
from uv_sim.solids import Seabed, Solids, lipschitz, seabed_depth_kernel
from uv_sim.sonar import Sonar, SonarConfig, cast_rays_3d, seabed_floor_cells
from uv_sim.spatial import LocalSolids
from uv_sim.tools.long_scenes import load_mission

LONG = CONFIG / 'scenes' / 'long' / 'seabed_transit_3d.yaml'


@njit
def _reference_seabed(ox, oy, od, dx, dy, dd, params, hills, lip, t_max):
    """The ray's first crossing of the seabed within t_max (inf if none): steps of gap / (lip·|d_xy| +
    |d_depth|), at least 2 cm, then bisection to 1e-7 m.
    """
    gap = seabed_depth_kernel(params, hills, ox, oy) - od
    if gap <= 0.0:
        return 0.0
    rate = lip * math.sqrt(dx * dx + dy * dy) + abs(dd)
    t = 0.0
    while t < t_max:
        t_new = min(t + max(gap / rate, 0.02), t_max)
        g_new = seabed_depth_kernel(params, hills, ox + t_new * dx, oy + t_new * dy) - (od + t_new * dd)
        if g_new <= 0.0:
            lo, hi = t, t_new
            while hi - lo >= 1e-7:
                mid = 0.5 * (lo + hi)
                if seabed_depth_kernel(params, hills, ox + mid * dx, oy + mid * dy) - (od + mid * dd) > 0.0:
                    lo = mid
                else:
                    hi = mid
            return hi
        t, gap = t_new, g_new
    return math.inf


@njit
def _reference_fan(ox, oy, oz, dirs, params, hills, lip, range_m):
    out = np.full(dirs.shape[0], math.inf)
    for i in range(dirs.shape[0]):
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        t_max = range_m if dz <= 1e-12 else min(range_m, -oz / dz)
        r = _reference_seabed(ox, oy, -oz, dx, dy, -dz, params, hills, lip, t_max)
        if r <= t_max:
            out[i] = r
    return out


def reference_cast(seabed: Seabed, origin, dirs, range_m):
    """(B,) ranges [m] of unit ENU rays to the seabed alone, ending at the surface (depth 0)."""
    params, hills = seabed.params, np.ascontiguousarray(seabed.hills, float).reshape(-1, 4)
    return _reference_fan(float(origin[0]), float(origin[1]), float(origin[2]), np.ascontiguousarray(dirs, float),
                          params, hills, lipschitz(params, hills), float(range_m))


def test_floor_cells_bound_depth_and_slope():
    seabed = load_mission(LONG).scene.solids.seabed
    params, hills = seabed.params, np.ascontiguousarray(seabed.hills, float)
    x0, y0, c, n = 180.0, -30.0, 2.0, 30                     # 60 m × 60 m among the tallest hills
    cells = seabed_floor_cells(params, hills, x0, y0, c, n)
    rng = np.random.default_rng(3)
    i, j = rng.integers(0, n, 4000), rng.integers(0, n, 4000)
    x, y = x0 + (i + rng.random(4000)) * c, y0 + (j + rng.random(4000)) * c
    assert np.all(seabed.depth_at(x, y) >= cells[i, j, 0] - 1e-9)
    h = 1e-5
    gx = (seabed.depth_at(x + h, y) - seabed.depth_at(x - h, y)) / (2 * h)
    gy = (seabed.depth_at(x, y + h) - seabed.depth_at(x, y - h)) / (2 * h)
    assert np.all(np.hypot(gx, gy) <= cells[i, j, 1] + 1e-6)
    # tight enough to matter: on average within half a metre of the least depth sampled in the cell
    s9 = (np.arange(9) + 0.5) / 9
    xs = x0 + (np.arange(n)[:, None, None, None] + s9[None, None, :, None]) * c
    ys = y0 + (np.arange(n)[None, :, None, None] + s9[None, None, None, :]) * c
    least = seabed.depth_at(xs, ys).min(axis=(2, 3))
    assert np.all(least >= cells[:, :, 0] - 1e-9)
    assert float(np.mean(least - cells[:, :, 0])) < 0.5


def test_sonar_seabed_hits_equal_the_plain_march_over_many_hills():
    """300 random poses over the 30-hill seabed, each a 64 × 16 fan at a random attitude, cast as the
    simulator does (the seabed near the pose, :class:`LocalSolids`, with its regional slope bound):
    every beam hits or misses as the reference does on the same seabed, at the same range within 1e-6 m.
    """
    scene = load_mission(LONG).scene
    local = LocalSolids(scene.solids)
    assert not local.small
    sonar = Sonar(SonarConfig())
    rng = np.random.default_rng(11)
    beams = hits = 0
    for _ in range(300):
        x, y = rng.uniform(-10.0, 510.0), rng.uniform(-40.0, 40.0)
        floor = float(scene.solids.seabed.depth_at(x, y))
        origin = np.array([x, y, -rng.uniform(1.0, max(floor - 0.3, 1.5))])
        rot = rotation_matrix_from_rpy(rng.uniform(-0.2, 0.2), rng.uniform(-0.6, 0.6), rng.uniform(-math.pi, math.pi))
        dirs = np.ascontiguousarray(sonar.body_dirs @ rot.T)
        near = Solids(seabed=local.near(x, y, 20.0).seabed)            # its hills that matter here
        got = cast_rays_3d(near, origin, dirs, 20.0)
        want = reference_cast(near.seabed, origin, dirs, 20.0)
        np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
        hit = np.isfinite(want)
        np.testing.assert_allclose(got[hit], want[hit], rtol=0.0, atol=1e-6)
        beams, hits = beams + len(dirs), hits + int(hit.sum())
    assert 0.1 * beams < hits < 0.9 * beams                  # both kinds of beam were tried


def test_single_rays_and_unbounded_range_keep_the_plain_march():
    """The altimeter's one ray and a cast without a range limit take the march without cells."""
    seabed = load_mission(LONG).scene.solids.seabed
    s = Solids(seabed=seabed)
    for x, y in [(240.0, -27.0), (100.0, 5.0), (20.0, 30.0)]:
        origin = np.array([x, y, -1.0])
        down = np.array([[0.0, 0.0, -1.0], [0.3, 0.1, -0.9]])
        down = down / np.linalg.norm(down, axis=1, keepdims=True)
        want = reference_cast(seabed, origin, down, 1e9)
        np.testing.assert_allclose(cast_rays_3d(s, origin, down), want, rtol=0, atol=1e-6)
        np.testing.assert_allclose(cast_rays_3d(s, origin, down[:1], 60.0), want[:1], rtol=0, atol=1e-6)
