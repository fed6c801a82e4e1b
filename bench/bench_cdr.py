"""uv_common.cdr against rclpy's and rosbags' (de)serialisation, on the package's hot messages.

    python bench/bench_cdr.py            # prints a markdown table (make bench appends it to README)

Each row does the same job three ways, from the same values to the same bytes (write) or from the
same bytes to the same values (read): uv_common.cdr (``odometry_bytes``/``read_odometry``...),
rclpy (build the message object, ``serialize_message``; ``deserialize_message``, then take the
fields out), rosbags (build its message object, ``Typestore.serialize_cdr``; ``deserialize_cdr``,
then the fields).  Times are the best of 5 repeats of a loop sized to about 0.1 s, per call [µs].
Every row first checks that the three give the same message.  No reader of Float64MultiArray in
uv_common.cdr (no node reads one raw): its read row compares rclpy with rosbags only.
"""

from __future__ import annotations

import array
import math
import sys
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402

from uv_common import cdr  # noqa: E402

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
POSE = (1.5, -2.25, -2.0, 0.0, 0.0, 0.38268343236508984, 0.9238795325112867)
TWIST = (0.5, 0.0, 0.0, 0.0, 0.0, 0.1)
STAMP = (1234, 567_000_000)


def per_call_us(fn: Callable[[], object]) -> float:
    """Best of 5 repeats, per call [µs]."""
    n, t = 1, 0.0
    while t < 0.02:
        n *= 2
        t = timeit.timeit(fn, number=n)
    n = max(1, int(n * 0.1 / t))
    return min(timeit.repeat(fn, number=n, repeat=5)) / n * 1e6


# ------------------------------------------------------------------ Odometry

def odom_rclpy() -> Odometry:
    m = Odometry()
    m.header.stamp = Time(sec=STAMP[0], nanosec=STAMP[1])
    m.header.frame_id, m.child_frame_id = 'map', 'base_link'
    p, q, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = POSE
    tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z = TWIST
    return m


def odom_rosbags():
    g = T
    hdr = g['std_msgs/msg/Header'](stamp=g['builtin_interfaces/msg/Time'](sec=STAMP[0], nanosec=STAMP[1]),
                                   frame_id='map')
    pose = g['geometry_msgs/msg/Pose'](position=g['geometry_msgs/msg/Point'](x=POSE[0], y=POSE[1], z=POSE[2]),
                                       orientation=g['geometry_msgs/msg/Quaternion'](x=POSE[3], y=POSE[4],
                                                                                     z=POSE[5], w=POSE[6]))
    twist = g['geometry_msgs/msg/Twist'](linear=g['geometry_msgs/msg/Vector3'](x=TWIST[0], y=TWIST[1], z=TWIST[2]),
                                         angular=g['geometry_msgs/msg/Vector3'](x=TWIST[3], y=TWIST[4], z=TWIST[5]))
    return g['nav_msgs/msg/Odometry'](
        header=hdr, child_frame_id='base_link',
        pose=g['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
        twist=g['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=np.zeros(36)))


def odom_fields_rclpy(m: Odometry) -> tuple:
    p, q, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
    return (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, m.child_frame_id,
            (p.x, p.y, p.z, q.x, q.y, q.z, q.w),
            (tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z))


def odometry_rows() -> list[tuple]:
    data = cdr.odometry_bytes(*STAMP, 'map', 'base_link', POSE, TWIST)
    assert deserialize_message(data, Odometry) == odom_rclpy()
    assert tuple(cdr.read_odometry(data)) == odom_fields_rclpy(odom_rclpy())
    assert odom_fields_rclpy(STORE.deserialize_cdr(data, 'nav_msgs/msg/Odometry')) == odom_fields_rclpy(odom_rclpy())
    return [('Odometry', 'write',
             lambda: cdr.odometry_bytes(*STAMP, 'map', 'base_link', POSE, TWIST),
             lambda: serialize_message(odom_rclpy()),
             lambda: STORE.serialize_cdr(odom_rosbags(), 'nav_msgs/msg/Odometry')),
            ('Odometry', 'read',
             lambda: cdr.read_odometry(data),
             lambda: odom_fields_rclpy(deserialize_message(data, Odometry)),
             lambda: odom_fields_rclpy(STORE.deserialize_cdr(data, 'nav_msgs/msg/Odometry')))]


# ------------------------------------------------------------------ OccupancyGrid 250²

CELLS = np.random.default_rng(0).integers(-1, 101, (250, 250)).astype(np.int8)


def grid_rclpy() -> OccupancyGrid:
    m = OccupancyGrid()
    m.header.stamp = Time(sec=STAMP[0], nanosec=STAMP[1])
    m.header.frame_id = 'map'
    m.info.map_load_time = m.header.stamp
    m.info.resolution, m.info.width, m.info.height = float(np.float32(0.1)), 250, 250   # float32 on the wire
    m.info.origin.position.x, m.info.origin.position.y = -12.5, -12.5
    m.info.origin.orientation.w = 1.0
    m.data = array.array('b', CELLS.tobytes())
    return m


def grid_rosbags():
    g = T
    stamp = g['builtin_interfaces/msg/Time'](sec=STAMP[0], nanosec=STAMP[1])
    pose = g['geometry_msgs/msg/Pose'](position=g['geometry_msgs/msg/Point'](x=-12.5, y=-12.5, z=0.0),
                                       orientation=g['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
    info = g['nav_msgs/msg/MapMetaData'](map_load_time=stamp, resolution=0.1, width=250, height=250, origin=pose)
    return g['nav_msgs/msg/OccupancyGrid'](header=g['std_msgs/msg/Header'](stamp=stamp, frame_id='map'),
                                           info=info, data=CELLS.ravel())


def grid_rows() -> list[tuple]:
    data = cdr.occupancy_grid_bytes(CELLS, 0.1, -12.5, -12.5, 'map', *STAMP)
    assert deserialize_message(data, OccupancyGrid) == grid_rclpy()
    np.testing.assert_array_equal(cdr.read_occupancy_grid(data).data, CELLS.ravel())
    np.testing.assert_array_equal(STORE.deserialize_cdr(data, 'nav_msgs/msg/OccupancyGrid').data, CELLS.ravel())
    return [('OccupancyGrid 250²', 'write',
             lambda: cdr.occupancy_grid_bytes(CELLS, 0.1, -12.5, -12.5, 'map', *STAMP),
             lambda: serialize_message(grid_rclpy()),
             lambda: STORE.serialize_cdr(grid_rosbags(), 'nav_msgs/msg/OccupancyGrid')),
            ('OccupancyGrid 250²', 'read',
             lambda: cdr.read_occupancy_grid(data).data.reshape(250, 250),
             lambda: np.frombuffer(deserialize_message(data, OccupancyGrid).data, np.int8).reshape(250, 250),
             lambda: STORE.deserialize_cdr(data, 'nav_msgs/msg/OccupancyGrid').data.reshape(250, 250))]


# ------------------------------------------------------------------ Path of 40 poses

PTS = np.column_stack([np.linspace(0.0, 20.0, 40), np.sin(np.linspace(0.0, 3.0, 40)), np.full(40, -2.0)])


def _yaws() -> list[float]:
    n, xs, ys = len(PTS), PTS[:, 0].tolist(), PTS[:, 1].tolist()
    out = []
    for i in range(n):
        j = min(i + 1, n - 1)
        k = j - 1 if j == i else i
        out.append(math.atan2(ys[j] - ys[k], xs[j] - xs[k]))
    return out


YAWS = _yaws()


def path_rclpy() -> PathMsg:
    m = PathMsg()
    m.header.stamp = Time(sec=STAMP[0], nanosec=STAMP[1])
    m.header.frame_id = 'map'
    poses = []
    for (x, y, z), yaw in zip(PTS.tolist(), YAWS):
        ps = PoseStamped()
        ps.header = m.header
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = x, y, z
        ps.pose.orientation.z, ps.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        poses.append(ps)
    m.poses = poses
    return m


def path_rosbags():
    g = T
    hdr = g['std_msgs/msg/Header'](stamp=g['builtin_interfaces/msg/Time'](sec=STAMP[0], nanosec=STAMP[1]),
                                   frame_id='map')
    poses = [g['geometry_msgs/msg/PoseStamped'](header=hdr, pose=g['geometry_msgs/msg/Pose'](
        position=g['geometry_msgs/msg/Point'](x=x, y=y, z=z),
        orientation=g['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))))
        for (x, y, z), yaw in zip(PTS.tolist(), YAWS)]
    return g['nav_msgs/msg/Path'](header=hdr, poses=poses)


def path_points(m) -> np.ndarray:
    return np.array([(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in m.poses])


def path_rows() -> list[tuple]:
    data = cdr.path_bytes(PTS, 'map', *STAMP)
    assert deserialize_message(data, PathMsg) == path_rclpy()
    np.testing.assert_array_equal(cdr.read_path(data).positions, PTS)
    np.testing.assert_array_equal(path_points(STORE.deserialize_cdr(data, 'nav_msgs/msg/Path')), PTS)
    return [('Path, 40 poses', 'write',
             lambda: cdr.path_bytes(PTS, 'map', *STAMP),
             lambda: serialize_message(path_rclpy()),
             lambda: STORE.serialize_cdr(path_rosbags(), 'nav_msgs/msg/Path')),
            ('Path, 40 poses', 'read',
             lambda: cdr.read_path(data).positions,
             lambda: path_points(deserialize_message(data, PathMsg)),
             lambda: path_points(STORE.deserialize_cdr(data, 'nav_msgs/msg/Path')))]


# ------------------------------------------------------------------ Float64MultiArray (3 thruster rpm)

RPM = [1200.0, -300.5, 1180.25]


def rpm_rclpy() -> Float64MultiArray:
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label='left,vertical,right', size=3, stride=3)]
    m.data = RPM
    return m


def rpm_rosbags():
    g = T
    dim = g['std_msgs/msg/MultiArrayDimension'](label='left,vertical,right', size=3, stride=3)
    return g['std_msgs/msg/Float64MultiArray'](layout=g['std_msgs/msg/MultiArrayLayout'](dim=[dim], data_offset=0),
                                               data=np.array(RPM))


def rpm_rows() -> list[tuple]:
    data = cdr.float64_multi_array_bytes(RPM, 'left,vertical,right')
    assert deserialize_message(data, Float64MultiArray) == rpm_rclpy()
    return [('Float64MultiArray, 3', 'write',
             lambda: cdr.float64_multi_array_bytes(RPM, 'left,vertical,right'),
             lambda: serialize_message(rpm_rclpy()),
             lambda: STORE.serialize_cdr(rpm_rosbags(), 'std_msgs/msg/Float64MultiArray')),
            ('Float64MultiArray, 3', 'read', None,
             lambda: list(deserialize_message(data, Float64MultiArray).data),
             lambda: STORE.deserialize_cdr(data, 'std_msgs/msg/Float64MultiArray').data.tolist())]


def main() -> None:
    """Measure every row and print the table."""
    rows = odometry_rows() + grid_rows() + path_rows() + rpm_rows()
    print('| message | op | uv_common.cdr [µs] | rclpy [µs] | rosbags [µs] | rclpy / cdr | rosbags / cdr |')
    print('| --- | --- | --- | --- | --- | --- | --- |')
    for name, op, ours, rcl, rb in rows:
        t_rcl, t_rb = per_call_us(rcl), per_call_us(rb)
        if ours is None:
            print(f'| {name} | {op} | — | {t_rcl:.1f} | {t_rb:.1f} | — | — |')
            continue
        t = per_call_us(ours)
        print(f'| {name} | {op} | {t:.1f} | {t_rcl:.1f} | {t_rb:.1f} | {t_rcl / t:.1f}× | {t_rb / t:.1f}× |')


if __name__ == '__main__':
    main()
