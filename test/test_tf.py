"""TF and sensor mounts: vehicle_sim's /tf and /tf_static, sensors simulated at their mounts, and the
mapper placing returns through the mount (from /tf_static or from its parameters).

The oracles are worked out here by hand: ray-circle intersections from the mount's origin, points
on the obstacle's circle, quaternions of single-axis rotations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from conftest import CONFIG
from rclpy.parameter import Parameter

pytest.importorskip('tf2_msgs.msg', reason='tf2_msgs is not importable: run `make setup`')

# The off-centre, rotated radar of the tests: 0.5 m ahead, 0.2 m right, 0.1 m up, turned 30° left.
RADAR_XYZ = [0.5, -0.2, 0.1]
RADAR_RPY = [0.0, 0.0, math.radians(30.0)]
SONAR_XYZ = [0.3, 0.0, -0.15]
SONAR_RPY = [0.0, 0.4, 0.0]
# The scene: one round pillar, the vehicle 4 m from it, facing 20° left of east.
START = (2.0, 3.0, math.radians(20.0))
PILLAR = (6.5, 4.0, 1.0)             # centre x, y [m], radius [m]


def scene_file(tmp_path) -> str:
    f = tmp_path / 'pillar.yaml'
    f.write_text(yaml.safe_dump({
        'name': 'pillar', 'bounds': {'x_min': -2.5, 'y_min': -2.5, 'x_max': 22.5, 'y_max': 22.5},
        'start': {'x': START[0], 'y': START[1], 'yaw': START[2], 'depth': 2.0}, 'goal': {'x': 20.0, 'y': 20.0},
        'obstacles': [{'type': 'circle', 'center': list(PILLAR[:2]), 'radius': PILLAR[2]}]}))
    return str(f)


def sim_node(ros, tmp_path, **params):
    from uv_sim.vehicle_sim_node import VehicleSimNode
    over = [Parameter('scene_file', value=scene_file(tmp_path)), Parameter('publish_clock', value=True),
            Parameter('real_time_factor', value=0.0), Parameter('radar_noise_sigma_m', value=0.0)]
    over += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(VehicleSimNode(context=ros.context, parameter_overrides=over,
                                  cli_args=['--ros-args', '--params-file', str(CONFIG / 'vehicle_sim.yaml')]))


def mapper_node(ros, **params):
    from uv_planning.mapper_node import MapperNode
    over = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(MapperNode(context=ros.context, parameter_overrides=over,
                              cli_args=['--ros-args', '--params-file', str(CONFIG / 'mapper.yaml')]))


def sensor_pose(x, y, yaw, mount_xyz, mount_yaw):
    """Vehicle pose ∘ a level mount, by hand."""
    c, s = math.cos(yaw), math.sin(yaw)
    return x + c * mount_xyz[0] - s * mount_xyz[1], y + s * mount_xyz[0] + c * mount_xyz[1], yaw + mount_yaw


def ray_circle(ox, oy, angles, cx, cy, r):
    """Distance along each ray to a circle (outside it), +inf for a miss."""
    dx, dy = np.cos(angles), np.sin(angles)
    fx, fy = ox - cx, oy - cy
    b = fx * dx + fy * dy
    disc = b * b - (fx * fx + fy * fy - r * r)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0.0) & (t >= 0.0), t, np.inf)


def tf_static_qos():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stamp_ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


# ---- vehicle_sim: the radar where its mount is --------------------------------------------------

def test_scan_in_radar_link_sees_the_pillar_from_the_mount(ros, tmp_path):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    from uv_common.frames import yaw_from_quaternion
    from uv_common.ros import SENSOR
    sim_node(ros, tmp_path, radar_mount_xyz=RADAR_XYZ, radar_mount_rpy=RADAR_RPY)
    probe = ros.node('probe')
    odoms, scans = {}, []
    probe.create_subscription(Odometry, '/odom', lambda m: odoms.__setitem__(stamp_ns(m.header.stamp), m), 100)
    probe.create_subscription(LaserScan, '/scan', scans.append, SENSOR)
    assert ros.spin_until(lambda: any(stamp_ns(s.header.stamp) in odoms for s in scans), 20.0)
    scan = next(s for s in scans if stamp_ns(s.header.stamp) in odoms)
    od = odoms[stamp_ns(scan.header.stamp)]
    assert scan.header.frame_id == 'radar_link'
    p, q = od.pose.pose.position, od.pose.pose.orientation
    x, y, yaw = sensor_pose(p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w), RADAR_XYZ, RADAR_RPY[2])
    a = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
    expected = ray_circle(x, y, a + yaw, *PILLAR)
    expected = np.where(expected > scan.range_max, np.inf, expected)
    got = np.array(scan.ranges)
    assert np.isfinite(expected).sum() > 20                         # the pillar fills a good part of the fan
    np.testing.assert_array_equal(np.isinf(got), np.isinf(expected))
    hit = np.isfinite(expected)
    np.testing.assert_allclose(got[hit], expected[hit], atol=1e-5)   # float32 ranges
    # The same sweep cast from the vehicle's centre would not do: the mount shows.
    centre = ray_circle(p.x, p.y, a + yaw_from_quaternion(q.x, q.y, q.z, q.w), *PILLAR)
    assert not np.array_equal(np.isinf(centre), np.isinf(expected))


def test_tilted_and_upside_down_fans_in_a_2d_scene():
    from uv_common.frames import rotation_matrix_from_rpy
    from uv_sim.radar import Radar, RadarConfig
    from uv_sim.scene import Geometry
    g = Geometry(circles=np.array([list(PILLAR)]))
    radar = Radar(RadarConfig(beams=720, range_max_m=100.0))
    ox, oy = 2.0, 3.0
    a = radar.body_angles_rad
    # Upside down (roll 180°): beam angle a looks at −a.
    r = radar.scan_rotated(g, np.array([ox, oy]), rotation_matrix_from_rpy(math.pi, 0.0, 0.0))
    np.testing.assert_allclose(r, ray_circle(ox, oy, -a, *PILLAR), atol=1e-9)
    # Pitched 10° down: a beam at angle a dips by asin(sin 10° cos a); walls are vertical, so the range is
    # the horizontal distance over the cosine of that dip.
    e = math.radians(10.0)
    r = radar.scan_rotated(g, np.array([ox, oy]), rotation_matrix_from_rpy(0.0, e, 0.0))
    dx, dy, dz = np.cos(e) * np.cos(a), np.sin(a), -np.sin(e) * np.cos(a)
    horiz = ray_circle(ox, oy, np.arctan2(dy, dx), *PILLAR)
    np.testing.assert_allclose(r, horiz / np.sqrt(1.0 - dz ** 2), atol=1e-9)


def test_sonar_is_cast_from_its_mount():
    from uv_common.frames import Mount
    from uv_sim.solids import Solids
    from uv_sim.sonar import Sonar, SonarConfig
    # A box whose south face is at y = 6.5 m; the vehicle at the origin faces east, 5 m deep; the sonar is
    # 1 m ahead, 0.5 m to the left (north), turned to face north: the face is 6 m along its boresight.
    s = Solids(boxes=np.array([[1.0, 8.5, 5.0, 3.0, 2.0, 2.0, 0.0]]))
    son = Sonar(SonarConfig(h_beams=9, v_beams=5, h_fov_rad=math.radians(30), v_fov_rad=math.radians(20)))
    m = Mount('base_link', 'sonar_link', 1.0, 0.5, 0.0, 0.0, 0.0, math.pi / 2)
    pts = son.points(s, np.array([0.0, 0.0, -5.0]), np.zeros(3), (m.translation(), m.rotation_matrix()))
    assert len(pts) == 45
    np.testing.assert_allclose(pts[:, 0], 6.0, atol=1e-9)
    # Without the mount the sonar looks east from the origin and sees nothing.
    assert len(son.points(s, np.array([0.0, 0.0, -5.0]), np.zeros(3))) == 0


# ---- vehicle_sim: /tf and /tf_static -------------------------------------------------------------

def test_tf_carries_map_to_base_link_stamped_like_odom(ros, tmp_path):
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage
    node = sim_node(ros, tmp_path)
    probe = ros.node('probe')
    odoms, tfs = [], []
    probe.create_subscription(Odometry, '/odom', odoms.append, 100)
    probe.create_subscription(TFMessage, '/tf', tfs.append,
                              QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    assert ros.spin_until(lambda: len(odoms) >= 20 and len(tfs) >= 20, 20.0)
    by_stamp = {}
    for m in tfs:
        assert len(m.transforms) == 1
        by_stamp[stamp_ns(m.transforms[0].header.stamp)] = m.transforms[0]
    matched = [o for o in odoms if stamp_ns(o.header.stamp) in by_stamp]
    assert len(matched) >= 15                                     # one transform per /odom, same stamps
    for o in matched:
        t = by_stamp[stamp_ns(o.header.stamp)]
        assert (t.header.frame_id, t.child_frame_id) == ('map', 'base_link')
        p, q = o.pose.pose.position, o.pose.pose.orientation
        tr, r = t.transform.translation, t.transform.rotation
        assert (tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w) == (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    info = node.get_publishers_info_by_topic('/tf')[0].qos_profile
    assert (info.reliability, info.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    assert node.tf_pub.qos_profile.depth == 100                  # (depth is not in the endpoint info)


def test_tf_static_reaches_a_late_subscriber_with_both_mounts(ros, tmp_path):
    from rclpy.qos import DurabilityPolicy
    from tf2_msgs.msg import TFMessage
    node = sim_node(ros, tmp_path, radar_mount_xyz=RADAR_XYZ, radar_mount_rpy=RADAR_RPY,
                    sonar_mount_xyz=SONAR_XYZ, sonar_mount_rpy=SONAR_RPY)
    assert ros.spin_until(lambda: node.sim_time_s > 0.5, 20.0)    # the static transforms went out long ago
    probe = ros.node('late')
    got = []
    probe.create_subscription(TFMessage, '/tf_static', got.append, tf_static_qos())
    assert ros.spin_until(lambda: bool(got), 10.0)
    ts = {t.child_frame_id: t for m in got for t in m.transforms}
    assert set(ts) == {'radar_link', 'sonar_link'}
    assert {t.header.frame_id for t in ts.values()} == {'base_link'}
    h = math.radians(30.0) / 2                                    # yaw 30°: (0, 0, sin 15°, cos 15°)
    for child, xyz, quat in (('radar_link', RADAR_XYZ, (0.0, 0.0, math.sin(h), math.cos(h))),
                             ('sonar_link', SONAR_XYZ, (0.0, math.sin(0.2), 0.0, math.cos(0.2)))):
        tr, r = ts[child].transform.translation, ts[child].transform.rotation
        assert (tr.x, tr.y, tr.z) == pytest.approx(xyz, abs=1e-12)
        assert (r.x, r.y, r.z, r.w) == pytest.approx(quat, abs=1e-12)
    info = node.get_publishers_info_by_topic('/tf_static')[0].qos_profile
    assert info.durability == DurabilityPolicy.TRANSIENT_LOCAL and node.tf_static_pub.qos_profile.depth == 1


def test_mount_parameters_are_checked(ros, tmp_path):
    from uv_common.ros import ParameterError
    from uv_sim.vehicle_sim_node import VehicleSimNode
    with pytest.raises(ParameterError, match='radar_mount_xyz.*3 finite numbers'):
        VehicleSimNode(context=ros.context, parameter_overrides=[
            Parameter('scene_file', value=scene_file(tmp_path)), Parameter('radar_mount_xyz', value=[0.5, 0.0])])
    node = sim_node(ros, tmp_path, sonar_mount_xyz=[1, 0, 0])     # integers are taken as floats
    assert node.sonar_mount.x == 1.0
    assert not node.set_parameters([Parameter('radar_mount_rpy', value=[0.0, 0.0, 1.0])])[0].successful


# ---- the mapper: returns placed through the mount -----------------------------------------------

def pillar_cells(mapper):
    """(N, 2) world centres [m] of the occupied cells."""
    rows, cols = np.nonzero(mapper.mapping.map.occupied)
    grid = mapper.mapping.map.grid
    res, x0, y0 = grid.resolution, grid.bounds[0], grid.bounds[1]
    return np.stack([x0 + (cols + 0.5) * res, y0 + (rows + 0.5) * res], axis=1)


def feed(mapper, frame, mount_xyz=(0.0, 0.0, 0.0), mount_yaw=0.0, mirrored=False, n=10):
    """Scans of the pillar cast (by the radar model) from where the mount puts the radar, in ``frame``,
    with odometry of the still vehicle at the same stamps.
    """
    import test_nodes as tn

    from uv_sim.radar import Radar, RadarConfig, cast_rays
    from uv_sim.scene import Geometry
    g = Geometry(circles=np.array([list(PILLAR)]))
    radar = Radar(RadarConfig(beams=1440, range_max_m=10.0))
    x, y, yaw = sensor_pose(*START, mount_xyz, mount_yaw)
    a = radar.body_angles_rad
    ranges = radar.measure(cast_rays(g, np.array([x, y]), yaw - a if mirrored else yaw + a))
    for k in range(1, n + 1):
        stamp = (k, 0)
        mapper.on_odom(tn.make_odom(START[0], START[1], START[2], stamp=stamp))
        scan = tn.make_scan(ranges, frame=frame, stamp=stamp)
        scan.angle_min, scan.angle_increment = float(radar.angle_min_rad), float(radar.angle_increment_rad)
        mapper.on_scan(scan)


def on_pillar(cells, tol_m=0.1):
    """Fraction of cell centres within ``tol_m`` of the pillar's surface."""
    d = np.hypot(cells[:, 0] - PILLAR[0], cells[:, 1] - PILLAR[1]) - PILLAR[2]
    return float(np.mean(np.abs(d) <= tol_m))


def publish_tf_static(ros, transforms):
    from tf2_msgs.msg import TFMessage

    from uv_sim.vehicle_sim_node import transform_stamped
    node = ros.node('static_pub')
    node.create_publisher(TFMessage, '/tf_static', tf_static_qos()).publish(TFMessage(transforms=[
        transform_stamped('base_link', child, node.get_clock().now().to_msg(), xyz, quat)
        for child, xyz, quat in transforms]))


def test_mapper_places_the_pillar_through_the_tf_static_mount(ros):
    from uv_common.frames import quaternion_from_rpy
    reference = mapper_node(ros)
    feed(reference, 'base_link')                                   # identity mount, scans from the centre
    ref = pillar_cells(reference)
    assert reference.mapping.integrated == 10 and len(ref) > 20 and on_pillar(ref) == 1.0

    publish_tf_static(ros, [('radar_link', RADAR_XYZ, quaternion_from_rpy(*RADAR_RPY)),
                            ('flipped_link', RADAR_XYZ, quaternion_from_rpy(math.pi, 0.0, RADAR_RPY[2]))])
    mounted = mapper_node(ros)                                     # joins after /tf_static went out
    assert ros.spin_until(lambda: mounted.mapping.mounts.from_tf('flipped_link') is not None, 10.0)
    feed(mounted, 'radar_link', RADAR_XYZ, RADAR_RPY[2])
    got = pillar_cells(mounted)
    assert mounted.mapping.integrated == 10 and mounted.mapping.dropped == 0
    assert on_pillar(got) == 1.0                                   # every occupied cell is on the pillar
    # The same obstacle in the same cells as the identity mapper's, up to the part of the pillar each
    # position sees: the near sides agree.
    assert np.linalg.norm(got.mean(axis=0) - ref.mean(axis=0)) < 0.15
    near = [np.abs(np.argwhere(reference.mapping.map.occupied) - c).max(axis=1).min() <= 1
            for c in np.argwhere(mounted.mapping.map.occupied)]
    assert np.mean(near) >= 0.9                                    # within a cell of the identity mapper's

    flipped = mapper_node(ros)                                     # an upside-down radar: beams run clockwise
    assert ros.spin_until(lambda: flipped.mapping.mounts.from_tf('flipped_link') is not None, 10.0)
    feed(flipped, 'flipped_link', RADAR_XYZ, RADAR_RPY[2], mirrored=True)
    assert flipped.mapping.integrated == 10 and on_pillar(pillar_cells(flipped)) == 1.0

    # Control: the same scans read as if the radar sat at the centre put the pillar elsewhere.
    wrong = mapper_node(ros)
    feed(wrong, 'base_link', RADAR_XYZ, RADAR_RPY[2])
    assert on_pillar(pillar_cells(wrong)) < 0.5


def test_mapper_takes_the_mount_from_parameters_without_tf(ros):
    mounted = mapper_node(ros, radar_mount_xyz=RADAR_XYZ, radar_mount_rpy=RADAR_RPY)
    feed(mounted, 'radar_link', RADAR_XYZ, RADAR_RPY[2])
    got = pillar_cells(mounted)
    assert mounted.mapping.integrated == 10 and len(got) > 20 and on_pillar(got) == 1.0
    other = mapper_node(ros, radar_frame='laser', radar_mount_xyz=RADAR_XYZ, radar_mount_rpy=RADAR_RPY)
    feed(other, 'laser', RADAR_XYZ, RADAR_RPY[2])
    assert other.mapping.integrated == 10 and on_pillar(pillar_cells(other)) == 1.0


def rosout_probe(ros):
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    logs: list[str] = []
    ros.node('rosout_probe').create_subscription(
        Log, '/rosout', lambda m: logs.append(m.msg),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    return logs


def test_scan_in_an_unknown_frame_is_dropped_with_a_warning_naming_it(ros):
    logs = rosout_probe(ros)
    mapper = mapper_node(ros)
    feed(mapper, 'mystery_link', n=3)
    assert mapper.mapping.integrated == 0 and mapper.mapping.dropped == 3 and not mapper.mapping.map.occupied.any()
    assert ros.spin_until(lambda: any('mystery_link' in m and 'dropping /scan' in m for m in logs), 10.0)
    feed(mapper, 'base_link', n=3)                                 # base_link: always the identity
    assert mapper.mapping.integrated == 3


def test_tilted_radar_mount_is_refused_with_a_warning(ros):
    from uv_common.frames import quaternion_from_rpy
    logs = rosout_probe(ros)
    publish_tf_static(ros, [('radar_link', RADAR_XYZ, quaternion_from_rpy(0.3, 0.0, 0.0))])
    mapper = mapper_node(ros)
    assert ros.spin_until(lambda: mapper.mapping.mounts.from_tf('radar_link') is not None, 10.0)
    feed(mapper, 'radar_link', n=2)
    assert mapper.mapping.integrated == 0 and mapper.mapping.dropped == 2
    assert ros.spin_until(lambda: any('radar_link' in m and 'not a horizontal scan' in m for m in logs), 10.0)


def test_mount_table_follows_chains_and_falls_back_to_parameters():
    from uv_common.frames import Mount, MountTable
    table = MountTable('base_link', [Mount('base_link', 'radar_link', 9.0)])
    assert table.lookup('base_link').is_identity()
    assert table.lookup('radar_link').x == 9.0                       # parameters while TF has nothing
    assert table.lookup('nowhere') is None
    # base_link → mast (1 m up, turned 90° left) → radar_link (0.5 m along the mast's x): 0.5 m to the left.
    table.add(Mount('base_link', 'mast', 0.0, 0.0, 1.0, 0.0, 0.0, math.pi / 2))
    table.add(Mount('mast', 'radar_link', 0.5))
    m = table.lookup('radar_link')
    assert (m.parent_frame, m.child_frame) == ('base_link', 'radar_link')
    assert (m.x, m.y, m.z, m.yaw) == pytest.approx((0.0, 0.5, 1.0, math.pi / 2), abs=1e-12)
    table.add(Mount('loop_b', 'loop_a'))
    table.add(Mount('loop_a', 'loop_b'))
    assert table.lookup('loop_a') is None                            # a cycle reaches no base
