"""Safety timers, through the nodes' parameters and topics only (their internals are being changed
by others): vehicle_sim's ``command_timeout_s``, the regulator's steady-clock watchdog, and the
planner's static-map replanning after ``costmap_timeout_s`` and its stuck → recovery.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import SCENES
from rclpy.parameter import Parameter

from uv_common.status import Level, NavState, PlannerStatus, RegulatorState, RegulatorStatus, SimulatorStatus


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def odom_msg(stamp, x, y, yaw=0.0, z=-2.0, surge=0.0):
    from nav_msgs.msg import Odometry
    m = Odometry()
    m.header.frame_id, m.child_frame_id = 'map', 'base_link'
    m.header.stamp = stamp
    m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = float(x), float(y), float(z)
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    m.twist.twist.linear.x = float(surge)
    return m


def path_msg(xy, stamp, z=-2.0):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    m = Path()
    m.header.frame_id, m.header.stamp = 'map', stamp
    for x, y in xy:
        p = PoseStamped()
        p.header = m.header
        p.pose.position.x, p.pose.position.y, p.pose.position.z = float(x), float(y), z
        p.pose.orientation.w = 1.0
        m.poses.append(p)
    return m


def points(path) -> np.ndarray:
    return np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses]).reshape(-1, 2)


# ---- vehicle_sim: an RPM command older than command_timeout_s decays to zero ----------------------

def test_vehicle_sim_thrust_decays_to_zero_after_the_command_timeout(ros):
    """One command of 1500 rpm, then silence: the thrusters (their rpm in /diagnostics, 1 Hz of
    sim time) run at the command until ``command_timeout_s`` after it arrived, then the command
    is zero and the first-order thrusters (τ 0.1 s) decay to nothing; the surge speed peaks
    right after the timeout and falls."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64MultiArray

    from uv_common.ros import RELIABLE_1, RELIABLE_10
    from uv_sim.vehicle_sim_node import VehicleSimNode
    timeout_s = 1.5
    ros.add(VehicleSimNode(context=ros.context, parameter_overrides=[
        Parameter('scene_file', value=str(SCENES / 'fig3a.yaml')), Parameter('publish_clock', value=True),
        Parameter('real_time_factor', value=4.0), Parameter('command_timeout_s', value=timeout_s)]))
    h = ros.node('commander')
    rpm_pub = h.create_publisher(Float64MultiArray, '/thrusters/rpm', RELIABLE_1)
    odom, rpms = [], []
    h.create_subscription(Odometry, '/odom', lambda m: odom.append(
        (stamp_s(m.header.stamp), m.twist.twist.linear.x)), 1000)

    def on_diag(m):
        for s in m.status:
            if SimulatorStatus.is_from(s):
                v = SimulatorStatus.from_diagnostic(s)
                rpms.append((v.sim_time_s, v.rpm))
    h.create_subscription(DiagnosticArray, '/diagnostics', on_diag, RELIABLE_10)
    assert ros.spin_until(lambda: rpm_pub.get_subscription_count() and odom, 10)
    t_sent = odom[-1][0]                           # the command arrives at about this sim time
    rpm_pub.publish(Float64MultiArray(data=[1500.0, 0.0, 1500.0]))
    assert ros.spin_until(lambda: rpms and rpms[-1][0] > t_sent + timeout_s + 1.6, 20)
    on = [r for t, r in rpms if t_sent + 0.5 < t < t_sent + timeout_s - 0.1]      # at least one diagnostic
    off = [r for t, r in rpms if t > t_sent + 0.1 + timeout_s + 0.6]              # 6 τ after the timeout
    assert on and all(r[0] == pytest.approx(1500, abs=30) and r[2] == pytest.approx(1500, abs=30) for r in on)
    assert off and all(abs(v) < 20.0 for r in off for v in r)
    t_peak = max(odom, key=lambda o: o[1])[0]
    assert t_sent + timeout_s <= t_peak <= t_sent + timeout_s + 0.4
    assert odom[-1][1] < 0.8 * max(u for _, u in odom)


# ---- regulator: the steady-clock watchdog -------------------------------------------------------

DELIVERY_S = 0.06         # a message's way between two nodes of this process, and one executor turn [s]

def test_regulator_watchdog_stops_the_thrusters_when_the_clock_owner_dies(ros):
    """Sim time: the clock owner publishes /clock and /odom, then dies, so the regulator's
    sim-time timers stop with its last full-thrust command standing.  After
    ``watchdog_timeout_s`` of wall time the horizontal thrusters go to zero (the vertical keeps
    the hover feed-forward) and an ERROR diagnostic says why."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry, Path
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    from uv_common.ros import RELIABLE_1, RELIABLE_10
    from uv_control.regulator_node import RegulatorNode
    watchdog_s = 0.3
    reg = ros.add(RegulatorNode(context=ros.context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('watchdog_timeout_s', value=watchdog_s)]))
    h = ros.node('world')
    clock_pub = h.create_publisher(Clock, '/clock', 10)
    odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    path_pub = h.create_publisher(Path, '/local_plan', RELIABLE_1)
    cmds, diags = [], []
    h.create_subscription(Float64MultiArray, '/thrusters/rpm',
                          lambda m: cmds.append((time.monotonic(), list(m.data))), 10)
    h.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diags.extend(
        (time.monotonic(), RegulatorStatus.from_diagnostic(s)) for s in m.status if RegulatorStatus.is_from(s)),
        RELIABLE_10)
    assert ros.spin_until(lambda: clock_pub.get_subscription_count() and odom_pub.get_subscription_count()
                          and path_pub.get_subscription_count() and reg.rpm_pub.get_subscription_count(), 5)
    t = [1.0]

    def world_step():
        t[0] += 0.02
        from builtin_interfaces.msg import Time
        sec, ns = divmod(int(round(t[0] * 1e9)), 10**9)
        stamp = Time(sec=sec, nanosec=ns)
        clock_pub.publish(Clock(clock=stamp))
        odom_pub.publish(odom_msg(stamp, 0.0, 0.0))
        path_pub.publish(path_msg([[0, 0], [10, 0]], stamp))
        return cmds and cmds[-1][1][0] > 1000 and cmds[-1][1][2] > 1000 and t[0] > 1.5
    assert ros.spin_until(world_step, 10)                       # following at full thrust
    died = time.monotonic()                                     # the clock owner dies here
    n = len(cmds)
    assert ros.spin_until(lambda: any(c[0] == 0.0 and c[2] == 0.0 for _, c in cmds[n:]), 5)
    t_zero, zero = next((tc, c) for tc, c in cmds[n:] if c[0] == 0.0 and c[2] == 0.0)
    # By wall time, not sim time, and within one look of the timeout (issue 24: 1.28 s for 1.0 s);
    # DELIVERY_S covers the last /odom's way in and the zero command's way out.
    look_s = reg.supervisor.cfg.watchdog_look_s()
    assert look_s <= watchdog_s / 10
    assert watchdog_s - 0.05 <= t_zero - died <= watchdog_s + look_s + DELIVERY_S, t_zero - died
    assert zero[1] == pytest.approx(reg.regulator.cfg.hover_rpm())   # depth still held against buoyancy
    assert all(c[0] > 1000 for tc, c in cmds[n:] if tc < t_zero)    # the full-thrust command stood until then
    assert ros.spin_until(lambda: any(s.level is Level.ERROR and s.state is RegulatorState.WATCHDOG
                                      for tc, s in diags if tc > died), 3)
    # It keeps saying so (the sim-time timers are stopped) and keeps the thrusters off.
    m = len(cmds)
    assert ros.spin_until(lambda: len(cmds) >= m + 3, 3)
    assert all(c[0] == 0.0 and c[2] == 0.0 for _, c in cmds[m:])


# ---- planner: static-map replanning and stuck → recovery ----------------------------------------

class PlannerRig:
    """A planner fed /odom at 20 Hz (stamped now) from a pose the test sets, one latched costmap
    and a goal; it records /plan and /local_plan with their wall-clock arrival."""

    def __init__(self, ros, values: np.ndarray, **params) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import OccupancyGrid, Odometry, Path

        from uv_common.ros import LATCHED, RELIABLE_1, RELIABLE_10
        from uv_planning.conversions import grid_to_msg
        from uv_planning.grid import GridSpec
        from uv_planning.planner_node import PlannerNode
        self.ros = ros
        self.planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()]))
        h = self.h = ros.node('feeder')
        self.cost_pub = h.create_publisher(OccupancyGrid, '/costmap', LATCHED)
        self.odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
        self.goal_pub = h.create_publisher(PoseStamped, '/goal_pose', RELIABLE_1)
        self.plans, self.local, self.diags = [], [], []
        h.create_subscription(Path, '/plan', lambda m: self.plans.append((time.monotonic(), m)), 10)
        h.create_subscription(Path, '/local_plan', lambda m: self.local.append((time.monotonic(), m)), 10)
        h.create_subscription(DiagnosticArray, '/diagnostics', lambda m: self.diags.extend(
            (time.monotonic(), s) for s in m.status if PlannerStatus.is_from(s)), RELIABLE_10)
        assert ros.spin_until(lambda: all(p.get_subscription_count() for p in (
            self.cost_pub, self.odom_pub, self.goal_pub)) and h.count_publishers('/plan')
            and h.count_publishers('/local_plan'), 5)
        self.pose = (1.0, 1.0, 0.0, 0.0)                        # x, y, yaw, surge
        h.create_timer(0.05, self.send_odom)
        self.send_odom()
        self.costmap_sent = time.monotonic()
        self.cost_pub.publish(grid_to_msg(values, GridSpec.from_bounds(0, 0, 10, 10, 0.1), 'map',
                                          h.get_clock().now().to_msg()))

    def send_odom(self) -> None:
        x, y, yaw, surge = self.pose
        self.odom_pub.publish(odom_msg(self.h.get_clock().now().to_msg(), x, y, yaw, surge=surge))

    def goal(self, x: float, y: float) -> None:
        from geometry_msgs.msg import PoseStamped
        g = PoseStamped()
        g.header.frame_id = 'map'
        g.pose.position.x, g.pose.position.y = x, y
        self.goal_pub.publish(g)


def test_planner_replans_on_a_static_map_after_the_costmap_timeout(ros):
    """One costmap only (a static map): once the vehicle is off the path, the replan comes from
    the control timer, and not before ``costmap_timeout_s`` after that costmap."""
    timeout_s = 1.0
    rig = PlannerRig(ros, np.zeros((100, 100), np.int8), costmap_timeout_s=timeout_s, replan_rate_hz=0.0)
    rig.goal(8.0, 8.0)
    assert ros.spin_until(lambda: rig.plans and len(rig.plans[-1][1].poses) > 10, 5)
    first = points(rig.plans[-1][1])
    assert np.hypot(*(first[0] - (1.0, 1.0))) < 0.2
    rig.pose = (1.0, 6.0, 0.0, 0.0)                             # 3.5 m off the diagonal path
    n = len(rig.plans)
    assert ros.spin_until(lambda: len(rig.plans) > n, 5)
    t_new, new = rig.plans[n]
    pts = points(new)
    assert np.hypot(*(pts[0] - (1.0, 6.0))) < 0.2 and np.hypot(*(pts[-1] - (8.0, 8.0))) < 1e-6
    assert t_new - rig.costmap_sent >= timeout_s                # not on a costmap event


def test_planner_stuck_without_an_admissible_rollout_turns_in_place_to_recover(ros):
    """A wall 2.5 m ahead of a vehicle doing 1 m/s east, the goal behind it: the dynamic window
    (0.95–1 m/s, yaw rates within 0.2 rad/s) has no rollout that can brake before the passing
    distance, so the planner stops the vehicle (empty /local_plan, diagnostics "recovering"), and
    after ``stuck_timeout_s`` turns it in place: a two-point /local_plan to a point well to its left."""
    from uv_planning.grid import LETHAL
    stuck_s = 0.5
    values = np.zeros((100, 100), np.int8)
    values[:, 75] = LETHAL                                      # x 7.5–7.6 m
    rig = PlannerRig(ros, values, stuck_timeout_s=stuck_s, recovery_duration_s=5.0, costmap_timeout_s=3600.0)
    rig.pose = (5.0, 5.0, 0.0, 1.0)
    rig.send_odom()
    rig.goal(2.0, 5.0)
    assert ros.spin_until(lambda: rig.plans and len(rig.plans[-1][1].poses) > 10, 5)
    assert ros.spin_until(lambda: rig.local and len(rig.local[-1][1].poses) == 0, 5)
    t_stop = rig.local[-1][0]
    assert ros.spin_until(lambda: any(p.level is Level.WARN and p.state is NavState.RECOVERING
                                      for p in (PlannerStatus.from_diagnostic(s) for _, s in rig.diags)), 3)
    assert ros.spin_until(lambda: len(rig.local[-1][1].poses) == 2, 5)
    t_turn, turn = next((t, m) for t, m in rig.local if len(m.poses) == 2)
    assert all(len(m.poses) == 0 for t, m in rig.local if t_stop <= t < t_turn)   # stopped meanwhile
    assert t_turn - t_stop >= stuck_s - 0.15                    # one control period of slack
    (x0, y0), (x1, y1) = points(turn)
    assert (x0, y0) == pytest.approx((5.0, 5.0))
    bearing = math.atan2(y1 - y0, x1 - x0)                      # the vehicle faces east (0 rad)
    assert math.pi / 2 < bearing < math.pi and math.hypot(x1 - x0, y1 - y0) < 2.0
