"""3-D scene fields: validation, exact distances against brute force, the shipped 3-D scenes."""

import math

import numpy as np
import pytest
import yaml
from conftest import SCENES

from uv_sim.scene import SceneError, check_start_clearance, distance, load_scene, parse_scene
from uv_sim.solids import Seabed, Solids, seabed_distance, signed_distance
from uv_sim.tools.metrics import trajectory_metrics, trajectory_metrics_3d

BASE = {'name': 't', 'bounds': {'x_min': 0, 'y_min': 0, 'x_max': 20, 'y_max': 20},
        'start': {'x': 1, 'y': 1, 'depth': 5}, 'goal': {'x': 19, 'y': 19}, 'obstacles': []}
SCENES_3D = SCENES / '3d'


def scene_with(**changes):
    d = yaml.safe_load(yaml.safe_dump(BASE))
    d.update(changes)
    return d


@pytest.mark.parametrize('data, where, what', [
    (scene_with(obstacles=[{'type': 'circle', 'center': [5, 5], 'radius': 1, 'depth_range': [5, 2]}]),
     'obstacles[0].depth_range', 'top < bottom'),
    (scene_with(obstacles=[{'type': 'circle', 'center': [5, 5], 'radius': 1, 'depth_range': [-1, 2]}]),
     'obstacles[0].depth_range', '>= 0'),
    (scene_with(obstacles=[{'type': 'circle', 'center': [5, 5], 'radius': 1, 'depth_range': [1]}]),
     'obstacles[0].depth_range', '[top, bottom]'),
    (scene_with(obstacles=[{'type': 'box', 'center': [5, 5, 3], 'size': [1, 0, 1]}]), 'obstacles[0].size[1]', '> 0'),
    (scene_with(obstacles=[{'type': 'box', 'center': [5, 5], 'size': [1, 1, 1]}]), 'obstacles[0].center',
     '[x, y, depth]'),
    (scene_with(obstacles=[{'type': 'box', 'center': [5, 5, 3]}]), 'obstacles[0]', 'missing field "size"'),
    (scene_with(obstacles=[{'type': 'sphere', 'center': [5, 5, 3], 'radius': -2}]), 'obstacles[0].radius', '> 0'),
    (scene_with(obstacles=[{'type': 'sphere', 'center': [5, 5, 3], 'radius': 1, 'depth_range': [0, 1]}]),
     'obstacles[0]', 'unknown field'),
    (scene_with(seabed={'depth': 10, 'hills': [{'center': [5, 5], 'height': 2, 'radius': 0}]}),
     'seabed.hills[0].radius', '> 0'),
    (scene_with(seabed={'depth': 10, 'hills': [{'center': [5, 5], 'height': 2}]}), 'seabed.hills[0]',
     'missing field "radius"'),
    (scene_with(seabed={'depth': 10, 'slope': 0.1}), 'seabed', 'unknown field'),
    (scene_with(seabed={'slope_x': 0.1}), 'seabed', 'missing field "depth"'),
    (scene_with(seabed={'depth': 4}), 'start.depth', 'not above the seabed'),
    (scene_with(seabed={'depth': 10, 'slope_x': -0.4}), 'goal.depth', 'not above the seabed'),
    (scene_with(obstacles=[{'type': 'sphere', 'center': [1, 1, 4], 'radius': 1.5}]), 'obstacles[0]',
     'contains the start'),
    (scene_with(obstacles=[{'type': 'box', 'center': [19, 19, 9], 'size': [2, 2, 2]}],
                goal={'x': 19, 'y': 19, 'depth': 8.5}), 'obstacles[0]', 'contains the goal'),
    (scene_with(obstacles=[{'type': 'polyline', 'points': [[0, 1], [3, 1]], 'thickness': 0.5,
                            'depth_range': [4, 6]}]), 'obstacles[0]', 'contains the start'),
    (scene_with(start={'x': 1, 'y': 1}, seabed={'depth': 10}), 'start.depth', 'below the surface'),
    (scene_with(goal={'x': 19, 'y': 19, 'depth': -1}), 'goal.depth', '>= 0'),
])
def test_malformed_3d_scene_names_file_place_and_field(data, where, what):
    with pytest.raises(SceneError) as err:
        parse_scene(data, 'bad.yaml')
    msg = str(err.value)
    assert msg.startswith(f'bad.yaml: {where}:'), msg
    assert what in msg, msg


def test_depth_range_outside_the_start_depth_is_no_collision():
    s = parse_scene(scene_with(obstacles=[{'type': 'polyline', 'points': [[0, 1], [3, 1]], 'thickness': 0.5,
                                           'depth_range': [6, 9]}]))
    assert s.is_3d
    assert s.distance_3d([1, 1, -5])[0] == pytest.approx(1.0)          # 1 m above the wall's top


def test_goal_depth_defaults_to_start_depth_and_2d_scene_is_unchanged():
    s = parse_scene(scene_with())
    assert s.goal.depth == 5.0 and not s.is_3d
    s2 = parse_scene(scene_with(obstacles=[{'type': 'circle', 'center': [5, 5], 'radius': 1}]))
    assert s2.geometry.circles.tolist() == [[5.0, 5.0, 1.0]] and not s2.geometry.polygons
    # Without depth_range the 3-D distance is the 2-D one at every depth.
    pts = np.array([[7.0, 5.0, -1.0], [5.0, 5.5, -30.0], [1.0, 9.0, -4.0]])
    np.testing.assert_allclose(s2.distance_3d(pts), distance(s2.geometry, pts[:, :2]))


# ---- exact distances against brute force --------------------------------------------------------

def surface_samples_box(c, size, yaw, h=0.02):
    """Dense points on a box's six faces, in (x, y, depth)."""
    hl, hw, hh = np.asarray(size) / 2
    pts = []
    for axis, half in enumerate((hl, hw, hh)):
        others = [a for a in range(3) if a != axis]
        halves = np.array([hl, hw, hh])
        u = np.arange(-halves[others[0]], halves[others[0]] + 1e-9, h)
        v = np.arange(-halves[others[1]], halves[others[1]] + 1e-9, h)
        uu, vv = np.meshgrid(u, v)
        for sgn in (-1, 1):
            p = np.zeros((uu.size, 3))
            p[:, axis] = sgn * half
            p[:, others[0]], p[:, others[1]] = uu.ravel(), vv.ravel()
            pts.append(p)
    p = np.concatenate(pts)
    cs, sn = math.cos(yaw), math.sin(yaw)
    return np.stack([c[0] + cs * p[:, 0] - sn * p[:, 1], c[1] + sn * p[:, 0] + cs * p[:, 1], c[2] + p[:, 2]], 1)


def surface_samples_prism(poly, top, bottom, h=0.02):
    """Dense points on a convex polygon prism's walls and caps, in (x, y, depth)."""
    poly = np.asarray(poly, float)
    pts = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        n = int(np.ceil(np.linalg.norm(b - a) / h)) + 1
        s = np.linspace(0, 1, n)[:, None]
        line = a + s * (b - a)
        for dd in np.arange(top, bottom + 1e-9, h):
            pts.append(np.hstack([line, np.full((n, 1), dd)]))
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + 1e-9, h), np.arange(lo[1], hi[1] + 1e-9, h))
    cap = np.stack([gx.ravel(), gy.ravel()], 1)
    g = parse_scene(scene_with(obstacles=[{'type': 'polygon', 'points': poly.tolist()}])).geometry
    cap = cap[distance(g, cap) <= 1e-9]
    for dd in (top, bottom):
        pts.append(np.hstack([cap, np.full((len(cap), 1), dd)]))
    return np.concatenate(pts)


def brute(points_xyd, samples):
    return np.array([np.min(np.linalg.norm(samples - p, axis=1)) for p in points_xyd])


def test_box_distance_matches_brute_force():
    rng = np.random.default_rng(1)
    c, size, yaw = (10.0, 5.0, 6.0), (4.0, 2.0, 3.0), math.radians(30)
    s = Solids(boxes=np.array([[*c, size[0] / 2, size[1] / 2, size[2] / 2, yaw]]))
    pts = np.vstack([rng.uniform([5, 0, 2], [15, 10, 10], (40, 3)), [[10, 5, 6], [10.5, 5.2, 6.5]]])
    got = signed_distance(s, pts * [1, 1, -1])                                 # x, y, depth -> ENU
    want = brute(pts, surface_samples_box(c, size, yaw))
    np.testing.assert_allclose(np.abs(got), want, atol=0.015)
    assert got[-2] == pytest.approx(-1.0) and got[-1] < 0 and np.sum(got < 0) >= 2


def test_prism_distance_matches_brute_force_and_is_2d_inside_its_range():
    rng = np.random.default_rng(2)
    poly = [[2, 2], [6, 2], [7, 5], [3, 6]]
    s = parse_scene(scene_with(obstacles=[{'type': 'polygon', 'points': poly, 'depth_range': [3, 7]}]))
    pts = rng.uniform([0, 0, 0], [9, 8, 10], (40, 3))
    got = s.distance_3d(pts * [1, 1, -1])
    want = brute(pts, surface_samples_prism(poly, 3, 7))
    np.testing.assert_allclose(np.abs(got), want, atol=0.015)
    mid = np.array([[1.0, 1.0, -5.0]])                                       # within the depth range
    assert s.distance_3d(mid)[0] == pytest.approx(distance(s.geometry, mid[:, :2])[0])


def test_sphere_and_circle_prism_distance_closed_form():
    s = parse_scene(scene_with(obstacles=[{'type': 'sphere', 'center': [10, 10, 6], 'radius': 2},
                                          {'type': 'circle', 'center': [4, 14], 'radius': 1,
                                           'depth_range': [2, 8]}]))
    assert s.distance_3d([10, 13, -10])[0] == pytest.approx(5.0 - 2.0)
    assert s.distance_3d([10, 10, -6.5])[0] == pytest.approx(-1.5)
    assert s.distance_3d([7, 14, -10])[0] == pytest.approx(math.hypot(2, 2))   # edge of the bottom rim
    assert s.distance_3d([4, 14, -1])[0] == pytest.approx(1.0)                # above the top cap


@pytest.mark.parametrize('seabed', [
    Seabed(15.0),
    Seabed(15.0, 0.1, -0.3),
    Seabed(14.0, 0.0, 0.05, np.array([[10.0, 10.0, 6.0, 3.0], [14.0, 7.0, -2.0, 1.5]])),
])
def test_seabed_distance_matches_brute_force(seabed):
    rng = np.random.default_rng(3)
    pts = rng.uniform([4, 4, 2], [16, 16, 16], (25, 3))
    got = seabed_distance(seabed, pts * [1, 1, -1])
    for p, g in zip(pts, got):
        floor = float(seabed.depth_at(p[0], p[1]))
        r = abs(floor - p[2]) + 0.05
        gx, gy = np.meshgrid(np.linspace(p[0] - r, p[0] + r, 301), np.linspace(p[1] - r, p[1] + r, 301))
        surf = np.stack([gx.ravel(), gy.ravel(), seabed.depth_at(gx, gy).ravel()], 1)
        want = np.min(np.linalg.norm(surf - p, axis=1))
        assert abs(g) == pytest.approx(want, abs=max(2e-3, 0.01 * r * 2 / 300 * 2)), (p, g, want)
        assert abs(g) <= want + 1e-9                                          # never worse than a sample
        assert np.sign(g) == np.sign(floor - p[2])


def test_flat_and_sloping_seabed_distance_analytic():
    assert seabed_distance(Seabed(15.0), [3, 4, -5])[0] == pytest.approx(10.0)
    sb = Seabed(15.0, 0.3, 0.0)                                               # plane depth = 15 + 0.3 x
    assert seabed_distance(sb, [0, 0, -5])[0] == pytest.approx(10.0 / math.hypot(1, 0.3), abs=1e-9)
    assert seabed_distance(sb, [0, 0, -20])[0] == pytest.approx(-5.0 / math.hypot(1, 0.3), abs=1e-9)


# ---- hull clearance, metrics, shipped scenes ---------------------------------------------------

def test_start_closer_than_hull_radius_is_refused():
    s = parse_scene(scene_with(obstacles=[{'type': 'circle', 'center': [1.5, 1], 'radius': 0.3}]), 'x.yaml')
    with pytest.raises(SceneError, match=r'x.yaml: obstacles\[0\]: 0.2 m from the start'):
        check_start_clearance(s, 0.3)
    check_start_clearance(s, 0.1)
    s3 = parse_scene(scene_with(seabed={'depth': 5.2}), 'y.yaml')
    with pytest.raises(SceneError, match='y.yaml: start.depth: 0.2 m above the seabed'):
        check_start_clearance(s3, 0.3)


def test_metrics_3d_clearance_altitude_depths():
    s = parse_scene(scene_with(seabed={'depth': 12.0},
                               obstacles=[{'type': 'sphere', 'center': [10, 10, 5], 'radius': 1}]))
    t = np.arange(5.0)
    traj = np.stack([t, [1, 5, 10, 10, 19], [1, 5, 10, 10, 19], [-5, -5, -8, -9, -5], np.full(5, 0.05)], 1)
    m = trajectory_metrics_3d(traj, s, np.array([19, 19, -5]), 0.5, 0.1)
    assert m.min_clearance_m == pytest.approx(2.0) and m.min_clearance_index == 2   # 3 m under the centre
    assert m.min_altitude_m == pytest.approx(3.0)
    assert (m.min_depth_m, m.max_depth_m) == (5.0, 9.0)
    assert m.time_to_goal_s == 4.0
    # The 2-D metrics of a 2-D scene are what they always were.
    s2 = parse_scene(scene_with(obstacles=[{'type': 'circle', 'center': [10, 10], 'radius': 1}]))
    m2 = trajectory_metrics(traj[:, [0, 1, 2, 4]], s2.geometry, np.array([19, 19]), 0.5, 0.1)
    assert m2.min_clearance_m == pytest.approx(-1.0)


@pytest.mark.parametrize('path', sorted(SCENES_3D.glob('*.yaml')))
def test_shipped_3d_scenes_load_with_a_reason(path):
    assert path.read_text().startswith('#'), 'each 3-D scene says why it exists'
    s = load_scene(path)
    assert s.is_3d
    check_start_clearance(s, 0.3)
    for p in (s.start, s.goal):
        assert s.distance_3d([p.x, p.y, -p.depth])[0] > 2.0                  # a passing distance clear


def test_shipped_3d_scene_names():
    names = {p.stem for p in SCENES_3D.glob('*.yaml')}
    assert {'box_trap', 'wall_over', 'wall_under', 'window', 'seabed_hill', 'rising_seabed',
            'floating_solids', 'enclosed_goal'} <= names


def test_plot_run_side_view_and_3d_metrics(tmp_path):
    pytest.importorskip('matplotlib')
    from uv_sim.tools.plot_run import metrics_3d, plot
    s = load_scene(SCENES_3D / 'wall_over.yaml')
    y = np.linspace(0, 20, 201)
    z = -np.where(np.abs(y - 10) < 4, 1.5, 9.0)                               # over the 4 m top at 1.5 m
    run = {'traj': np.column_stack([y, np.full_like(y, 10.0), y, np.full_like(y, 0.5)]), 'z': z,
           'plans': [], 'costmap': None}
    m = metrics_3d(run, s, {'_min_clearance_index': 0})
    assert m['min_clearance_m'] == pytest.approx(2.5) and m['min_altitude_m'] == pytest.approx(6.0)
    assert (m['min_depth_m'], m['max_depth_m']) == (1.5, 9.0)
    out = tmp_path / 'side.png'
    plot(run, s.geometry, np.array([10, 0]), np.array([10, 20]), m, out, 'wall_over', s)
    assert out.stat().st_size > 10_000
