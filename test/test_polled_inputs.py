"""Issue 17's reading of inputs: polled subscriptions (taken when the node computes, messages
stamped after the node's sim time held back), the simulator on the node's own clock (no /clock, the
shape on a vehicle) keeping its sensor rates, and the costmap written and read as bytes.
"""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from conftest import SCENES
from rclpy.parameter import Parameter


def test_vehicle_sim_on_the_node_clock_keeps_its_rates(ros):
    """Without /clock the simulator follows the (wall) node clock; /scan comes at radar_rate_hz
    and /diagnostics at 1 Hz of that clock, not at the odometry rate."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    from uv_common.ros import RELIABLE_10, SENSOR
    from uv_sim.vehicle_sim_node import VehicleSimNode
    ros.add(VehicleSimNode(context=ros.context, parameter_overrides=[
        Parameter('scene_file', value=str(SCENES / 'fig3a.yaml')), Parameter('publish_clock', value=False),
        Parameter('odom_rate_hz', value=50.0), Parameter('radar_rate_hz', value=10.0)]))
    h = ros.node('counter')
    odom, scans, diags = [], [], []
    h.create_subscription(Odometry, '/odom', lambda m: odom.append(m.header.stamp), 1000)
    h.create_subscription(LaserScan, '/scan', lambda m: scans.append(m.header.stamp), SENSOR)
    h.create_subscription(DiagnosticArray, '/diagnostics',
                          lambda m: diags.extend(s for s in m.status if s.name == 'vehicle_sim'), RELIABLE_10)
    assert ros.spin_until(lambda: len(odom) >= 100, 20)          # 2 s of the wall clock
    assert 0.1 * len(odom) <= len(scans) <= 0.3 * len(odom)      # 10 Hz against 50 Hz (± start-up)
    assert len(diags) <= 4
    assert odom[0].sec > 1_000_000                               # stamped on the wall clock


def test_polled_input_holds_back_what_is_stamped_after_the_node_clock(ros):
    """take_all(until_ns) gives, in order, what is stamped up to that time; the rest on a later call."""
    from nav_msgs.msg import Odometry

    from uv_common import cdr
    from uv_common.ros import RELIABLE_10, GuardedNode
    node = ros.add(GuardedNode('polled_reader', context=ros.context))
    polled = node.create_polled_input(Odometry, '/odom_polled_test', RELIABLE_10, raw=True)
    pub = ros.node('polled_writer').create_publisher(Odometry, '/odom_polled_test', RELIABLE_10)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1, 10)
    for k in range(6):
        msg = Odometry()
        msg.header.stamp = Time(sec=10, nanosec=k * 100_000_000)
        pub.publish(msg)
    got: list = []
    assert ros.spin_until(lambda: got.extend(polled.take_all(10_250_000_000)) or len(got) >= 3, 10)
    assert [cdr.header_stamp_ns(m) for m in got] == [10_000_000_000, 10_100_000_000, 10_200_000_000]
    rest = polled.take_all(None)
    assert [cdr.header_stamp_ns(m) for m in rest] == [10_300_000_000, 10_400_000_000, 10_500_000_000]
    assert polled.take_all(None) == []
    assert node.polled_until_ns() is None                         # wall clock: nothing held back
    msg = Odometry()
    msg.header.stamp = Time(sec=500)                              # far ahead (a clock gone back): not held
    pub.publish(msg)
    far: list = []
    assert ros.spin_until(lambda: far.extend(polled.take_all(10_000_000_000)) or far, 10)
    assert cdr.header_stamp_ns(far[0]) == 500_000_000_000


@pytest.mark.parametrize('shape', [(0, 0), (1, 1), (3, 5), (250, 250)])
@pytest.mark.parametrize('frame', ['map', '', 'a_frame'])
def test_grid_bytes_is_grid_to_msg(shape, frame):
    """The costmap written as bytes is rclpy's OccupancyGrid of grid_to_msg, and reads back."""
    from nav_msgs.msg import OccupancyGrid
    from rclpy.serialization import deserialize_message, serialize_message

    from uv_planning.conversions import grid_bytes, grid_to_msg, msg_to_grid, read_grid
    from uv_planning.grid import GridSpec
    rng = np.random.default_rng(shape[0])
    values = rng.integers(-1, 101, shape).astype(np.int8)
    spec = GridSpec(-2.5, 3.25, 0.1, shape[1], shape[0])
    stamp = Time(sec=42, nanosec=123_456_789)
    data = grid_bytes(values, spec, frame, stamp)
    want = serialize_message(grid_to_msg(values, spec, frame, stamp))      # resolution as float32, both
    assert deserialize_message(data, OccupancyGrid) == deserialize_message(want, OccupancyGrid)
    for source in (data, serialize_message(grid_to_msg(values, spec, frame, stamp))):
        got, got_spec = msg_to_grid(source)
        np.testing.assert_array_equal(got, values)
        assert got_spec == msg_to_grid(deserialize_message(want, OccupancyGrid))[1]   # as received over DDS
        assert read_grid(source)[:2] == (frame, pytest.approx(42.123456789, abs=1e-9))


def test_truncated_grid_bytes_are_refused():
    from uv_planning.conversions import grid_bytes, msg_to_grid
    from uv_planning.grid import GridSpec
    data = grid_bytes(np.zeros((10, 10), np.int8), GridSpec(0, 0, 0.1, 10, 10), 'map', Time(sec=1))
    for cut in (len(data) - 1, 60, 10):
        with pytest.raises(ValueError):
            msg_to_grid(data[:cut])
