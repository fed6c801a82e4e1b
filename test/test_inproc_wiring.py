"""Issue 27's one-process wiring: the simulator sets the nodes' clocks directly (no /clock taken by
them) and hands its /odom bytes to their polled inputs (no DDS hop); timers on a driven clock fire
on the simulator's time.
"""

from __future__ import annotations

import pytest
from conftest import SCENES
from rclpy.parameter import Parameter


def _sim(ros):
    from uv_sim.vehicle_sim_node import VehicleSimNode
    return ros.add(VehicleSimNode(context=ros.context, parameter_overrides=[
        Parameter('scene_file', value=str(SCENES / 'fig3a.yaml')), Parameter('publish_clock', value=True),
        Parameter('real_time_factor', value=0.0)]))


def test_driven_nodes_read_the_simulators_time_without_clock(ros):
    """Each driven node's clock is the simulator's time at every tick (its TimeSource no longer
    subscribes to /clock), and a 10 Hz timer on that clock fires once per 0.1 s of sim time."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.clock import Clock

    from uv_common.ros import ClockDriver, GuardedNode
    from uv_sim.tools.runner import wire_in_process
    sim = _sim(ros)
    followers = [ros.add(GuardedNode(f'follower_{i}', context=ros.context,
                                     parameter_overrides=[Parameter('use_sim_time', value=True)])) for i in range(3)]
    plain = ros.add(rclpy.create_node('not_driven', context=ros.context))   # no sim time: refused
    with pytest.raises(ValueError):
        ClockDriver().drive(plain)
    wire_in_process([sim, *followers])
    assert all(f.count_subscribers('/clock') == 0 for f in followers)      # nobody takes /clock
    seen: list[tuple[int, list[int], list[int]]] = []

    def look() -> None:               # outside the simulator's tick: every clock at the simulator's time
        seen.append((round(sim.sim_time_s * 1e9), [f.get_clock().now().nanoseconds for f in followers],
                     [Clock.now(f.get_clock()).nanoseconds for f in followers]))     # as rcl holds it
    fired: list[int] = []
    followers[0].create_timer(0.1, lambda: (fired.append(followers[0].get_clock().now().nanoseconds), look()))
    followers[1].create_subscription(Odometry, '/odom', lambda _: look(), 1000, raw=True)
    assert ros.spin_until(lambda: sim.sim_time_s >= 2.0, 60)
    assert len(seen) >= 50
    assert all(clocks == rcl == [ns] * 3 for ns, clocks, rcl in seen)     # the simulator's time, all at once
    assert all(f.get_clock().ros_time_is_active for f in followers)
    assert 15 <= len(fired) <= 21                                         # 10 Hz of sim time over 2 s
    assert all(b - a == 100_000_000 for a, b in zip(fired, fired[1:]))    # on the 0.1 s grid of sim time


def test_polled_odom_fed_in_process_gets_every_message_in_order(ros):
    """A polled /odom input fed by the simulator gets the bytes of every /odom published, in order,
    without its DDS subscription; the monitor's tap sees the same."""
    from nav_msgs.msg import Odometry

    from uv_common import cdr
    from uv_common.ros import RELIABLE_10, GuardedNode
    from uv_sim.tools.runner import wire_in_process
    sim = _sim(ros)
    reader = ros.add(GuardedNode('odom_reader', context=ros.context,
                                 parameter_overrides=[Parameter('use_sim_time', value=True)]))
    polled = reader.create_polled_input(Odometry, '/odom', RELIABLE_10, raw=True)
    over_dds: list[bytes] = []
    ros.node('dds_listener').create_subscription(Odometry, '/odom', over_dds.append, 1000, raw=True)
    wire_in_process([sim, reader])
    assert polled.local and reader.count_subscribers('/odom') == 1          # only the DDS listener left
    tapped: list[bytes] = []
    sim.odom_taps.append(tapped.append)
    got: list[bytes] = []
    assert ros.spin_until(lambda: got.extend(polled.take_all(reader.polled_until_ns())) or len(got) >= 50, 60)
    stamps = [cdr.header_stamp_ns(m) for m in got]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert got == tapped[:len(got)]                                        # the same bytes, none lost
    assert all(s <= reader.get_clock().now().nanoseconds for s in stamps)  # none ahead of the node's clock
    assert ros.spin_until(lambda: len(over_dds) >= len(got), 10)          # /odom still published on DDS
    assert over_dds[:len(got)] == got
    assert polled.lost == 0


def test_in_one_process_the_regulator_has_no_wall_clock_watchdog(ros):
    """The regulator's steady-clock watchdog guards against the clock owner's death; in one process
    the owner is this process, so wiring turns it off (a stalled, loaded process then gives the run
    a fast machine gives), and a parameter change does not bring it back."""
    from rclpy.parameter import Parameter as P

    from uv_control.regulator_node import RegulatorNode
    from uv_sim.tools.runner import wire_in_process
    sim = _sim(ros)
    reg = ros.add(RegulatorNode(context=ros.context, parameter_overrides=[P('use_sim_time', value=True)]))
    assert reg.watchdog is not None                                       # on its own, under sim time
    wire_in_process([sim, reg])
    assert reg.watchdog is None
    assert reg.set_parameters([P('watchdog_timeout_s', value=0.5)])[0].successful
    assert reg.watchdog is None
