"""``regulator``: the PD position-path regulator, ``/local_plan`` + ``/odom`` → ``/thrusters/rpm``.

Safety: no ``/odom`` for ``odom_timeout_s`` or no ``/local_plan`` for ``plan_timeout_s`` turns the
horizontal thrusters off (the vertical one keeps the hover feed-forward, or stops too with
``stale_stop_all``), with a diagnostic and a throttled warning.  An empty ``/local_plan`` means stop
and hold depth; at rest the horizontal thrusters go off (``settled`` in the diagnostics: see
:meth:`PositionPathRegulator.stop`).  Under sim time the steady-clock watchdog stops them within
one look (``watchdog_timeout_s`` / 20, at most 0.05 s) of ``watchdog_timeout_s`` without ``/odom``.

Speed: the planner's ``max_speed_mps`` arrives on ``/speed_limit`` (transient local); the regulator
runs at the lesser of it and its own ``v_max_mps`` (the vehicle's top speed, V_max of eq. 8).  A
limit that is not a finite positive speed is dropped with a warning.
"""

from __future__ import annotations

import time

import numpy as np
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Float64, Float64MultiArray

from uv_common import cdr, config
from uv_common import ros as rc
from uv_common.messages import read_path
from uv_common.status import RegulatorState, RegulatorStatus
from uv_common.vehicle import ThrusterConfig
from uv_control.mixer import ThrusterCommand
from uv_control.regulator import (
    PositionPathRegulator,
    RegulatorConfig,
    VehicleFeedback,
    path_depth_at,
    warm_kernels,
)
from uv_control.supervision import Command, Decision, SupervisionConfig, Supervisor

PARAMS = [
    rc.Param('control_rate_hz', 20.0, 'regulator rate [Hz]; T of eqs. 5–7 is the measured period',
             1.0, 1000.0),
    rc.Param('depth_m', 2.0, 'depth held before the first path and when a path has no depth [m]',
             0.0, 11000.0),
    rc.Param('use_path_depth', True, 'hold the depth of the path at the lookahead point (z = −depth)'),
    *rc.param_rows(RegulatorConfig),
    *rc.param_rows(ThrusterConfig),
    *rc.param_rows(SupervisionConfig),
]

MAX_COORDINATE_M = 1e6        # a /local_plan point farther from the origin is not a place


class RegulatorNode(rc.GuardedNode):
    """Runs :class:`PositionPathRegulator` on a timer, as its :class:`Supervisor` decides."""

    def __init__(self, **kwargs) -> None:
        super().__init__('regulator', **kwargs)
        rc.declare_parameters(self, PARAMS)
        self.supervisor: Supervisor[VehicleFeedback, np.ndarray] | None = None
        self.speed_limit_mps = float('inf')    # the planner's, from /speed_limit
        self.load_parameters()
        warm_kernels()                         # compiled (or loaded) now, not at the first tick
        self.depth_target_m = self.p['depth_m']
        self.last_tick_s: float | None = None
        self.last_cmd = ThrusterCommand(0.0, 0.0, 0.0, False)
        self.rpm_pub = self.create_publisher(Float64MultiArray, '/thrusters/rpm', rc.RELIABLE_1)
        self.diag_pub = self.create_publisher(rc.DiagnosticArray, '/diagnostics', rc.RELIABLE_10)
        # /odom and /local_plan are read at each control tick (and watchdog check), not on each message.
        self.odom_in = self.create_polled_input(Odometry, '/odom', rc.RELIABLE_10, raw=True)
        self.path_in = self.create_polled_input(Path, '/local_plan', rc.RELIABLE_1, raw=True, depth=1)
        self.create_subscription(Float64, '/speed_limit', self.on_speed_limit, rc.LATCHED)
        self.timer = self.create_timer(1.0 / self.p['control_rate_hz'], self.tick)
        self.watchdog = None
        self.clock_owner_here = False          # the sim-time owner runs in this process (run_scenario)
        self.start_watchdog()
        self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
        self.add_post_set_parameters_callback(lambda _: (self.load_parameters(), self.start_watchdog()))
        self.get_logger().info(f'V_max {self.p["v_max_mps"]:g} m/s, hover feed-forward '
                               f'{self.regulator.cfg.hover_rpm():.0f} rpm')

    @property
    def state(self) -> RegulatorState:
        """The supervision state."""
        return self.supervisor.state

    def load_parameters(self) -> None:
        """Rebuild the regulator from the parameters (keeps nothing but the gains' history) and
        give the supervisor its timeouts (it keeps its inputs and state).
        """
        self.p = rc.parameter_values(self, PARAMS)
        self.regulator = PositionPathRegulator(self.regulator_config())
        cfg = config.from_values(SupervisionConfig, self.p)
        if self.supervisor is None:
            self.supervisor = Supervisor(cfg)
        else:
            self.supervisor.cfg = cfg

    def regulator_config(self) -> RegulatorConfig:
        """The regulator's configuration: V_max the lesser of ``v_max_mps`` and the planner's limit."""
        return config.from_values(RegulatorConfig, self.p,
                                  v_max_mps=min(self.p['v_max_mps'], self.speed_limit_mps))

    def on_speed_limit(self, msg: Float64) -> None:
        """The planner's speed limit [m/s]: V_max from now on, if below ``v_max_mps``."""
        if not (np.isfinite(msg.data) and msg.data > 0.0):
            self.get_logger().warning(f'dropping /speed_limit: {msg.data!r} is not a positive speed [m/s]',
                                      throttle_duration_sec=5.0)
            return
        self.speed_limit_mps = float(msg.data)
        self.regulator.cfg = self.regulator_config()
        if self.speed_limit_mps < self.p['v_max_mps']:
            self.get_logger().info(f'speed limit {self.speed_limit_mps:g} m/s (the planner\'s; v_max_mps '
                                   f'{self.p["v_max_mps"]:g} m/s)')

    def start_watchdog(self) -> None:
        """(Re)start the steady-clock watchdog under sim time, looking every
        :meth:`SupervisionConfig.watchdog_look_s` (the bound is ``watchdog_timeout_s`` plus one
        look).  On the system clock the control tick itself never stops, and its
        ``odom_timeout_s`` check stops the thrusters: no watchdog timer then.
        """
        period_s = self.supervisor.cfg.watchdog_look_s()
        wanted = bool(self.get_parameter('use_sim_time').value) and not self.clock_owner_here
        if self.watchdog is not None:
            if wanted and abs(self.watchdog.timer_period_ns - period_s * 1e9) < 1.0:
                return
            self.destroy_timer(self.watchdog)
            self.watchdog = None
        if wanted:
            self.watchdog = self.create_timer(period_s, self.check_watchdog,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def clock_in_process(self) -> None:
        """The sim-time owner runs in this process (one process, :func:`uv_sim.tools.runner.wire_in_process`):
        it cannot die while this node lives, so the steady-clock watchdog is off; a stall of the
        whole process (a loaded machine) then leaves the run as it would be on a fast one.
        """
        self.clock_owner_here = True
        self.start_watchdog()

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
        self.supervisor.odometry(VehicleFeedback(o.x, o.y, o.z, o.yaw, o.surge_mps, o.yaw_rate_radps), self.now_s(),
                                 time.monotonic())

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
        self.supervisor.plan(pts if len(pts) else None, self.now_s())

    def check_watchdog(self) -> None:
        """On the steady clock: without /odom for ``watchdog_timeout_s`` of wall time (the clock
        owner died, so sim-time timers stopped too) the horizontal thrusters go to zero.
        """
        self.take_inputs()
        self.act(self.supervisor.watchdog(time.monotonic()), None)

    def tick(self) -> None:
        """One control period."""
        self.take_inputs()
        if self.supervisor.watchdog_tripped:
            return
        now = self.now_s()
        period = now - self.last_tick_s if self.last_tick_s is not None else 1.0 / self.p['control_rate_hz']
        self.last_tick_s = now
        self.act(self.supervisor.tick(now), period)

    def act(self, d: Decision, period_s: float | None) -> None:
        """Log, compute and publish what the supervisor decided (``period_s``: the control period [s])."""
        if d.error is not None:
            self.get_logger().error(d.error)
        if d.warning is not None:
            self.get_logger().warning(d.warning, throttle_duration_sec=5.0)
        sup = self.supervisor
        if d.command is Command.HOVER_ONLY:
            cmd = self.regulator.hover_only(self.p['stale_stop_all'])
        elif d.command is Command.HOLD:
            cmd = self.regulator.stop(sup.feedback, self.depth_target_m, period_s)
        elif d.command is Command.FOLLOW:
            fb, path = sup.feedback, sup.path
            if self.p['use_path_depth']:
                self.depth_target_m = path_depth_at(path, fb.x, fb.y, self.p['lookahead_m'])
            cmd = self.regulator.follow(fb, path[:, :2], self.depth_target_m, period_s)
        else:
            cmd = None
        if cmd is not None:
            self.last_cmd = cmd
            self.publish_rpm(cmd)
        if d.publish_diagnostics:
            self.publish_diagnostics()

    def publish_rpm(self, cmd: ThrusterCommand) -> None:
        """``/thrusters/rpm`` [left, vertical, right] [rev/min] (written as bytes: no message objects)."""
        self.rpm_pub.publish(cdr.float64_multi_array_bytes([float(v) for v in cmd.as_list()], 'left,vertical,right'))

    def status(self) -> RegulatorStatus:
        """State, saturation, stale inputs."""
        c = self.last_cmd
        return RegulatorStatus(level=self.supervisor.level(c.saturated), message=str(self.state),
                               state=self.state, saturated=c.saturated, callback_errors=self.callback_errors,
                               rpm=[round(v, 1) for v in c.as_list()], depth_target_m=self.depth_target_m,
                               settled=self.state is RegulatorState.HOLDING and self.regulator.settled)

    def publish_diagnostics(self) -> None:
        """The :class:`RegulatorStatus` on ``/diagnostics``."""
        self.diag_pub.publish(rc.diagnostic_array(self, [rc.typed_status(self, self.status())]))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation regulator``."""
    rc.exit_with(rc.spin_main(lambda: RegulatorNode(), args, name='regulator'))
