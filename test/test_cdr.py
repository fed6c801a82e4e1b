"""uv_common.cdr against rclpy's own (de)serialisation as the oracle."""

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import deserialize_message, serialize_message

from uv_common import cdr
from uv_common.messages import msg_to_path, path_to_msg


@pytest.mark.parametrize('n', [0, 1, 2, 31, 200])
@pytest.mark.parametrize('frame', ['map', '', 'a_longer_frame'])
def test_path_bytes_is_path_to_msg(n, frame):
    rng = np.random.default_rng(n)
    pts = rng.uniform(-50, 50, (n, 3))
    want = path_to_msg(pts, frame, Time(sec=12, nanosec=345))
    assert deserialize_message(cdr.path_bytes(pts, frame, 12, 345), Path) == want


@pytest.mark.parametrize('n', [0, 1, 5, 31])
@pytest.mark.parametrize('frame', ['map', '', 'odom_12345'])
def test_read_path_is_msg_to_path(n, frame):
    pts = np.random.default_rng(n).uniform(-50, 50, (n, 3))
    msg = path_to_msg(pts, frame, Time(sec=7, nanosec=8))
    got = cdr.read_path(serialize_message(msg))
    assert (got.sec, got.nanosec, got.frame_id) == (7, 8, frame)
    np.testing.assert_array_equal(got.positions, msg_to_path(msg))
    np.testing.assert_array_equal(got.orientations, np.array(
        [[p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z, p.pose.orientation.w]
         for p in msg.poses]).reshape(-1, 4))


@pytest.mark.parametrize('frames', [('map', 'base_link'), ('', ''), ('m', 'bl_123')])
def test_read_odometry(frames):
    msg = Odometry()
    msg.header.stamp = Time(sec=3, nanosec=999)
    msg.header.frame_id, msg.child_frame_id = frames
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = 1.5, -2.25, -2.0, 0.1, 0.2, 0.3, 0.9
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = 0.5, 0.1, -0.1, 0.01, 0.02, 0.3
    msg.pose.covariance[:] = 7.0
    msg.twist.covariance[:] = 9.0
    got = cdr.read_odometry(serialize_message(msg))
    assert got == cdr.OdometryFields(3, 999, *frames, (1.5, -2.25, -2.0, 0.1, 0.2, 0.3, 0.9),
                                     (0.5, 0.1, -0.1, 0.01, 0.02, 0.3))


def test_big_endian_refused():
    with pytest.raises(ValueError):
        cdr.read_odometry(b'\x00\x00\x00\x00' + bytes(700))


@pytest.mark.parametrize('values', [[], [1.0], [-756.25, 1e-300, 3.5], [float(i) for i in range(7)]])
@pytest.mark.parametrize('label', ['left,vertical,right', '', 'xyz'])
def test_float64_multi_array_bytes_is_rclpys(values, label):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    msg = Float64MultiArray(data=values)
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(values), stride=len(values))]
    got = cdr.float64_multi_array_bytes(values, label)
    assert deserialize_message(got, Float64MultiArray) == msg
    assert len(got) == len(serialize_message(msg))            # same layout (padding bytes are arbitrary)


@pytest.mark.parametrize('n', [0, 1, 5, 360])
@pytest.mark.parametrize('frame', ['radar_link', '', 'abc'])
def test_laser_scan_bytes_is_rclpys(n, frame):
    from sensor_msgs.msg import LaserScan
    ranges = np.random.default_rng(n).uniform(0.0, 30.0, n).astype(np.float32)
    msg = LaserScan()
    msg.header.stamp = Time(sec=5, nanosec=250)
    msg.header.frame_id = frame
    msg.angle_min, msg.angle_max, msg.angle_increment = -3.14159, 3.125, 0.0174533
    msg.time_increment, msg.scan_time, msg.range_min, msg.range_max = 0.0, 0.1, 0.2, 30.0
    msg.ranges = ranges.tolist()
    got = cdr.laser_scan_bytes(5, 250, frame, -3.14159, 3.125, 0.0174533, 0.0, 0.1, 0.2, 30.0, ranges)
    assert deserialize_message(got, LaserScan) == deserialize_message(serialize_message(msg), LaserScan)
    assert len(got) == len(serialize_message(msg))


@pytest.mark.parametrize('n', [0, 1, 4096])
@pytest.mark.parametrize('names', [('x', 'y', 'z', 'range'), ('x', 'y', 'z')])
def test_point_cloud_bytes_is_rclpys(n, names):
    from sensor_msgs.msg import PointCloud2, PointField
    pts = np.random.default_rng(n).uniform(-20.0, 20.0, (n, len(names))).astype(np.float32)
    msg = PointCloud2()
    msg.header.stamp = Time(sec=9, nanosec=1)
    msg.header.frame_id = 'sonar_link'
    msg.height, msg.width = 1, n
    msg.fields = [PointField(name=f, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, f in enumerate(names)]
    msg.is_bigendian, msg.point_step, msg.row_step, msg.is_dense = False, 4 * len(names), 4 * len(names) * n, True
    msg.data = pts.tobytes()
    got = cdr.point_cloud_bytes(9, 1, 'sonar_link', pts, names)
    assert deserialize_message(got, PointCloud2) == msg
    assert len(got) == len(serialize_message(msg))
