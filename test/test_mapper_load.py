"""Issue 24, the mapper under load and bad clouds: every queue bounded, what it cannot take dropped
and counted, memory flat.

The truth is what was sent: a flood of ``/scan``, ``/sonar/points`` or ``/odom`` published as fast as
possible at a mapper node must come out as integrated + dropped (+ the few still waiting for odometry)
== sent, with the overload losses counted from the publisher's sequence numbers, and the process's
resident memory must grow by much less than keeping the flood would take.  Clouds with non-finite
points (one row a case) are integrated without a Python warning, their bad points counted, or dropped
with the reason.
"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter

from uv_common.frames import Pose
from uv_common.stamp_sync import SequenceCount, StampQueue
from uv_planning.conversions import read_cloud, xyz_cloud

# ---- sequence numbers: how many the history overwrote ------------------------------------------

D = 'delivered'      # a message the executor passed on without its number


@pytest.mark.parametrize('max_first_gap, events, lost', [
    (100, [1, 2, 3], 0),                        # every message seen
    (100, [1, 5], 3),                           # 2, 3, 4 overwritten
    (100, [D, 2, 3], 0),                        # 1 came through the executor
    (100, [D, D, 7], 4),                        # 2 of 1..6 came, 4 lost
    (100, [5], 4),                              # the first four never arrived
    (0, [5], 0),                                # counted from the first number seen
    (3, [5], 0),                                # 4 before it: a publisher that ran before the subscription
    (100, [D, 5000, 5002], 1),                  # joined late: only the later gap
    (100, [3, D, D, 6], 2),                     # 1, 2 lost; 4, 5 came without numbers
    (100, [10, 3, 4], 9),                       # a restarted publisher: no loss at the restart
    (100, [1, None, 3], 0),                     # a middleware without numbers: as delivered
    (100, [D, D, D, 2], 0),                     # more delivered than numbered (a second publisher): never negative
])
def test_sequence_count(max_first_gap, events, lost):
    seq = SequenceCount(max_first_gap=max_first_gap)
    for e in events:
        seq.delivered() if e == D else seq.seen(e)
    assert seq.lost == lost


def test_stamp_queue_is_bounded_in_items_and_bytes_oldest_first():
    q = StampQueue(max_len=4, max_bytes=100, size_of=len)
    assert q.push_all(1.0, b'x' * 40) == [] and q.push_all(2.0, b'y' * 40) == []
    assert [t for t, _ in q.push_all(3.0, b'z' * 40)] == [1.0]              # 120 bytes > 100
    assert q.bytes == 80
    assert [t for t, _ in q.push_all(4.0, b'w' * 500)] == [2.0, 3.0]        # the newest stays, alone
    assert len(q) == 1 and q.bytes == 500
    for k in range(5):
        q.push_all(5.0 + k, b'')
    assert len(q) == 4 and q.bytes == 0                                      # and at most 4 items
    assert [t for t, _, _ in q.pop_ready(7.5)] == [6.0, 7.0] and len(q) == 2
    q.clear()
    assert q.bytes == 0 and len(q) == 0


# ---- clouds with non-finite points --------------------------------------------------------------

INF, NAN = math.inf, math.nan
GOOD = [[3.0, 0.0, 0.0], [0.0, 3.0, 1.0]]


@pytest.mark.parametrize('bad, kept', [
    ([], 2),
    ([[INF, 0.0, 0.0]], 2),
    ([[-INF, 1.0, 0.0], [0.0, INF, 0.0]], 2),
    ([[0.0, 0.0, NAN]], 2),
    ([[NAN, NAN, NAN], [INF, -INF, NAN]], 2),
])
def test_cloud_with_non_finite_points_is_integrated_without_a_warning(bad, kept):
    from test_mapper import mapper

    from uv_planning.mapper import Mapper
    msg = xyz_cloud(np.array(GOOD + bad, float), Time(sec=1), 'base_link')
    with warnings.catch_warnings():
        warnings.simplefilter('error')                       # a RuntimeWarning fails the test
        cloud = read_cloud(msg, 20.0)
        assert len(cloud.points) == kept and cloud.dropped_points == len(bad)
        m: Mapper = mapper('3d')
        m.take_odometry(0.9, Pose(5.0, 5.0, 0.0, -2.0))
        m.take_odometry(1.1, Pose(5.0, 5.0, 0.0, -2.0))
        out = m.take_reading(cloud)
    assert m.integrated == 1 and m.dropped_points == len(bad)
    assert bool(out.trimmed) == bool(bad)
    assert (m.map.log_odds > 0).sum() == 2                    # the two good returns, in their voxels


@pytest.mark.parametrize('points', [[[INF, 0.0, 0.0]], [[NAN, 0.0, 0.0], [0.0, -INF, 0.0]]])
def test_cloud_of_only_non_finite_points_is_dropped_with_the_reason(points):
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        got = read_cloud(xyz_cloud(np.array(points, float), Time(sec=1), 'base_link'), 20.0)
    assert got == f'all {len(points)} points non-finite'


# ---- floods at a node ------------------------------------------------------------------------------

def rss_bytes() -> int:
    """Resident memory of this process [bytes]."""
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * os.sysconf('SC_PAGE_SIZE')


def odom_msg(t_s: float):
    from nav_msgs.msg import Odometry
    o = Odometry()
    o.header.frame_id, o.child_frame_id = 'map', 'base_link'
    o.header.stamp = Time(sec=int(t_s), nanosec=int(round((t_s % 1) * 1e9)))
    o.pose.pose.position.x = o.pose.pose.position.y = 10.0
    o.pose.pose.position.z = -2.0
    o.pose.pose.orientation.w = 1.0
    return o


def set_stamp(msg, t_s: float) -> None:
    msg.header.stamp = Time(sec=int(t_s), nanosec=int(round((t_s % 1) * 1e9)) % 1_000_000_000)


def flood(ros, node, msg, topic: str, qos, count: int, rate_hz: float):
    """Publish ``msg`` ``count`` times as fast as possible (stamps at ``rate_hz`` from 1 s), with
    /odom 1 s ahead every 100 of them; then odometry past the last stamp.  The RSS before [bytes].
    """
    from nav_msgs.msg import Odometry

    from uv_common.ros import RELIABLE_10
    h = ros.node('flooder')
    pub = h.create_publisher(type(msg), topic, qos)
    odom = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    assert ros.spin_until(lambda: pub.get_subscription_count() and odom.get_subscription_count(), 10)
    odom.publish(odom_msg(0.99))
    before = rss_bytes()
    for k in range(count):
        set_stamp(msg, 1.0 + k / rate_hz)
        pub.publish(msg)
        if k % 100 == 0:
            odom.publish(odom_msg(2.0 + k / rate_hz))
        if k % 10 == 0:                                  # the node gets a look every 10 messages
            ros.executor.spin_once(timeout_sec=0)
    odom.publish(odom_msg(2.0 + count / rate_hz))
    return before


def accounted(node) -> int:
    m = node.mapping
    return m.integrated + m.dropped + len(m.pending)


@pytest.mark.parametrize('mode, count, per_message', [
    ('2d', 2000, 3600),             # 2 000 scans of 3 600 beams
    ('3d', 200, 10_000),            # 200 clouds of 10 000 points
])
def test_sensor_flood_is_counted_and_memory_stays_flat(ros, mode, count, per_message):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import LaserScan

    from uv_common.ros import RELIABLE_10, SENSOR
    from uv_common.status import MapperStatus
    from uv_planning.mapper_node import MapperNode
    params = [Parameter('mode', value=mode)]
    if mode == '3d':
        params += [Parameter('resolution_m', value=0.5), Parameter('depth_max_m', value=10.0)]
    node = ros.add(MapperNode(context=ros.context, parameter_overrides=params))
    if mode == '2d':
        msg = LaserScan()
        msg.header.frame_id = 'base_link'
        msg.angle_min, msg.angle_increment = -math.pi, 2 * math.pi / per_message
        msg.angle_max = msg.angle_min + (per_message - 1) * msg.angle_increment
        msg.range_min, msg.range_max = 0.1, 50.0
        msg.ranges = np.full(per_message, 8.0, np.float32).tolist()
        kept_bytes = per_message * 4
    else:
        rng = np.random.default_rng(0)
        pts = rng.normal(size=(per_message, 3))
        pts *= 8.0 / np.linalg.norm(pts, axis=1, keepdims=True)
        msg = xyz_cloud(pts, Time(), 'base_link')
        kept_bytes = per_message * 12
    statuses: list[MapperStatus] = []
    ros.node('watcher').create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda a: statuses.extend(MapperStatus.from_diagnostic(s) for s in a.status if MapperStatus.is_from(s)),
        RELIABLE_10)
    before = flood(ros, node, msg, node.sensor.topic, SENSOR, count, 100.0)
    assert ros.spin_until(lambda: accounted(node) == count, 30), (node.mapping.integrated, node.mapping.dropped)
    grown = rss_bytes() - before
    m = node.mapping
    assert m.dropped_overload > 0 and m.integrated > 0
    assert grown < 0.3 * count * kept_bytes, f'RSS grew {grown / 2**20:.1f} MiB'
    n_key, d_key = node.sensor.status_keys[:2]
    node.publish_diagnostics()
    assert ros.spin_until(lambda: statuses and getattr(statuses[-1], n_key) + getattr(statuses[-1], d_key)
                          + statuses[-1].pending == count, 10)
    st = statuses[-1]
    assert st.dropped_overload == m.dropped_overload and st.message.startswith('mapping; overloaded')


def test_odometry_flood_is_counted_and_memory_stays_flat(ros):
    from nav_msgs.msg import Odometry

    from uv_common.ros import RELIABLE_10
    from uv_planning.mapper_node import MapperNode
    node = ros.add(MapperNode(context=ros.context))
    pub = ros.node('flooder').create_publisher(Odometry, '/odom', RELIABLE_10)
    assert ros.spin_until(lambda: pub.get_subscription_count(), 10)
    pub.publish(odom_msg(0.5))                               # the first number the mapper sees
    assert ros.spin_until(lambda: node.take_odom() or node.odom_taken == 1, 10)
    msg, sent = odom_msg(1.0), 20_000
    before = rss_bytes()
    for k in range(sent):                                    # 20 s of 1 kHz odometry, as fast as possible
        set_stamp(msg, 1.0 + k / 1000.0)
        pub.publish(msg)
        if k % 1000 == 0:
            ros.executor.spin_once(timeout_sec=0)
    assert ros.spin_until(lambda: node.take_odom() or node.odom_taken + node.odom_in.lost == sent + 1, 10), \
        (node.odom_taken, node.odom_in.lost)
    assert node.odom_in.lost > 0
    assert rss_bytes() - before < 0.3 * sent * 700           # a serialised Odometry is about 700 bytes
    assert len(node.mapping.poses) <= 2001                   # 2 s of 1 kHz stamps


def test_replay_of_the_integrated_readings_is_exact_with_overload_losses():
    """The live mapper lost readings to load (counted, never seen); a replay that feeds every
    reading of the bag but those /mapper/integrated does not list (uv_sim.tools.replay) makes the same
    maps, stamp for stamp and cell for cell."""
    from test_mapper import mapper, scan
    rng = np.random.default_rng(3)
    readings = [scan(0.1 * (k + 1), rng.uniform(1.0, 6.0, 40), increment=0.15) for k in range(60)]
    lost = set(rng.choice(60, 25, replace=False).tolist())
    live, replay = mapper(), mapper()

    def run(m, take) -> list:
        maps = []
        for k, r in enumerate(readings):
            m.take_odometry(0.1 * (k + 1), Pose(5.0 + 0.02 * k, 5.0, 0.01 * k))
            out = take(m, k, r)
            maps += [(p.stamp, p.layers.costmap.tobytes()) for p in out.publications]
            integrated.update(out.integrated) if m is live else None
        return maps

    integrated: set = set()
    live_maps = run(live, lambda m, k, r: m.lost(1, 'overload') if k in lost else m.take_reading(r))
    replay_maps = run(replay, lambda m, k, r: m.take_reading(r) if (r.stamp, r.frame_id) in integrated
                      else m.drop('not integrated live'))
    assert live.dropped_overload == len(lost) and live.integrated + live.dropped == len(readings)
    assert replay_maps == live_maps and len(live_maps) > 5


@pytest.mark.parametrize('raw', [False, True])
def test_drain_takes_what_waits_behind_a_callback_with_its_numbers(ros, raw):
    """rclpy_take.drain empties a callback subscription's history (oldest first, numbered 1, 2...
    as published); the executor then has nothing left to deliver."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from uv_common import rclpy_take
    from uv_common.ros import RELIABLE_10
    delivered: list = []
    sub = ros.node('reader').create_subscription(Float64MultiArray, '/drain_test', delivered.append,
                                                 RELIABLE_10, raw=raw)
    pub = ros.node('writer').create_publisher(Float64MultiArray, '/drain_test', RELIABLE_10)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1, 10)
    for v in range(14):                                  # the history keeps the last 10
        pub.publish(Float64MultiArray(data=[float(v)]))
    got: list = []

    def value(m) -> float:
        return (deserialize_message(m, Float64MultiArray) if raw else m).data[0]
    assert ros.spin_until(lambda: got.extend(rclpy_take.drain(sub)) or (got and value(got[-1][0]) == 13.0), 10)
    drained = [(value(m), s) for m, s in got]
    assert all(s == v + 1 for v, s in drained)                  # numbered as published
    assert [v for v, _ in drained] == sorted(v for v, _ in drained) and len(drained) <= 10
    ros.spin_until(lambda: False, 0.2)                           # what the executor still had to deliver
    assert not {value(m) for m in delivered} & {v for v, _ in drained}


def test_mapper_node_takes_a_cloud_with_inf_points_without_a_warning(ros):
    """Through DDS: the cloud is integrated, its inf points counted in MapperStatus.dropped_points,
    and no Python warning is raised (as an error here, the node's guard would count it)."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import PointCloud2

    from uv_common.ros import RELIABLE_10, SENSOR
    from uv_planning.mapper_node import MapperNode
    node = ros.add(MapperNode(context=ros.context, parameter_overrides=[
        Parameter('mode', value='3d'), Parameter('resolution_m', value=0.5), Parameter('depth_max_m', value=10.0)]))
    h = ros.node('cloud_writer')
    pub = h.create_publisher(PointCloud2, '/sonar/points', SENSOR)
    odom = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    assert ros.spin_until(lambda: pub.get_subscription_count() and odom.get_subscription_count(), 10)
    odom.publish(odom_msg(0.9))
    odom.publish(odom_msg(1.1))
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        pub.publish(xyz_cloud(np.array(GOOD + [[INF, 0.0, 0.0], [0.0, -INF, NAN]]), Time(sec=1), 'base_link'))
        assert ros.spin_until(lambda: node.mapping.integrated == 1, 10)
    assert node.mapping.dropped_points == 2 and node.callback_errors == 0 and node.mapping.dropped == 0
