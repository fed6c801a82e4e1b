"""The spatial index (uv_sim.spatial) gives the answers of the whole scene: casts, clearances, metrics.

Truth: the brute-force functions over every obstacle (uv_sim.scene.distance, uv_sim.radar.cast_rays,
uv_sim.solids.signed_distance, uv_sim.sonar.cast_rays_3d) on random scenes far larger than a sensor's
reach, at random poses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_common.frames import rotation_matrix_from_rpy
from uv_sim.radar import Radar, RadarConfig, Worlds
from uv_sim.scene import distance, parse_scene
from uv_sim.solids import signed_distance
from uv_sim.sonar import Sonar, SonarConfig, cast_rays_3d
from uv_sim.spatial import LocalGeometry, LocalSolids, PrimitiveIndex, seabed_near
from uv_sim.tools.metrics import local_clearances
from uv_sim.tools.scene_gen import GenOptions, random_scene

SIZE_M = 200.0


def big_scene(seed: int, dim: int = 2, hills: int = 0):
    data = random_scene(seed, GenOptions(dim=dim, size_m=SIZE_M, obstacles=(150, 200)))
    if hills:
        rng = np.random.default_rng(seed)
        data['seabed'] = {'depth': 30.0, 'hills': [
            {'center': [float(v) for v in rng.uniform(0.0, SIZE_M, 2)], 'height': float(rng.uniform(1.0, 8.0)),
             'radius': float(rng.uniform(3.0, 15.0))} for _ in range(hills)]}
        data['start']['depth'] = data['goal']['depth'] = 5.0
        data['obstacles'] = [ob for ob in data['obstacles'] if ob['type'] == 'sphere' or ob['type'] == 'box'
                             and ob['center'][2] + ob['size'][2] / 2 < 20.0] + data['obstacles'][:20]
        for ob in data['obstacles']:
            if 'depth_range' in ob:
                ob['depth_range'] = [ob['depth_range'][0], 18.0]
    return parse_scene(data)


def poses(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-5.0, SIZE_M + 5.0, (n, 2)), rng.uniform(-math.pi, math.pi, n)])


def test_a_small_scene_is_not_indexed():
    """fig3d-sized scenes are cast and measured against everything, as before the index."""
    scene = parse_scene(random_scene(1, GenOptions(size_m=30.0, obstacles=(5, 8))))
    world = Worlds(scene).at(0.0)
    radar = Radar(RadarConfig())
    assert world.near(3.0, 4.0, radar.reach_m) is scene.geometry
    for x, y, yaw in poses(10, 1) * [0.15, 0.15, 1.0]:
        np.testing.assert_array_equal(world.level_fan(radar, x, y, -2.0, yaw), radar.scan(scene.geometry, x, y, yaw))
        assert world.clearance_m(np.array([x, y, 0.0])) == float(distance(scene.geometry, [x, y])[0])


def test_index_finds_exactly_the_circles_within_reach():
    rng = np.random.default_rng(0)
    centers, radii = rng.uniform(-500, 500, (400, 2)), rng.uniform(0.1, 30.0, 400)
    radii[:3] = 900.0                                              # wider than MAX_CELLS_PER_PRIMITIVE
    index = PrimitiveIndex(centers, radii, cell_m=7.0)
    for x, y, reach in zip(*rng.uniform(-600, 600, (2, 50)), rng.uniform(0.0, 80.0, 50)):
        want = np.flatnonzero(np.hypot(centers[:, 0] - x, centers[:, 1] - y) - radii <= reach)
        np.testing.assert_array_equal(index.near(x, y, reach), want)
    box = index.near_box(-10.0, 5.0, 30.0, 9.0, 4.0)
    dx = np.maximum(np.maximum(-10.0 - centers[:, 0], centers[:, 0] - 30.0), 0.0)
    dy = np.maximum(np.maximum(5.0 - centers[:, 1], centers[:, 1] - 9.0), 0.0)
    np.testing.assert_array_equal(box, np.flatnonzero(np.hypot(dx, dy) - radii <= 4.0))


@pytest.mark.parametrize('seed', [1])
def test_2d_sweeps_and_clearance_equal_brute_force(seed):
    scene = big_scene(seed)
    world = Worlds(scene).at(0.0)
    radar = Radar(RadarConfig(beams=360, range_max_m=10.0))
    hits = 0
    for x, y, yaw in poses(30, seed):
        got = world.level_fan(radar, x, y, -2.0, yaw)
        want = radar.scan(scene.geometry, x, y, yaw)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)      # a matrix product's rounding
        hits += int(np.isfinite(got).sum())
        rot = rotation_matrix_from_rpy(0.3, -0.2, yaw)
        np.testing.assert_allclose(world.rotated_fan(radar, np.array([x, y, -2.0]), rot),
                                   radar.scan_rotated(scene.geometry, np.array([x, y]), rot), rtol=0, atol=1e-12)
        assert world.clearance_m(np.array([x, y, -2.0])) == pytest.approx(
            float(distance(scene.geometry, [x, y])[0]), abs=1e-12)
    assert hits > 500                                         # the sweeps did meet obstacles
    pts = poses(1500, seed + 10)[:, :2]
    np.testing.assert_allclose(LocalGeometry(scene.geometry, cell_m=5.0).distance(pts),
                               distance(scene.geometry, pts), rtol=0, atol=1e-12)


def test_3d_casts_and_distance_equal_brute_force():
    scene = big_scene(3, dim=3, hills=40)
    assert scene.seabed is not None and len(scene.seabed.hills) == 40
    world = Worlds(scene).at(0.0)
    radar = Radar(RadarConfig(beams=180, range_max_m=15.0))
    sonar = Sonar(SonarConfig(h_beams=32, v_beams=8, range_max_m=20.0))
    kept = []
    for x, y, yaw in poses(30, 3):
        pos = np.array([x, y, -6.0])
        got = world.level_fan(radar, x, y, -6.0, yaw)
        want = radar.scan_3d(scene.solids, x, y, -6.0, yaw)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
        near = world.solids_near(x, y, sonar.config.range_max_m)
        kept.append(len(near.seabed.hills))
        rpy = np.array([0.0, 0.4, yaw])                        # pitched down: the sonar sees the seabed
        np.testing.assert_allclose(sonar.ranges(near, pos, rpy), sonar.ranges(scene.solids, pos, rpy),
                                   rtol=0, atol=1e-6)
        assert world.clearance_m(pos) == pytest.approx(float(signed_distance(scene.solids, pos)[0]), abs=1e-9)
    assert max(kept) < 40                                      # some hills were left out
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(0, SIZE_M, (500, 2)), rng.uniform(-25.0, -1.0, 500)])
    np.testing.assert_allclose(LocalSolids(scene.solids).distance(pts), signed_distance(scene.solids, pts),
                               rtol=0, atol=1e-9)
    down = np.tile([0.0, 0.0, -1.0], (1, 1))
    for p in pts[:50]:
        sb = seabed_near(scene.seabed, p[0] - 50, p[1] - 50, p[0] + 50, p[1] + 50)
        from uv_sim.solids import Solids
        assert cast_rays_3d(Solids(seabed=sb), p, down, 50.0)[0] == pytest.approx(
            cast_rays_3d(Solids(seabed=scene.seabed), p, down, 50.0)[0], abs=1e-6)


def test_moving_obstacles_are_cast_where_they_are():
    data = random_scene(5, GenOptions(size_m=SIZE_M, obstacles=(100, 120), moving=6))
    scene = parse_scene(data)
    worlds = Worlds(scene)
    radar = Radar(RadarConfig(range_max_m=12.0))
    for t, (x, y, yaw) in zip(np.linspace(0.0, 60.0, 25), poses(25, 5)):
        whole = scene.at(float(t))
        world = worlds.at(float(t))
        np.testing.assert_allclose(world.level_fan(radar, x, y, -2.0, yaw), radar.scan(whole.geometry, x, y, yaw),
                                   rtol=0, atol=1e-12)
        assert world.clearance_m(np.array([x, y, 0.0])) == pytest.approx(
            float(distance(whole.geometry, [x, y])[0]), abs=1e-12)


def test_metrics_clearances_equal_the_scene_ones():
    scene = parse_scene(random_scene(6, GenOptions(size_m=SIZE_M, obstacles=(150, 200), moving=3)))
    rng = np.random.default_rng(6)
    t = np.sort(rng.uniform(0, 100, 4000))
    pts = np.cumsum(rng.normal(0, 0.5, (4000, 2)), axis=0) + [SIZE_M / 2, SIZE_M / 2]
    for a, b in zip(local_clearances(scene, t, pts), scene.clearances(t, pts)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
