"""Issue 26 in 3-D: the rolling voxel window (mapper), the coarse layer and plans beyond the window
(planner), against fixed maps and known geometry (no ROS)."""

import math

import numpy as np
import pytest

from uv_planning.mapping import EVIDENCE_STATIC, MapperConfig
from uv_planning.voxel import LogOddsVoxelMap, VoxelGridConfig, VoxelSpec, VoxelWindow, squared_distance_voxels

CONFIG = MapperConfig(passing_distance_m=1.0, soft_cost_distance_m=0.5, static_confirm_s=0.0,
                      decay_time_constant_s=5.0)


def _pings(rng, track, n_points=300):
    """Clouds around a vehicle moving along ``track`` (x, y, z) [m]: returns on a sphere of 1–6 m."""
    for i, p in enumerate(track):
        d = rng.normal(size=(n_points, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        pts = p + d * rng.uniform(1.0, 6.0, (n_points, 1))
        pts[:, 2] = np.clip(pts[:, 2], -7.9, -0.1)
        yield i * 0.2, np.asarray(p, float), pts


def test_window_geometry_from_the_config():
    small = VoxelGridConfig(resolution_m=0.25, x_min=0, y_min=0, x_max=40, y_max=40, window_size_m=50)
    assert small.window() is None and small.held_bounds() == (0, 0, 40, 40)
    big = VoxelGridConfig(resolution_m=0.25, x_min=0, y_min=0, x_max=2000, y_max=2000, depth_max_m=100,
                          window_size_m=50, coarse_resolution_m=1.0)
    win = big.window()
    assert (win.ny, win.nx, win.step, win.world.nz) == (200, 200, 4, 400)
    assert big.held_bounds() == (0, 0, 50, 50)
    assert win.corner(1000.3, 500.0) == (1900, 3900)                 # centred, on whole steps
    assert win.corner(1000.3 + 0.9, 500.0, (1900, 3900)) == (1900, 3900)   # within a step: kept
    assert win.corner(1.0, 1.0) == (0, 0) and win.corner(1999.0, 1999.0) == (7800, 7800)   # clamped
    spec = win.spec((1900, 3900))
    assert (spec.origin_x, spec.origin_y, spec.shape) == (975.0, 475.0, (400, 200, 200))


def test_rolling_window_keeps_voxels_exact_against_a_fixed_map():
    """Same clouds into a fixed map over the whole bounds and a rolling window: on the voxels that
    stayed inside the window all along, log-odds, occupancy, evidence equal the fixed map's, the
    distance too away from the edges by the cap; the window moved several times."""
    world = VoxelSpec.from_bounds(0.0, 0.0, 40.0, 12.0, 8.0, 0.25)
    win = VoxelWindow.of(world, 16.0, 1.0)
    fixed = LogOddsVoxelMap(world, CONFIG)
    rolling = LogOddsVoxelMap(world, CONFIG, win)
    rng = np.random.default_rng(3)
    track = [(x, 6.0, -4.0) for x in np.linspace(8.0, 16.0, 25)]
    inside = np.ones((world.ny, world.nx), bool)             # world columns inside every window
    for t, origin, pts in _pings(rng, track):
        fixed.insert_cloud(pts, origin, 10.0, t_s=t)
        rolling.follow(origin[0], origin[1])
        rolling.insert_cloud(pts, origin, 10.0, t_s=t)
        r0, c0 = rolling.corner
        mask = np.zeros_like(inside)
        mask[r0:r0 + win.ny, c0:c0 + win.nx] = True
        inside &= mask
    assert rolling.shifts >= 3
    r0, c0 = rolling.corner
    rows, cols = np.nonzero(inside)
    box = (slice(None), slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    lbox = (slice(None), slice(rows.min() - r0, rows.max() + 1 - r0), slice(cols.min() - c0, cols.max() + 1 - c0))
    assert cols.max() - cols.min() > 20
    assert np.array_equal(rolling.log_odds[lbox], fixed.log_odds[box])
    assert np.array_equal(rolling.occupied[lbox], fixed.occupied[box])
    assert np.array_equal(rolling.evidence[lbox], fixed.evidence[box])
    assert rolling.occupied.sum() > 100
    n = int(math.ceil(CONFIG.max_distance_m / 0.25)) + 1
    inner = (slice(None), slice(n, -n), slice(n, -n))
    assert np.allclose(rolling.distance_m[lbox][inner], fixed.distance_m[box][inner], atol=2e-3)
    # and the whole window's distance is the field of its own voxels (the entering strips recomputed)
    d2 = squared_distance_voxels(np.ascontiguousarray(rolling.occupied), CONFIG.max_distance_m / 0.25)
    own = np.minimum(np.sqrt(d2) * 0.25, CONFIG.max_distance_m)
    cc = (slice(None), slice(None), slice(n, -n))            # away from the edge the window left behind
    assert np.allclose(rolling.distance_m[cc][:, :, -4 * n:], own[cc][:, :, -4 * n:], atol=2e-3)
    # the published layers' grid is the window's
    assert rolling.spec.origin_x == c0 * 0.25 and rolling.spec.grid.width == win.nx
