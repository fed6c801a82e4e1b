"""Moving obstacles, the world: motion validation (one row a case), the pose at chosen times against
hand-computed ones (each repeat mode, face_travel, start_s, depth), the scene at time t, and the
clearance to a moving obstacle at the same instant against geometry.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from uv_sim.scene import SceneError, check_start_clearance, parse_scene

BOUNDS = {'x_min': -20.0, 'y_min': -20.0, 'x_max': 60.0, 'y_max': 20.0}


def scene2d(*obstacles, start=(0.0, 0.0), goal=(50.0, 0.0)) -> dict:
    return {'name': 'moving', 'bounds': BOUNDS, 'start': {'x': start[0], 'y': start[1]},
            'goal': {'x': goal[0], 'y': goal[1]}, 'obstacles': list(obstacles)}


def scene3d(*obstacles) -> dict:
    d = scene2d(*obstacles)
    d['start']['depth'] = d['goal']['depth'] = 5.0
    d['seabed'] = {'depth': 30.0}
    return d


CIRCLE = {'type': 'circle', 'center': [40.0, 0.0], 'radius': 1.0}


def with_motion(motion, base=CIRCLE) -> dict:
    ob = copy.deepcopy(base)
    ob['motion'] = motion
    return ob


# --------------------------------------------------------------------------------------------
# Validation: one row a case; each refusal names the file, the obstacle index and the field
# --------------------------------------------------------------------------------------------

BAD_MOTIONS = [
    ('not a mapping', [1.0, 0.0], 'obstacles[0].motion', 'must be a mapping'),
    ('neither', {'speed': 1.0}, 'obstacles[0].motion', 'needs "velocity"'),
    ('velocity and path', {'velocity': [1.0, 0.0], 'path': [[0.0, 0.0]], 'speed': 1.0},
     'obstacles[0].motion', 'not both'),
    ('speed zero', {'path': [[30.0, 0.0]], 'speed': 0.0}, 'obstacles[0].motion.speed', 'must be > 0'),
    ('speed negative', {'path': [[30.0, 0.0]], 'speed': -0.5}, 'obstacles[0].motion.speed', 'must be > 0'),
    ('speed missing', {'path': [[30.0, 0.0]]}, 'obstacles[0].motion', 'missing field "speed"'),
    ('speed NaN', {'path': [[30.0, 0.0]], 'speed': float('nan')}, 'obstacles[0].motion.speed', 'finite'),
    ('empty path', {'path': [], 'speed': 1.0}, 'obstacles[0].motion.path', 'non-empty'),
    ('path not a list', {'path': 'north', 'speed': 1.0}, 'obstacles[0].motion.path', 'non-empty'),
    ('unknown repeat', {'path': [[30.0, 0.0]], 'speed': 1.0, 'repeat': 'bounce'},
     'obstacles[0].motion.repeat', 'unknown repeat'),
    ('velocity of 1 value', {'velocity': [1.0]}, 'obstacles[0].motion.velocity', 'must be [vx, vy]'),
    ('velocity of 4 values', {'velocity': [1.0, 0.0, 0.0, 0.0]}, 'obstacles[0].motion.velocity', 'must be'),
    ('velocity a string', {'velocity': 'fast'}, 'obstacles[0].motion.velocity', 'must be'),
    ('velocity inf', {'velocity': [float('inf'), 0.0]}, 'obstacles[0].motion.velocity[0]', 'finite'),
    ('path point of 1 value', {'path': [[30.0]], 'speed': 1.0}, 'obstacles[0].motion.path[0]', 'must be'),
    ('path point of 4 values', {'path': [[30.0, 0.0, 1.0, 2.0]], 'speed': 1.0}, 'obstacles[0].motion.path[0]',
     'must be'),
    ('depth in a 2-D scene (velocity)', {'velocity': [1.0, 0.0, 0.1]}, 'obstacles[0].motion', 'a depth'),
    ('depth in a 2-D scene (path)', {'path': [[30.0, 0.0, 2.0]], 'speed': 1.0}, 'obstacles[0].motion', 'a depth'),
    ('first point where it stands', {'path': [[40.0, 0.0]], 'speed': 1.0}, 'obstacles[0].motion.path[0]',
     'repeats the previous'),
    ('repeated point', {'path': [[30.0, 0.0], [30.0, 0.0]], 'speed': 1.0}, 'obstacles[0].motion.path[1]',
     'repeats the previous'),
    ('speed with a velocity', {'velocity': [1.0, 0.0], 'speed': 1.0}, 'obstacles[0].motion.speed',
     'belongs to a "path"'),
    ('repeat with a velocity', {'velocity': [1.0, 0.0], 'repeat': 'loop'}, 'obstacles[0].motion.repeat',
     'belongs to a "path"'),
    ('unknown field', {'velocity': [1.0, 0.0], 'accel': 1.0}, 'obstacles[0].motion', 'unknown field'),
    ('negative start_s', {'velocity': [1.0, 0.0], 'start_s': -1.0}, 'obstacles[0].motion.start_s', '>= 0'),
    ('face_travel not a bool', {'velocity': [1.0, 0.0], 'face_travel': 'yes'}, 'obstacles[0].motion.face_travel',
     'true or false'),
]


@pytest.mark.parametrize('motion, where, what', [r[1:] for r in BAD_MOTIONS], ids=[r[0] for r in BAD_MOTIONS])
def test_malformed_motion_is_refused_in_one_line_naming_the_field(motion, where, what):
    with pytest.raises(SceneError) as exc:
        parse_scene(scene2d(with_motion(motion)), 'moving.yaml')
    msg = str(exc.value)
    assert msg.startswith(f'moving.yaml: {where}: ') and what in msg and '\n' not in msg, msg


def test_a_start_inside_the_hull_radius_at_t0_is_refused():
    s = parse_scene(scene2d(with_motion({'velocity': [5.0, 0.0]},
                                        {'type': 'circle', 'center': [1.3, 0.0], 'radius': 1.0})), 'm.yaml')
    with pytest.raises(SceneError, match=r'm.yaml: obstacles\[0\]: 0.3 m from the start, closer than the hull'):
        check_start_clearance(s, 0.5)


def test_motion_on_every_obstacle_type_and_depth_in_3d():
    moving = {'velocity': [0.0, 0.5]}
    obstacles = [
        {'type': 'circle', 'center': [10.0, 0.0], 'radius': 1.0},
        {'type': 'polyline', 'points': [[15.0, -2.0], [15.0, 2.0]], 'thickness': 0.5},
        {'type': 'polygon', 'points': [[20.0, 0.0], [22.0, 0.0], [21.0, 2.0]]},
        {'type': 'corner', 'vertex': [25.0, 0.0], 'leg_length': 2.0, 'orientation_deg': 0.0, 'thickness': 0.5},
        {'type': 'half_rectangle', 'center': [30.0, 0.0], 'width': 3.0, 'depth': 2.0, 'orientation_deg': 0.0,
         'thickness': 0.5},
    ]
    s = parse_scene(scene2d(*(with_motion(moving, ob) for ob in obstacles)))
    assert s.moving_indices == [0, 1, 2, 3, 4] and not s.has_static
    at = s.at(4.0)
    for before, after in zip(s.obstacle_geometry, at.obstacle_geometry):      # everything 2 m north
        for p, q in zip(before.polygons, after.polygons):
            np.testing.assert_allclose(q, p + [0.0, 2.0])
        np.testing.assert_allclose(after.circles[:, :2], before.circles[:, :2] + [0.0, 2.0])
    s3 = parse_scene(scene3d(with_motion({'velocity': [0.0, 0.0, 0.5]},
                                         {'type': 'box', 'center': [20.0, 0.0, 6.0], 'size': [4.0, 2.0, 2.0]}),
                             with_motion({'path': [[30.0, 4.0, 9.0]], 'speed': 1.0},
                                         {'type': 'sphere', 'center': [30.0, 0.0, 5.0], 'radius': 1.0})))
    at = s3.at(4.0)
    assert at.obstacle_solids[0].boxes[0, 2] == pytest.approx(8.0)                    # sank 2 m
    np.testing.assert_allclose(at.obstacle_solids[1].spheres[0], [30.0, 4.0 * 4 / math.hypot(4, 4),
                                                                  5.0 + 4.0 * 4 / math.hypot(4, 4), 1.0])


# --------------------------------------------------------------------------------------------
# The pose at time t, against hand-computed positions
# --------------------------------------------------------------------------------------------

def motion_of(motion, base=CIRCLE, three_d=False):
    return (parse_scene(scene3d(with_motion(motion, base))) if three_d
            else parse_scene(scene2d(with_motion(motion, base)))).motions[0]


PI = math.pi
SQUARE = {'path': [[44.0, 0.0], [44.0, 3.0]], 'speed': 1.0}          # from (40, 0): legs of 4, 3 (and 5 back)
POSES = [
    # (case, motion, t [s], expected (dx, dy, d_depth, turn))
    ('velocity', {'velocity': [-0.6, 0.2]}, 10.0, (-6.0, 2.0, 0.0, 0.0)),
    ('velocity before start_s', {'velocity': [-0.6, 0.0], 'start_s': 5.0}, 3.0, (0.0, 0.0, 0.0, 0.0)),
    ('velocity after start_s', {'velocity': [-0.6, 0.0], 'start_s': 5.0}, 10.0, (-3.0, 0.0, 0.0, 0.0)),
    ('velocity, face_travel changes nothing', {'velocity': [0.0, 1.0], 'face_travel': True}, 2.0,
     (0.0, 2.0, 0.0, 0.0)),
    ('stop, first leg', dict(SQUARE), 2.5, (2.5, 0.0, 0.0, 0.0)),
    ('stop, second leg', dict(SQUARE), 5.0, (4.0, 1.0, 0.0, 0.0)),
    ('stop, after the end', dict(SQUARE), 100.0, (4.0, 3.0, 0.0, 0.0)),
    ('stop, after the end, face_travel', dict(SQUARE, face_travel=True), 100.0, (4.0, 3.0, 0.0, PI / 2)),
    ('stop, on a vertex: the next leg', dict(SQUARE, face_travel=True), 4.0, (4.0, 0.0, 0.0, PI / 2)),
    ('loop, the closing leg', dict(SQUARE, repeat='loop', face_travel=True), 9.5,
     (2.0, 1.5, 0.0, math.atan2(-3.0, -4.0))),
    ('loop, round again', dict(SQUARE, repeat='loop'), 13.0, (1.0, 0.0, 0.0, 0.0)),
    ('reverse, going back', dict(SQUARE, repeat='reverse', face_travel=True), 8.0, (4.0, 2.0, 0.0, -PI / 2)),
    ('reverse, back on the first leg', dict(SQUARE, repeat='reverse', face_travel=True), 11.0,
     (3.0, 0.0, 0.0, PI)),
    ('reverse, out again', dict(SQUARE, repeat='reverse'), 15.0, (1.0, 0.0, 0.0, 0.0)),
    ('reverse, start_s', dict(SQUARE, repeat='reverse', start_s=10.0), 17.0, (4.0, 3.0, 0.0, 0.0)),
]


@pytest.mark.parametrize('motion, t, expected', [r[1:] for r in POSES], ids=[r[0] for r in POSES])
def test_pose_at_time_t(motion, t, expected):
    got = motion_of(motion).offsets(t)[0]
    np.testing.assert_allclose(got[:3], expected[:3], atol=1e-12)
    assert math.remainder(got[3] - expected[3], 2 * PI) == pytest.approx(0.0, abs=1e-12)


def test_pose_in_3d_follows_the_depth_of_the_path_and_velocity():
    sphere = {'type': 'sphere', 'center': [30.0, 0.0, 5.0], 'radius': 1.0}
    m = motion_of({'path': [[40.0, 0.0, 7.0], [40.0, 5.0]], 'speed': 1.0}, sphere, three_d=True)
    leg = math.hypot(10.0, 2.0)
    np.testing.assert_allclose(m.offsets(leg / 2)[0], [5.0, 0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.offsets(leg + 2.0)[0], [10.0, 2.0, 2.0, 0.0], atol=1e-12)  # depth kept
    m = motion_of({'velocity': [0.0, 0.0, 0.25]}, sphere, three_d=True)
    np.testing.assert_allclose(m.offsets(8.0)[0], [0.0, 0.0, 2.0, 0.0])


def test_face_travel_turns_the_shape_about_its_reference_point():
    box = {'type': 'box', 'center': [10.0, -8.0, 2.0], 'size': [6.0, 2.0, 3.0], 'orientation_deg': 90.0}
    s = parse_scene(scene3d(with_motion({'path': [[10.0, 8.0], [-6.0, 8.0]], 'speed': 0.5, 'face_travel': True},
                                        box)))
    at = s.at(32.0 + 20.0)                       # 16 m north, then 10 m of 16 west: turned +90°
    b = at.obstacle_solids[0].boxes[0]
    np.testing.assert_allclose(b[:3], [0.0, 8.0, 2.0], atol=1e-12)
    assert b[6] == pytest.approx(math.radians(180.0))
    corners = at.obstacle_geometry[0].polygons[0]                              # the footprint turned too
    np.testing.assert_allclose(np.sort(corners[:, 0]), [-3.0, -3.0, 3.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(np.sort(corners[:, 1]), [7.0, 7.0, 9.0, 9.0], atol=1e-9)


# --------------------------------------------------------------------------------------------
# The scene at time t, and the clearance at the same instant
# --------------------------------------------------------------------------------------------

def test_a_static_scene_is_never_rebuilt():
    from uv_sim.radar import Worlds
    s = parse_scene(scene2d(CIRCLE))
    assert not s.has_moving and s.at(12.3) is s
    worlds = Worlds(s)
    assert worlds.at(0.0) is worlds.at(7.5) is worlds.at(1e4)


def test_clearance_to_a_moving_obstacle_at_the_same_instant():
    s = parse_scene(scene2d(with_motion({'velocity': [-0.5, 0.0]}),
                            {'type': 'circle', 'center': [20.0, 10.0], 'radius': 2.0}))
    t = np.array([0.0, 10.0, 20.0, 40.0])
    pts = np.array([[30.0, 0.0], [30.0, 0.0], [30.0, 0.0], [30.0, 3.0]])
    static, moving = s.clearances(t, pts)
    centre_x = 40.0 - 0.5 * t                          # 40, 35, 30, 20
    np.testing.assert_allclose(moving, np.hypot(pts[:, 0] - centre_x, pts[:, 1]) - 1.0)
    np.testing.assert_allclose(static, np.hypot(pts[:, 0] - 20.0, pts[:, 1] - 10.0) - 2.0)
    assert moving[2] == pytest.approx(-1.0)            # inside it at t = 20 s


def test_clearance_to_a_turning_polygon_matches_the_moved_geometry():
    from uv_sim.scene import distance
    tri = {'type': 'polygon', 'points': [[40.0, 0.0], [43.0, 0.0], [40.0, 2.0]]}
    s = parse_scene(scene2d(with_motion({'path': [[40.0, 6.0], [34.0, 6.0]], 'speed': 1.0, 'repeat': 'loop',
                                         'face_travel': True}, tri)))
    rng = np.random.default_rng(3)
    t = rng.uniform(0.0, 40.0, 50)
    pts = rng.uniform([25.0, -5.0], [50.0, 12.0], (50, 2))
    _, moving = s.clearances(t, pts)
    direct = [distance(s.at(float(ti)).obstacle_geometry[0], p[None, :])[0] for ti, p in zip(t, pts)]
    np.testing.assert_allclose(moving, direct, atol=1e-9)


def test_metrics_split_static_and_moving():
    from uv_sim.tools.metrics import scene_trajectory_metrics
    s = parse_scene(scene2d(with_motion({'velocity': [-1.0, 0.0]}),
                            {'type': 'circle', 'center': [10.0, 5.0], 'radius': 1.0}))
    t = np.linspace(0.0, 20.0, 201)
    traj = np.column_stack([t, t, np.zeros_like(t), np.zeros_like(t), np.ones_like(t)])   # east at 1 m/s
    m = scene_trajectory_metrics(traj, s, np.array([50.0, 0.0]), 0.5, 0.1)
    # head-on: the gap 40 − 2t closes at t = 19.5 s (surfaces touch), inside at t = 20 s: −1 m
    assert m.min_clearance_moving_m == pytest.approx(-1.0) and m.min_clearance_m == pytest.approx(-1.0)
    assert m.min_clearance_static_m == pytest.approx(4.0)                     # passing under (10, 5)
    m = scene_trajectory_metrics(traj, parse_scene(scene2d(CIRCLE)), np.array([50.0, 0.0]), 0.5, 0.1)
    assert m.min_clearance_moving_m is None and m.min_clearance_static_m == pytest.approx(19.0)


# --------------------------------------------------------------------------------------------
# The shipped moving-obstacle scenes
# --------------------------------------------------------------------------------------------

MOVING_SCENES = sorted((Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'moving').glob('*.yaml'))


@pytest.mark.parametrize('path', MOVING_SCENES, ids=[p.stem for p in MOVING_SCENES])
def test_shipped_moving_scenes_load_say_why_and_start_clear(path):
    from uv_sim.scene import load_scene
    s = load_scene(path)
    assert s.has_moving and path.read_text().startswith('# ')            # each says why it exists
    check_start_clearance(s, 0.3)                                         # the hull radius of config/
    assert s.is_3d == path.stem.endswith('_3d') and s.name == f'moving_{path.stem}'


def test_the_moving_scenes_cover_the_encounters():
    assert {p.stem for p in MOVING_SCENES} >= {
        'head_on', 'crossing_starboard', 'crossing_port', 'overtaking', 'overtaken', 'diver_corridor',
        'several_crossing', 'parked_leaves', 'surface_vessel_3d', 'same_depth_vehicle_3d'}


def test_the_result_json_carries_both_clearances_null_when_unknown():
    import json

    from uv_sim.tools.result import ScenarioResult
    d = json.loads(ScenarioResult(scene='x', min_clearance_m=2.5, min_clearance_static_m=2.5).to_json())
    assert d['min_clearance_static_m'] == 2.5 and d['min_clearance_moving_m'] is None
