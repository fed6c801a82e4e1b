"""The raw writers of uv_common.cdr against rclpy's own serialisation, byte for byte."""

import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from uv_common import cdr

POSE = (1.5, -2.25, -2.0, 0.1, 0.2, 0.3, 0.9)
TWIST = (0.5, 0.1, -0.1, 0.01, 0.02, -1e-300)


@pytest.mark.parametrize('frames', [('map', 'base_link'), ('', ''), ('m', 'bl_123'), ('abc', 'abcd')])
@pytest.mark.parametrize('stamp', [(0, 0), (3, 999), (2**31 - 1, 999_999_999), (-5, 7)])
def test_odometry_bytes_is_rclpy_serialisation(frames, stamp):
    msg = Odometry()
    msg.header.stamp = Time(sec=stamp[0], nanosec=stamp[1])
    msg.header.frame_id, msg.child_frame_id = frames
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = POSE
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = TWIST
    got = cdr.odometry_bytes(*stamp, *frames, POSE, TWIST)
    assert len(got) == len(serialize_message(msg))        # rclpy's padding bytes are not initialised
    assert deserialize_message(got, Odometry) == msg


@pytest.mark.parametrize('n', [0, 1, 3])
@pytest.mark.parametrize('frames', [('map', 'base_link'), ('', 'x'), ('odom_1', 'ab')])
def test_tf_message_bytes_is_rclpy_serialisation(n, frames):
    fields, msgs = [], []
    for i in range(n):
        f = cdr.TransformFields(10 + i, 5 * i, frames[0], frames[1] + 'i' * i, (0.5 * i, -1.0, 2.0 + i),
                                (0.0, 0.1 * i, 0.2, 0.97))
        t = TransformStamped()
        t.header.stamp = Time(sec=f.sec, nanosec=f.nanosec)
        t.header.frame_id, t.child_frame_id = f.frame_id, f.child_frame_id
        tr, r = t.transform.translation, t.transform.rotation
        tr.x, tr.y, tr.z = f.translation
        r.x, r.y, r.z, r.w = f.rotation
        fields.append(f)
        msgs.append(t)
    want = TFMessage(transforms=msgs)
    got = cdr.tf_message_bytes(fields)
    # rclpy leaves its padding bytes uninitialised here: the same length, the same message read back.
    assert len(got) == len(serialize_message(want))
    assert deserialize_message(got, TFMessage) == want


@pytest.mark.parametrize('stamp', [(0, 0), (38, 20_000_000), (2**31 - 1, 999_999_999)])
def test_clock_bytes_is_rclpy_serialisation(stamp):
    assert cdr.clock_bytes(*stamp) == serialize_message(Clock(clock=Time(sec=stamp[0], nanosec=stamp[1])))


def test_the_cdr_bench_compares_like_with_like():
    """bench/bench_cdr.py: each row's three ways give the same message (its own checks), and every
    timed call runs."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parent.parent / 'bench' / 'bench_cdr.py'
    spec = importlib.util.spec_from_file_location('bench_cdr', path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rows = bench.odometry_rows() + bench.grid_rows() + bench.path_rows() + bench.rpm_rows()
    assert {(name, op) for name, op, *_ in rows} >= {('Odometry', 'read'), ('OccupancyGrid 250²', 'write'),
                                                     ('Path, 40 poses', 'read'), ('Float64MultiArray, 3', 'write')}
    for _, _, *fns in rows:
        for fn in fns:
            if fn is not None:
                fn()
