"""``regulator``: the PD position-path regulator, ``/local_plan`` + ``/odom`` → ``/thrusters/rpm``.

Safety: no ``/odom`` for ``odom_timeout_s`` or no ``/local_plan`` for ``plan_timeout_s`` turns the
horizontal thrusters off (the vertical one keeps the hover feed-forward, or stops too with
``stale_stop_all``), with a diagnostic and a throttled warning.  An empty ``/local_plan`` means stop
and hold depth.
"""

from __future__ import annotations

import math
import time

import numpy as np
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Float64MultiArray

from uv_common import cdr
from uv_common import ros as rc
from uv_common.messages import read_path
from uv_control.mixer import ThrusterCommand
from uv_control.regulator import (
    PositionPathRegulator,
    RegulatorConfig,
    VehicleFeedback,
    path_depth_at,
    warm_kernels,
)

C = RegulatorConfig        # the defaults of the regulator's own fields live there, once

PARAMS = [
    rc.Param('control_rate_hz', 20.0, 'regulator rate [Hz]; T of eqs. 5–7 is the measured period',
             1.0, 1000.0),
    rc.Param('v_max_mps', C.v_max_mps, 'V_max of eq. 8 [m/s]', 0.01, 10.0),
    rc.Param('lookahead_m', C.lookahead_m, 'distance along the path to the point steered at [m]', 0.05, 50.0),
    rc.Param('arrival_radius_m', C.arrival_radius_m, 'brake and hold inside this distance of the final '
             'point [m]', 0.0, 10.0),
    rc.Param('slowdown_a_per_m', C.slowdown_a_per_m, 'a of eq. 9: sigmoid steepness [1/m]', 0.01, 100.0),
    rc.Param('slowdown_b', C.slowdown_b, 'b of eq. 9: speed halves at b/a metres from the final point',
             0.0, 100.0),
    rc.Param('surge_kp', C.surge_kp, 'k_p1 of eq. 5: surge P gain [N/(m/s)]', 0.0, 1e5),
    rc.Param('surge_kd', C.surge_kd, 'k_d1 of eq. 5: surge D gain [N/(m/s²)]', 0.0, 1e5),
    rc.Param('depth_kp', C.depth_kp, 'k_p2 of eq. 6: depth P gain [N/m]', 0.0, 1e5),
    rc.Param('depth_kd', C.depth_kd, 'k_d2 of eq. 6: depth D gain [N/(m/s)]', 0.0, 1e5),
    rc.Param('yaw_kp', C.yaw_kp, 'k_p3 of eq. 7: yaw P gain [N·m/rad]', 0.0, 1e5),
    rc.Param('yaw_kd', C.yaw_kd, 'k_d3 of eq. 7: yaw D gain [N·m/(rad/s)]', 0.0, 1e5),
    rc.Param('derivative_filter_s', C.derivative_filter_s, 'first-order filter on the D-components [s]; '
             '0 = none', 0.0, 10.0),
    rc.Param('depth_m', 2.0, 'depth held before the first path and when a path has no depth [m]',
             0.0, 11000.0),
    rc.Param('use_path_depth', True, 'hold the depth of the path at the lookahead point (z = −depth)'),
    rc.Param('max_rpm', C.max_rpm, 'thruster limit [rev/min]', 1.0, 1e5),
    rc.Param('thrust_coeff_n_per_rpm2', C.thrust_coeff_n_per_rpm2, 'b in thrust = b n |n| [N/rpm²]',
             1e-12, 1.0),
    rc.Param('net_weight_n', C.net_weight_n, 'W − B [N] (negative = positively buoyant)', -1e5, 1e5),
    rc.Param('surge_drag_linear', C.surge_drag_linear, 'surge drag −X_u [N/(m/s)]', 0.0, 1e5),
    rc.Param('surge_drag_quadratic', C.surge_drag_quadratic, 'surge drag −X_u|u| [N/(m/s)²]', 0.0, 1e5),
    rc.Param('thruster_arm_m', C.thruster_arm_m, 'lateral offset of each horizontal thruster [m]',
             0.01, 10.0),
    rc.Param('odom_timeout_s', 0.5, 'stop the thrusters after this long without /odom [s]',
             0.01, 60.0),
    rc.Param('plan_timeout_s', 1.0, 'stop the thrusters after this long without /local_plan [s]',
             0.01, 60.0),
    rc.Param('watchdog_timeout_s', 1.0, 'under sim time: stop the horizontal thrusters after this long of '
             'wall time without /odom (a dead clock owner stops sim-time timers; on the system clock '
             'odom_timeout_s does it) [s]',
             0.05, 60.0),
    rc.Param('max_depth_rate_mps', C.max_depth_rate_mps, 'the depth setpoint follows the path at most '
             'this fast [m/s]', 0.01, 10.0),
    rc.Param('stale_stop_all', False, 'on stale inputs stop the vertical thruster too'),
]

MAX_COORDINATE_M = 1e6        # a /local_plan point farther from the origin is not a place


class RegulatorNode(rc.GuardedNode):
    """Runs :class:`PositionPathRegulator` on a timer."""

    def __init__(self, **kwargs) -> None:
        super().__init__('regulator', **kwargs)
        rc.declare_parameters(self, PARAMS)
        self.load_parameters()
        warm_kernels()                         # compiled (or loaded) now, not at the first tick
        self.fb: VehicleFeedback | None = None
        self.odom_s = -math.inf
        self.path: np.ndarray | None = None
        self.path_s = -math.inf
        self.depth_target_m = self.p['depth_m']
        self.last_tick_s: float | None = None
        self.state = 'waiting'
        self.last_cmd = ThrusterCommand(0.0, 0.0, 0.0, False)
        self.rpm_pub = self.create_publisher(Float64MultiArray, '/thrusters/rpm', rc.RELIABLE_1)
        self.diag_pub = self.create_publisher(rc.DiagnosticArray, '/diagnostics', rc.RELIABLE_10)
        # /odom and /local_plan are read at each control tick (and watchdog check), not on each message.
        self.odom_in = self.create_polled_input(Odometry, '/odom', rc.RELIABLE_10, raw=True)
        self.path_in = self.create_polled_input(Path, '/local_plan', rc.RELIABLE_1, raw=True, depth=1)
        self.timer = self.create_timer(1.0 / self.p['control_rate_hz'], self.tick)
        self.odom_wall_s = time.monotonic()
        self.watchdog_tripped = False
        self.watchdog_diag_s = -math.inf
        self.watchdog = None
        self.start_watchdog()
        self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
        self.add_post_set_parameters_callback(lambda _: (self.load_parameters(), self.start_watchdog()))
        self.get_logger().info(f'V_max {self.p["v_max_mps"]:g} m/s, hover feed-forward '
                               f'{self.regulator.cfg.hover_rpm():.0f} rpm')

    def load_parameters(self) -> None:
        """Rebuild the regulator from the parameters (keeps nothing but the gains' history)."""
        self.p = rc.parameter_values(self, PARAMS)
        fields = RegulatorConfig.__dataclass_fields__
        cfg = RegulatorConfig(**{k: v for k, v in self.p.items() if k in fields})
        self.regulator = PositionPathRegulator(cfg)

    def start_watchdog(self) -> None:
        """(Re)start the steady-clock watchdog under sim time: four looks per ``watchdog_timeout_s``, at
        most every 0.25 s.  On the system clock the control tick itself never stops, and its
        ``odom_timeout_s`` check stops the thrusters: no watchdog timer then.
        """
        period_s = min(0.25, self.p['watchdog_timeout_s'] / 4.0)
        wanted = bool(self.get_parameter('use_sim_time').value)
        if self.watchdog is not None:
            if wanted and abs(self.watchdog.timer_period_ns - period_s * 1e9) < 1.0:
                return
            self.destroy_timer(self.watchdog)
            self.watchdog = None
        if wanted:
            self.watchdog = self.create_timer(period_s, self.check_watchdog,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def now_s(self) -> float:
        """Node time [s] (sim time under use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def take_inputs(self) -> None:
        """The /odom and /local_plan messages that arrived since the last look, in order.  Under sim
        time a plan stamped at this very instant waits for the next tick: the planner's timer and this
        one fire on the same /clock, and a plan published in between reached the regulator after its
        tick when it had a callback (results stay as they were).
        """
        until_ns = self.polled_until_ns()
        for msg in self.odom_in.take_all(until_ns):
            self.on_odom(msg)
        for msg in self.path_in.take_all(None if until_ns is None else until_ns - 1):
            self.on_path(msg)

    def on_odom(self, msg: Odometry | bytes) -> None:
        """Feedback: position, yaw, surge speed."""
        o = rc.read_odometry(self, msg)
        if o is None:
            return
        self.fb = VehicleFeedback(o.x, o.y, o.z, o.yaw, o.surge_mps)
        self.odom_s = self.now_s()
        self.odom_wall_s = time.monotonic()
        self.watchdog_tripped = False

    def on_path(self, msg: Path | bytes) -> None:
        """The path to follow; empty = stop and hold depth."""
        try:
            frame, pts = read_path(msg)
        except ValueError as exc:
            self.get_logger().warning(f'dropping /local_plan: {exc}', throttle_duration_sec=5.0)
            return
        if frame != 'map':
            self.get_logger().warning(f'dropping /local_plan: frame "{frame}", want "map"',
                                      throttle_duration_sec=5.0)
            return
        if not np.all(np.abs(pts) < MAX_COORDINATE_M):          # NaN fails this too
            self.get_logger().warning('dropping /local_plan: non-finite or huge coordinates',
                                      throttle_duration_sec=5.0)
            return
        self.path_s = self.now_s()
        self.path = pts if len(pts) else None


    def check_watchdog(self) -> None:
        """On the steady clock: without /odom for ``watchdog_timeout_s`` of wall time (the clock
        owner died, so sim-time timers stopped too) the horizontal thrusters go to zero.
        """
        self.take_inputs()
        silent_s = time.monotonic() - self.odom_wall_s
        if self.fb is None or silent_s < self.p['watchdog_timeout_s']:
            self.watchdog_tripped = False
            return
        first = not self.watchdog_tripped
        if first:
            self.get_logger().error(f'no /odom for {silent_s:.1f} s of wall time: horizontal thrusters off')
        self.watchdog_tripped = True
        self.state = 'stale odometry (watchdog)'
        self.last_cmd = self.regulator.hover_only(self.p['stale_stop_all'])
        self.publish_rpm(self.last_cmd)
        if first or time.monotonic() - self.watchdog_diag_s >= 1.0:   # sim-time timers are stopped
            self.watchdog_diag_s = time.monotonic()
            self.publish_diagnostics()

    def tick(self) -> None:
        """One control period."""
        self.take_inputs()
        if self.watchdog_tripped:
            return
        now = self.now_s()
        period = now - self.last_tick_s if self.last_tick_s is not None else 1.0 / self.p['control_rate_hz']
        self.last_tick_s = now
        odom_stale = now - self.odom_s > self.p['odom_timeout_s']
        plan_stale = now - self.path_s > self.p['plan_timeout_s']
        if self.fb is None or odom_stale or (plan_stale and self.path is not None):
            state = 'stale odometry' if self.fb is None or odom_stale else 'stale plan'
            if state != self.state and self.fb is not None:
                self.get_logger().warning(f'{state}: horizontal thrusters off',
                                          throttle_duration_sec=5.0)
            self.state = state
            cmd = self.regulator.hover_only(self.p['stale_stop_all'])
        elif self.path is None:
            self.state = 'holding'
            cmd = self.regulator.stop(self.fb, self.depth_target_m, period)
        else:
            self.state = 'following'
            if self.p['use_path_depth']:
                self.depth_target_m = path_depth_at(self.path, self.fb.x, self.fb.y, self.p['lookahead_m'])
            cmd = self.regulator.follow(self.fb, self.path[:, :2], self.depth_target_m, period)
        self.last_cmd = cmd
        self.publish_rpm(cmd)

    def publish_rpm(self, cmd: ThrusterCommand) -> None:
        """``/thrusters/rpm`` [left, vertical, right] [rev/min] (written as bytes: no message objects)."""
        self.rpm_pub.publish(cdr.float64_multi_array_bytes([float(v) for v in cmd.as_list()], 'left,vertical,right'))

    def publish_diagnostics(self) -> None:
        """State, saturation, stale inputs."""
        stale = self.state.startswith('stale')
        level = rc.ERROR if self.watchdog_tripped else rc.WARN if stale or self.last_cmd.saturated else rc.OK
        self.diag_pub.publish(rc.diagnostic_array(self, [rc.status(
            self, level, self.state, saturated=self.last_cmd.saturated,
            callback_errors=self.callback_errors,
            rpm=[round(v, 1) for v in self.last_cmd.as_list()], depth_target_m=self.depth_target_m)]))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation regulator``."""
    rc.exit_with(rc.spin_main(lambda: RegulatorNode(), args, name='regulator'))
