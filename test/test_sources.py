"""A second clock owner or odometry source on the domain is noticed (issue 24): one ERROR line
and an ERROR ``/diagnostics`` status naming the publishers, until it is gone."""

from __future__ import annotations

from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from uv_common import ros as rc


def test_second_clock_publisher_is_an_error_until_it_is_gone(ros, log) -> None:
    node = ros.add(rc.GuardedNode('watched', context=ros.context))
    a, b = ros.node('sim_a'), ros.node('sim_b')
    pub_a = a.create_publisher(Clock, '/clock', 10)
    pub_b = b.create_publisher(Clock, '/clock', 10)
    assert ros.spin_until(lambda: node.source_fault is not None, 10.0)
    assert '2 publishers of /clock' in node.source_fault and '/sim_a' in node.source_fault
    assert log.count('2 publishers of /clock') == 1
    st = rc.status(node, rc.OK, 'running')
    assert st.level == rc.ERROR and st.message.startswith('2 publishers of /clock')
    b.destroy_publisher(pub_b)
    assert ros.spin_until(lambda: node.source_fault is None, 10.0)
    assert rc.status(node, rc.OK, 'running').level == rc.OK
    del pub_a


def test_one_odometry_source_is_fine_two_are_not(ros) -> None:
    node = ros.add(rc.GuardedNode('watched', context=ros.context))
    a = ros.node('sim_a')
    a.create_publisher(Odometry, '/odom', 10)
    assert ros.spin_until(lambda: node.count_publishers('/odom') == 1, 10.0)
    node.check_single_sources()
    assert node.source_fault is None
    ros.node('sim_b').create_publisher(Odometry, '/odom', 10)
    assert ros.spin_until(lambda: node.source_fault is not None and '/odom' in node.source_fault, 10.0)
