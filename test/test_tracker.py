"""The tracker of moving obstacles against geometry and the scene's truth (uv_planning/tracker.py),
and the mapper node's /obstacles.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from uv_planning.tracker import Tracker, TrackerConfig, cluster_points, components, fit_circle
from uv_sim.radar import Radar, RadarConfig, Worlds
from uv_sim.scene import parse_scene
from uv_sim.tools.track_truth import track_scene, true_centre, true_velocity

VELOCITY_BOUND_MPS = 0.15          # velocity RMS of a constant-velocity obstacle's track
AREA = {'bounds': {'x_min': -10, 'y_min': -10, 'x_max': 20, 'y_max': 10}, 'start': {'x': 0.0, 'y': 0.0},
        'goal': {'x': 1.0, 'y': 0.0}}


def circle(center, radius, velocity=None):
    ob = {'type': 'circle', 'center': list(center), 'radius': radius}
    if velocity is not None:
        ob['motion'] = {'velocity': list(velocity)}
    return ob


def scene_file(tmp_path, obstacles, three_d=False, name='t'):
    data = {'name': name, 'bounds': {'x_min': -5.0, 'y_min': -15.0, 'x_max': 35.0, 'y_max': 15.0},
            'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0, 'depth': 5.0 if three_d else 2.0},
            'goal': {'x': 30.0, 'y': 0.0, **({'depth': 5.0} if three_d else {})}, 'obstacles': obstacles}
    if three_d:
        data['seabed'] = {'depth': 15.0}
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


# ---- geometry ------------------------------------------------------------------------------------

def test_clusters_join_neighbours_and_split_gaps():
    a = np.column_stack([np.arange(0.0, 2.0, 0.3), np.zeros(7), np.zeros(7)])       # a chain, 0.3 m steps
    b = a + [3.0, 0.0, 0.0]                                                       # 1 m beyond its end
    count, labels = cluster_points(np.vstack([a, b]), 0.5)
    assert count == 2 and len(set(labels[:7])) == 1 and len(set(labels[7:])) == 1 and labels[0] != labels[7]
    # far from the sensor, neighbouring beams 1 m apart join when the angle allows it
    far = np.array([[20.0, 0.0, 0.0], [20.0, 1.0, 0.0]])
    assert cluster_points(far, 0.5)[0] == 2
    assert cluster_points(far, 0.5, np.linalg.norm(far, axis=1), math.radians(4.0))[0] == 1


def test_compiled_clusters_equal_the_kd_tree_pairs_components():
    """cluster_points (compiled, binned) against the k-d tree's pairs within the joining distance and
    components(): the same count and labels, with and without the range-scaled distance.
    """
    from scipy.spatial import cKDTree

    def reference(pts, distance_m, ranges_m, angle_rad):
        reach = max(distance_m, angle_rad * float(np.max(ranges_m)))
        pairs = cKDTree(pts).query_pairs(reach, output_type='ndarray')
        if len(pairs):
            d = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
            near = np.minimum(ranges_m[pairs[:, 0]], ranges_m[pairs[:, 1]])
            pairs = pairs[d <= np.maximum(distance_m, angle_rad * near)]
        return components(len(pts), pairs)

    rng = np.random.default_rng(4)
    for trial in range(200):
        n = int(rng.integers(1, 300))
        pts = rng.uniform(-10.0, 10.0, (n, 3)) * rng.choice([0.1, 1.0, 3.0])
        if trial % 2:
            pts[:, 2] = 0.0                                  # a 2-D scan's returns
        ranges = np.linalg.norm(pts - [15.0, 0.0, 0.0], axis=1)
        d, angle = float(rng.uniform(0.1, 2.0)), math.radians(float(rng.choice([0.0, 2.0, 4.0])))
        count, labels = cluster_points(pts, d, ranges, angle)
        ref_count, ref = reference(pts, d, ranges, angle)
        assert count == ref_count and np.array_equal(labels, ref), trial


def test_components_partition_as_scipy_does():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    rng = np.random.default_rng(0)
    for _ in range(100):
        n, m = int(rng.integers(1, 60)), int(rng.integers(0, 80))
        pairs = rng.integers(0, n, (m, 2))
        count, labels = components(n, pairs)
        ref_count, ref = connected_components(coo_matrix((np.ones(m), (pairs[:, 0], pairs[:, 1])), shape=(n, n)),
                                              directed=False)
        assert count == ref_count
        assert np.array_equal(labels[:, None] == labels[None, :], ref[:, None] == ref[None, :])


def test_circle_and_sphere_fits_find_the_centre_from_one_side():
    rng = np.random.default_rng(1)
    a = rng.uniform(-1.2, 1.2, 40)                                  # the side facing -x only
    arc = np.column_stack([5.0 - 0.8 * np.cos(a), 2.0 + 0.8 * np.sin(a)])
    c, r, resid = fit_circle(arc)
    assert np.allclose(c, [5.0, 2.0], atol=1e-9) and r == pytest.approx(0.8) and resid < 1e-9
    u = rng.normal(size=(60, 3))
    u[:, 0] = -np.abs(u[:, 0])
    cap = [1.0, -2.0, -6.0] + 0.5 * u / np.linalg.norm(u, axis=1)[:, None]
    c, r, _ = fit_circle(cap)
    assert np.allclose(c, [1.0, -2.0, -6.0], atol=1e-9) and r == pytest.approx(0.5)
    assert fit_circle(np.column_stack([np.arange(5.0), np.zeros(5)])) is None        # collinear


# ---- the filter and the bookkeeping, fed by the simulator's radar ---------------------------------

def radar_returns(scene, t_s, xy=(0.0, 0.0)):
    """The returns (n, 3) [m] of one level sweep at (x, y) on the scene at ``t_s``."""
    radar = Radar(RadarConfig(noise_sigma_m=0.01, seed=3))
    r = Worlds(scene).at(t_s).level_fan(radar, xy[0], xy[1], -2.0, 0.0)
    ok = np.isfinite(r)
    a = radar.body_angles_rad[ok]
    return np.column_stack([xy[0] + r[ok] * np.cos(a), xy[1] + r[ok] * np.sin(a), np.full(ok.sum(), -2.0)])


def run_tracker(scene, t_end_s, rate_hz=10.0, config=None):
    tracker, sets = Tracker(config or TrackerConfig(), 2), []
    for k in range(1, int(t_end_s * rate_hz) + 1):
        t = k / rate_hz
        pts = radar_returns(scene, t)
        sets.append(tracker.step(pts, np.zeros(len(pts), bool), np.array([0.0, 0.0, -2.0]), t))
    return tracker, sets


def test_two_crossing_obstacles_keep_their_ids():
    # Both pass (6, 0) at t = 10 s; seen from the origin they merge, then part.
    scene = parse_scene({'name': 'x', **AREA, 'obstacles': [circle([6.0, -5.0], 0.5, [0.0, 0.5]),
                                                           circle([6.0, 5.0], 0.5, [0.0, -0.5])]})
    tracker, sets = run_tracker(scene, 17.0)

    def ids_by_obstacle(out):
        got = {}
        for tr in out.tracks.tracks:
            d = [np.hypot(*(np.asarray(tr.position_m[:2]) - true_centre(scene, i, out.tracks.stamp_s)[:2]))
                 for i in (0, 1)]
            got[int(np.argmin(d))] = tr.id
        return got

    before, after = ids_by_obstacle(sets[70]), ids_by_obstacle(sets[-1])        # t = 7.1 s and 17 s
    assert set(before) == {0, 1} and before == after
    for tr in sets[-1].tracks.tracks:                                          # and their velocities
        i = next(k for k, v in after.items() if v == tr.id)
        assert np.linalg.norm(np.asarray(tr.velocity_mps[:2]) - true_velocity(scene, i, 17.0)[:2]) < 0.2


def test_a_track_ends_after_the_coast_time():
    scene = parse_scene({'name': 'c', **AREA, 'obstacles': [circle([5.0, -3.0], 0.5, [0.0, 0.4])]})
    cfg = TrackerConfig(max_coast_s=1.5)
    tracker, sets = run_tracker(scene, 3.0, config=cfg)
    assert len(sets[-1].tracks) == 1
    empty = np.zeros((0, 3))
    for k in range(1, 25):                                                      # the obstacle vanishes
        t = 3.0 + k / 10.0
        out = tracker.step(empty, np.zeros(0, bool), np.zeros(3), t)
        assert len(out.tracks) == (1 if k / 10.0 <= cfg.max_coast_s + 1e-9 else 0), t
        if out.tracks.tracks:                                                   # it coasts on its velocity
            assert out.tracks.tracks[0].position_m[1] == pytest.approx(-3.0 + 0.4 * t, abs=0.15)


def test_returns_of_moving_tracks_are_flagged_and_static_ones_are_not():
    scene = parse_scene({'name': 'f', **AREA, 'obstacles': [circle([5.0, -3.0], 0.5, [0.0, 0.4]),
                                                           circle([-4.0, 2.0], 0.5)]})
    _, sets = run_tracker(scene, 3.0)
    pts = radar_returns(scene, 3.0)
    last = sets[-1]
    near_moving = np.hypot(pts[:, 0] - 5.0, pts[:, 1] - (-3.0 + 1.2)) < 0.7
    near_static = np.hypot(pts[:, 0] + 4.0, pts[:, 1] - 2.0) < 0.7
    assert near_moving.any() and near_static.any()
    assert last.moving[near_moving].all() and not last.moving[near_static].any()
    assert len(last.tracks) == 1


# ---- the mapper's pipeline against the scene's truth (2-D radar, 3-D sonar) ----------------------

def test_constant_velocity_obstacle_radar_2d(tmp_path):
    path = scene_file(tmp_path, [{'type': 'circle', 'center': [14.0, -6.0], 'radius': 0.8,
                                  'motion': {'velocity': [-0.3, 0.5]}}])
    acc = track_scene(path, duration_s=25.0)
    assert acc.samples > 50 and acc.false_tracks == 0 and acc.id_switches == 0
    assert acc.velocity_rms_mps < VELOCITY_BOUND_MPS and acc.position_rms_m < 0.8    # within its radius


def test_constant_velocity_obstacle_sonar_3d(tmp_path):
    path = scene_file(tmp_path, [{'type': 'sphere', 'center': [24.0, 3.0, 5.0], 'radius': 0.8,
                                  'motion': {'velocity': [-0.5, -0.1, 0.0]}}], three_d=True)
    acc = track_scene(path, duration_s=30.0, overrides={'cluster_angle_deg': 6.0})
    assert acc.samples > 20 and acc.false_tracks == 0 and acc.id_switches == 0
    assert acc.velocity_rms_mps < VELOCITY_BOUND_MPS and acc.position_rms_m < 0.8


def test_static_walls_and_obstacles_make_no_track(tmp_path):
    path = scene_file(tmp_path, [{'type': 'polyline', 'points': [[2.0, 3.0], [28.0, 3.0]], 'thickness': 0.5},
                                 {'type': 'polyline', 'points': [[2.0, -3.0], [12.0, -3.0], [12.0, -8.0]],
                                  'thickness': 0.5},
                                 {'type': 'circle', 'center': [20.0, -2.0], 'radius': 0.6}])
    acc = track_scene(path, duration_s=40.0, speed_mps=1.0)
    assert acc.false_tracks == 0 and acc.samples == 0


# ---- the node ------------------------------------------------------------------------------------

def test_mapper_node_publishes_obstacles_with_the_moving_track(ros):
    from nav2_dynamic_msgs.msg import ObstacleArray
    from nav_msgs.msg import Odometry
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import LaserScan

    from uv_common.ros import RELIABLE_10, SENSOR
    from uv_planning.mapper_node import MapperNode
    from uv_planning.track_messages import tracks_from_msg
    mapper = ros.add(MapperNode(context=ros.context, parameter_overrides=[
        Parameter('x_min', value=-10.0), Parameter('y_min', value=-10.0), Parameter('x_max', value=20.0),
        Parameter('y_max', value=10.0)]))
    h = ros.node('feeder')
    scan_pub = h.create_publisher(LaserScan, '/scan', SENSOR)
    odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    got = []
    h.create_subscription(ObstacleArray, '/obstacles', got.append, RELIABLE_10)
    assert ros.spin_until(lambda: mapper.count_publishers('/scan') and scan_pub.get_subscription_count()
                          and mapper.count_subscribers('/obstacles'), 5)
    scene = parse_scene({'name': 'n', **AREA, 'obstacles': [circle([6.0, -4.0], 0.6, [0.0, 0.5])]})
    radar = Radar(RadarConfig(noise_sigma_m=0.01))
    worlds = Worlds(scene)
    n = 30
    for k in range(1, n + 1):
        t = 1.0 + k / 10.0
        stamp = (int(t), int(round((t - int(t)) * 1e9)))
        odom = Odometry()
        odom.header.frame_id, odom.child_frame_id = 'map', 'base_link'
        odom.header.stamp.sec, odom.header.stamp.nanosec = stamp
        odom.pose.pose.orientation.w = 1.0
        odom_pub.publish(odom)
        scan = LaserScan()
        scan.header.frame_id = 'base_link'
        scan.header.stamp.sec, scan.header.stamp.nanosec = stamp
        scan.angle_min, scan.angle_increment = radar.angle_min_rad, radar.angle_increment_rad
        scan.angle_max = radar.angle_max_rad
        scan.range_min, scan.range_max = 0.1, 10.0
        scan.ranges = [float(v) for v in worlds.at(t - 1.0).level_fan(radar, 0.0, 0.0, 0.0, 0.0)]
        scan_pub.publish(scan)
        assert ros.spin_until(lambda k=k: mapper.mapping.integrated >= k and len(got) >= k, 5), k
    assert all(m.header.frame_id == 'map' for m in got)
    last = tracks_from_msg(got[-1])
    assert not isinstance(last, str) and len(last) == 1
    tr = last.tracks[0]
    t_truth = n / 10.0
    v_err = np.linalg.norm(np.asarray(tr.velocity_mps[:2]) - true_velocity(scene, 0, t_truth)[:2])
    assert v_err < VELOCITY_BOUND_MPS
    assert np.linalg.norm(np.asarray(tr.position_m[:2]) - true_centre(scene, 0, t_truth)[:2]) < 0.6   # near side
    assert len(tracks_from_msg(got[0])) == 0                 # published before there is a track too


def test_walls_seen_for_the_first_time_make_no_moving_track_with_the_motion_evidence():
    # fig3d (the U trap) driven open loop: nothing moves, so every track is false. Without the
    # motion evidence (motion_evidence 0) the walls coming into view give moving tracks; with it
    # none, since no return of theirs comes into space the map held free.
    fig3d = Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'fig3d.yaml'
    off = track_scene(fig3d, duration_s=40.0, speed_mps=1.0, overrides={'motion_evidence': 0.0})
    on = track_scene(fig3d, duration_s=40.0, speed_mps=1.0)
    assert off.false_tracks > 0
    assert on.false_tracks == 0 and on.samples == 0


# ---- steady motion (3-D): a static surface's sliding centroid is not a moving thing ---------------

def test_window_fits_give_a_line_s_velocity_and_refuse_a_jumping_centroid():
    from uv_planning.tracker import steady_velocity, window_velocity
    t = np.arange(0.0, 1.61, 0.2)
    v = np.array([-0.6, 0.2, 0.1])
    line = np.array([5.0, 1.0, -6.0]) + t[:, None] * v
    assert np.allclose(window_velocity(t, line, 0.8, 1.6), v)
    assert np.allclose(steady_velocity(t, line, 1.6, 0.8, 0.5, 0.1, 0.15), v)
    jumps = line + np.where((np.arange(len(t)) % 2)[:, None] == 1, 0.8, 0.0) * np.array([0.0, 1.0, 0.0])
    jumps[5:] += np.array([0.0, 0.0, 1.5])        # the centroid jumps to another part of the surface
    assert steady_velocity(t, jumps, 1.6, 0.8, 0.5, 0.1, 0.15) is None
    assert steady_velocity(t, np.zeros((len(t), 3)), 1.6, 0.8, 0.5, 0.1, 0.15) is None    # standing still


def test_sensor_frame_velocity_is_the_sensor_s_plus_its_turn():
    from uv_planning.tracker import sensor_frame_velocity
    v = sensor_frame_velocity(np.array([10.0, 0.0, -8.0]), np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.1)
    assert np.allclose(v, [1.0, 1.0, 0.0])        # 10 m ahead, turning left at 0.1 rad/s


def tracker_3d_config(**overrides) -> TrackerConfig:
    """The tracker's parameters of ``config/3d/mapper.yaml``."""
    cfg = Path(__file__).resolve().parent.parent / 'config' / '3d' / 'mapper.yaml'
    values = yaml.safe_load(cfg.read_text())['mapper']['ros__parameters']
    names = set(TrackerConfig.__dataclass_fields__)
    return TrackerConfig(**{**{k: v for k, v in values.items() if k in names}, **overrides})


def sonar_drive(tmp_path, obstacles, seabed, config, duration_s=25.0, speed_mps=1.0, yaw_rate_radps=0.0,
                depth_m=6.0):
    """A sonar (the simulator's, 5 Hz) driven from (0, 0) along x at ``speed_mps``, turning at
    ``yaw_rate_radps``, on a scene, with a stand-in for the map: a 0.25 m voxel hit by returns not
    flagged moving in 2 readings is static, and every voxel not hit yet counts as held free (the
    worst case for the free-space evidence: any grazing beam held it free). Returns the tracker,
    the scene, and per reading (stamp [s], the published tracks).
    """
    from uv_sim.sonar import Sonar, SonarConfig
    data = {'name': 's', 'bounds': {'x_min': -5.0, 'y_min': -25.0, 'x_max': 45.0, 'y_max': 25.0},
            'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0, 'depth': depth_m},
            'goal': {'x': 40.0, 'y': 0.0, 'depth': depth_m}, 'seabed': seabed, 'obstacles': obstacles}
    path = tmp_path / 's.yaml'
    path.write_text(yaml.safe_dump(data))
    scene = parse_scene(yaml.safe_load(path.read_text()))
    worlds, sonar = Worlds(scene), Sonar(SonarConfig(range_max_m=20.0, noise_sigma_m=0.02, seed=1))
    tracker, out = Tracker(config, 3), []
    hits: dict[tuple[int, int, int], set[int]] = {}     # voxel → the readings that hit it, not flagged moving

    def keys(p):
        return [tuple(k) for k in np.floor(p / 0.25).astype(int)]

    pos, yaw, rate = np.array([0.0, 0.0, -depth_m]), 0.0, 5.0
    for k in range(1, int(duration_s * rate) + 1):
        t = k / rate
        yaw += yaw_rate_radps / rate
        pos = pos + speed_mps / rate * np.array([math.cos(yaw), math.sin(yaw), 0.0])
        pts = sonar.points(worlds.at(t).solids, pos, np.array([0.0, 0.0, yaw]))[:, :3].astype(float)
        c, s = math.cos(yaw), math.sin(yaw)
        world_pts = pos + pts @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T
        static = np.array([len(hits.get(key, ())) >= 2 for key in keys(world_pts)], bool)
        step = tracker.step(world_pts, static, pos, t,
                            lambda p: np.array([key not in hits for key in keys(p)], bool), yaw)
        for key, moving in zip(keys(world_pts), step.moving):
            if not moving:
                hits.setdefault(key, set()).add(k)
        out.append((t, step.tracks))
    return tracker, scene, out


LIMBS = [{'type': 'sphere', 'center': [12.0, 4.0, 6.0], 'radius': 1.5},      # beside the lane, at its depth
         {'type': 'sphere', 'center': [22.0, -3.0, 3.0], 'radius': 1.0}]     # and above it
DEEP = {'depth': 40.0}                                                       # the seabed out of range


@pytest.mark.parametrize('yaw_rate', [0.0, 0.03])
def test_round_solids_limbs_seen_from_a_moving_turning_sonar_give_no_moving_track(tmp_path, yaw_rate):
    # Nothing moves: every moving track is false. Passing two spheres while turning, their limbs'
    # returns come into voxels not hit before and slide with the view: the free-space evidence
    # alone (motion_window_s 0) makes moving tracks of them; their centres' velocity is not steady
    # over two windows, or is the sensor frame's, so with it none.
    old, _, _ = sonar_drive(tmp_path, LIMBS, DEEP, tracker_3d_config(motion_window_s=0.0), yaw_rate_radps=yaw_rate)
    new, _, _ = sonar_drive(tmp_path, LIMBS, DEEP, tracker_3d_config(), yaw_rate_radps=yaw_rate)
    assert new.moving_started == 0
    if yaw_rate > 0.0:
        assert old.moving_started > 0


def test_a_vehicle_at_the_same_depth_is_proven_moving_within_a_few_readings(tmp_path):
    # Head-on at the same depth (the other vehicle at 0.6 m/s, this one at 1 m/s), past the limbs:
    # proven moving within 12 readings (2.4 s) of its first return, its velocity within 0.2 m/s of
    # the truth, and nothing else moving.
    mover = {'type': 'sphere', 'center': [36.0, 0.5, 6.0], 'radius': 0.8, 'motion': {'velocity': [-0.6, 0.0, 0.0]}}
    tracker, scene, out = sonar_drive(tmp_path, [*LIMBS, mover], DEEP, tracker_3d_config())
    i = len(LIMBS)
    first_seen = first_moving = None
    for t, tracks in out:
        pos = np.array([t * 1.0, 0.0, -6.0])
        centre = true_centre(scene, i, t)
        if first_seen is None and np.linalg.norm(centre - pos) - 0.8 <= 20.0:
            first_seen = t
        for tr in tracks.tracks:
            assert np.linalg.norm(np.asarray(tr.position_m) - centre) < 2.0       # no false track
            if first_moving is None:
                first_moving = t
                assert np.linalg.norm(np.asarray(tr.velocity_mps) - true_velocity(scene, i, t)) < 0.2
    assert first_seen is not None and first_moving is not None
    assert first_moving - first_seen <= 12 / 5.0 + 1e-9


def test_clusters_with_a_tiny_joining_distance_over_a_wide_cloud():
    """More cubes than an int64 numbers: the k-d tree's way, the same answer (each point alone)."""
    pts = np.array([[0.0, 0.0, 0.0], [1e6, 1e6, 1e6], [1e6, 1e6, 1e6 + 1e-10]])
    count, labels = cluster_points(pts, 1e-9)
    assert count == 2 and labels.tolist() == [0, 1, 1]
