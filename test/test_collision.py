"""Collisions, through vehicle_sim's parameters and topics only: a wall 1 m ahead, full thrust.

The detector must fire where the geometry says (hull radius from the wall's face), raise the flag
and an ERROR diagnostic, and then ``stop`` holds the vehicle there while ``continue`` lets it go on.
Before this, every "not collision" assertion of the suite would have passed with a detector that
never fires.
"""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from uv_common.status import Level, SimulatorStatus

WALL_X, THICKNESS, RADIUS = 1.0, 0.1, 0.3
FACE_X = WALL_X - THICKNESS / 2                 # the wall's west face [m]
TOP_SPEED_MPS = 1.44                            # at 2500 rpm (config/vehicle_sim.yaml)
TICK_S = 0.02                                   # 50 Hz physics


def write_scene(tmp_path):
    f = tmp_path / 'wall_ahead.yaml'
    f.write_text(
        'name: wall_ahead\n'
        'bounds: {x_min: -5.0, y_min: -5.0, x_max: 5.0, y_max: 5.0}\n'
        'start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}\n'
        'goal: {x: -3.0, y: 0.0}\n'
        'obstacles:\n'
        f'  - {{type: polyline, points: [[{WALL_X}, -3.0], [{WALL_X}, 3.0]], thickness: {THICKNESS}}}\n')
    return f


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def sim_status(status) -> SimulatorStatus:
    return SimulatorStatus.from_diagnostic(status)


def drive_into_the_wall(ros, tmp_path, behaviour: str):
    """vehicle_sim owning time at 4× real time (every /odom arrives), both horizontal thrusters full ahead."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64MultiArray

    from uv_common.ros import RELIABLE_1, RELIABLE_10
    from uv_sim.vehicle_sim_node import VehicleSimNode
    sim = ros.add(VehicleSimNode(context=ros.context, parameter_overrides=[
        Parameter('scene_file', value=str(write_scene(tmp_path))),
        Parameter('publish_clock', value=True), Parameter('real_time_factor', value=4.0),
        Parameter('command_timeout_s', value=60.0), Parameter('vehicle_radius_m', value=RADIUS),
        Parameter('collision_behavior', value=behaviour), Parameter('radar_noise_sigma_m', value=0.0)]))
    h = ros.node('driver')
    rpm = h.create_publisher(Float64MultiArray, '/thrusters/rpm', RELIABLE_1)
    odom, diags = [], []
    h.create_subscription(Odometry, '/odom', lambda m: odom.append(
        (stamp_s(m.header.stamp), m.pose.pose.position.x, m.twist.twist.linear.x)), 1000)
    h.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diags.extend(
        s for s in m.status if SimulatorStatus.is_from(s)), RELIABLE_10)
    assert ros.spin_until(lambda: rpm.get_subscription_count() and odom, 10)
    start_x = odom[-1][1]
    rpm.publish(Float64MultiArray(data=[2500.0, 0.0, 2500.0]))
    return sim, odom, diags, start_x


def collided(diags) -> list:
    return [s for s in diags if sim_status(s).collision]


@pytest.mark.parametrize('behaviour', ['stop', 'continue'])
def test_driving_into_a_wall_is_a_collision_with_an_error_diagnostic(ros, log, tmp_path, behaviour):
    _, odom, diags, start_x = drive_into_the_wall(ros, tmp_path, behaviour)
    assert abs(start_x) < 0.05 and FACE_X - start_x > RADIUS + 0.5     # started well clear
    assert ros.spin_until(lambda: collided(diags), 20)
    first = collided(diags)[0]
    assert sim_status(first).level is Level.ERROR and sim_status(first).message == 'collision'
    assert diags[0] is not first and not sim_status(diags[0]).collision       # the flag was down
    assert log.has('[ERROR]', '[vehicle_sim]', 'collision at')
    # Where: the first odometry inside the hull radius of the face, within one tick of travel.
    t_flag = sim_status(first).sim_time_s
    assert ros.spin_until(lambda: odom[-1][0] >= t_flag - 1e-9, 5)
    hit_t, hit_x, _ = next(o for o in odom if o[1] > FACE_X - RADIUS)
    assert hit_t == pytest.approx(t_flag, abs=1e-6)                       # flagged on that very tick
    assert hit_x == pytest.approx(FACE_X - RADIUS, abs=TOP_SPEED_MPS * TICK_S + 1e-3)
    # One more sim second with full thrust still commanded.
    assert ros.spin_until(lambda: odom[-1][0] > hit_t + 1.0, 20)
    after = [o for o in odom if o[0] > hit_t]
    if behaviour == 'stop':
        assert all(x == pytest.approx(hit_x, abs=1e-9) and u == 0.0 for _, x, u in after)   # held there
    else:
        assert after[-1][1] > hit_x + 0.8                                  # through the wall, no contact model
        assert all(b[1] > a[1] for a, b in zip(after, after[1:]))
    assert ros.spin_until(lambda: len(collided(diags)) >= 2, 20)          # still flagged, at ERROR
    assert all(sim_status(s).level is Level.ERROR for s in collided(diags))
    assert log.count('collision at') == 1                                 # logged once
