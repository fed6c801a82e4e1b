"""What every node of the package shares: QoS profiles, parameter declaration, diagnostics, the
executor, ``main()``.

Parameters are declared from a table of :class:`Param` rows (name, default, unit and description,
range), with descriptors whose ranges rclpy enforces both at start-up (a parameter file holding an
out-of-range value makes the node refuse to start, naming the parameter) and at ``set_parameters``
(the call fails with the reason).
"""

from __future__ import annotations

import functools
import math
import os
import struct
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from uv_common import cdr, config
from uv_common.frames import yaw_from_quaternion
from uv_common.status import Status
from uv_common.transforms import stamp_to_sec

RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
RELIABLE_1 = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
SENSOR = qos_profile_sensor_data

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


class ParameterError(ValueError):
    """A parameter value that cannot be used; the message names the node, the parameter and why."""


@dataclass(frozen=True)
class Param:
    """One declared parameter: default, description with unit, inclusive range (None = any),
    the allowed strings of an enumeration, and whether an empty string is a value (else it is
    refused: an empty required path is "not set").
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    allow_empty: bool = False

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable for this parameter, or None."""
        if isinstance(self.default, str):
            if not isinstance(value, str):
                return f'expected a string, got {value!r}'
            if self.choices is not None and value not in self.choices:
                return f'{value!r} is not one of {", ".join(self.choices)}'
            if not value and not self.allow_empty:
                return 'required (an empty string is not a value)'
            return None
        if _float_list(self.default):
            if not isinstance(value, (list, tuple)) or len(value) != len(self.default) or \
                    not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                            for v in value):
                shown = list(value) if isinstance(value, (list, tuple)) else value
                return f'expected {len(self.default)} finite numbers, got {shown!r}'
            return None
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f'expected true or false, got {value!r}'
        if isinstance(self.default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f'expected a number, got {value!r}'
            if isinstance(self.default, int) and not isinstance(value, int):
                return f'expected an integer, got {value!r}'
            if self.low is not None and not (value >= self.low):
                return f'{value!r} is below the minimum {self.low:g}'
            if self.high is not None and not (value <= self.high):
                return f'{value!r} is above the maximum {self.high:g}'
        return None


def _float_list(default: Any) -> bool:
    """True for the default of a float-array parameter (a mount's offsets or angles)."""
    return isinstance(default, (list, tuple)) and bool(default) and all(isinstance(v, float) for v in default)


#: A check across parameters: the values by name → a reason they do not fit together, or None.
Constraint = Callable[[dict[str, Any]], 'str | None']


def builds(factory: Callable[[dict[str, Any]], object]) -> Constraint:
    """A constraint: the values must build ``factory(values)`` (its ValueError is the reason)."""
    def check(values: dict[str, Any]) -> str | None:
        try:
            factory(values)
        except ValueError as exc:
            return str(exc)
        return None
    return check


def _descriptor(p: Param) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=p.description, read_only=p.read_only)
    if p.choices is not None:
        desc.additional_constraints = f'one of: {", ".join(p.choices)}'
    if p.low is not None and p.high is not None and not isinstance(p.default, bool):
        if isinstance(p.default, int):
            desc.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high), step=0)]
        elif isinstance(p.default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(p.low),
                                                            to_value=float(p.high), step=0.0)]
    return desc


def _as_float(param: Any, table: dict[str, Param]) -> Any:
    """An integer given for a float parameter (``-p passing_distance_m:=3``) as that float; integers
    for a float array (``-p radar_mount_xyz:=[0,0,0]``) as floats.
    """
    from rclpy.parameter import Parameter
    p = table.get(param.name)
    if p is not None and isinstance(p.default, float) and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if p is not None and _float_list(p.default) and param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in param.value])
    return param


def declare_parameters(node: Node, table: Sequence[Param], constraints: Sequence[Constraint] = ()) -> None:
    """Declare every row of ``table`` with a descriptor, and keep them valid.

    At start-up (parameter files, ``-p``, overrides) and at every ``set_parameters`` a value is
    checked against its row (type, range, choices, empty string) and ``constraints`` against the
    values together; a bad start-up value raises :class:`ParameterError`, a bad runtime change
    is refused with the reason.  An integer for a float parameter is taken as that float.
    """
    rows = {p.name: p for p in table}
    overrides = getattr(node, '_parameter_overrides', {})
    for name, value in list(overrides.items()):
        overrides[name] = _as_float(value, rows)
    for p in table:
        try:
            node.declare_parameter(p.name, p.default, _descriptor(p))
        except Exception as exc:  # noqa: BLE001 - rclpy's type and range errors, as one line
            raise ParameterError(f'parameter {p.name}: {exc}') from None
        reason = p.problem(node.get_parameter(p.name).value)
        if reason is not None:
            raise ParameterError(f'parameter {p.name}: {reason}')
    values = parameter_values(node, table)
    for check in constraints:
        reason = check(values)
        if reason is not None:
            raise ParameterError(f'parameters: {reason}')
    node.add_pre_set_parameters_callback(lambda params: [_as_float(q, rows) for q in params])
    node.add_on_set_parameters_callback(lambda params: _validate(node, rows, constraints, params))


def _validate(node: Node, rows: dict[str, Param], constraints: Sequence[Constraint],
              params: list[Any]) -> Any:
    """The on-set-parameters check: every changed value, then the constraints on the new set."""
    from rcl_interfaces.msg import SetParametersResult
    values = {name: node.get_parameter(name).value for name in rows}
    for q in params:
        if q.name in rows:
            reason = rows[q.name].problem(q.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=f'{q.name}: {reason}')
            values[q.name] = q.value
    for check in constraints:
        reason = check(values)
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
    return SetParametersResult(successful=True)


def param_rows(cls: type, *, skip: Sequence[str] = (), **renamed_defaults: Any) -> list[Param]:
    """The parameter rows of a config dataclass's :func:`uv_common.config.setting` fields (the one
    home of their defaults, units and ranges); ``skip`` leaves some out, keyword arguments give
    a node's own default for a field (written once, there).
    """
    rows = []
    for name, default, s in config.settings(cls):
        if name in skip:
            continue
        default = renamed_defaults.get(name, default)
        rows.append(Param(name, list(default) if isinstance(default, tuple) else default, s.description,
                          s.low, s.high, read_only=s.read_only, choices=s.choices, allow_empty=s.allow_empty))
    return rows


def parameter_values(node: Node, table: Sequence[Param]) -> dict[str, Any]:
    """Current values of the parameters of ``table``."""
    return {p.name: node.get_parameter(p.name).value for p in table}


def status(node: Node, level: bytes, message: str, **values: Any) -> DiagnosticStatus:
    """A DiagnosticStatus named ``<node>: <message key>`` with key/value pairs."""
    st = DiagnosticStatus(level=level, name=node.get_name(), message=message,
                          hardware_id=node.get_fully_qualified_name())
    st.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
    return st


def typed_status(node: Node, st: Status) -> DiagnosticStatus:
    """The DiagnosticStatus of a node's typed status (:mod:`uv_common.status`)."""
    msg = DiagnosticStatus(level=bytes([int(st.level)]), name=node.get_name(), message=st.message,
                           hardware_id=node.get_fully_qualified_name())
    msg.values = [KeyValue(key=k, value=v) for k, v in st.to_key_values()]
    return msg


def diagnostic_array(node: Node, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """A DiagnosticArray stamped with the node's clock."""
    arr = DiagnosticArray()
    arr.header.stamp = node.get_clock().now().to_msg()
    arr.status = list(statuses)
    return arr


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)


def all_finite(*values: float) -> bool:
    """True when every value is a finite float."""
    return all(math.isfinite(v) for v in values)


@dataclass(frozen=True)
class OdomSample:
    """What nodes read from ``/odom``: time [s], ENU position [m], yaw [rad], surge [m/s] and
    yaw rate [rad/s] in ``base_link``.
    """

    t_s: float
    x: float
    y: float
    z: float
    yaw: float
    surge_mps: float
    yaw_rate_radps: float
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)   # x, y, z, w, unit


def read_odometry(node: Node, msg: Any) -> OdomSample | None:
    """Validate an Odometry — a message, or the bytes of a ``raw=True`` subscription, read by
    :mod:`uv_common.cdr` (2 µs instead of rclpy's 40–80 µs) —: frame ``map``, all finite, a usable
    orientation (an unnormalised quaternion is normalised, with a warning); None, with a
    throttled warning, if not.
    """
    log = node.get_logger()
    if isinstance(msg, (bytes, memoryview)):
        try:
            f = cdr.read_odometry(msg)
        except (ValueError, struct.error) as exc:
            log.warning(f'dropping /odom: not a readable Odometry ({exc})', throttle_duration_sec=5.0)
            return None
        t_s, frame = f.sec + f.nanosec * 1e-9, f.frame_id
        (x, y, z, qx, qy, qz, qw), surge, yaw_rate = f.pose, f.twist[0], f.twist[5]
    else:
        p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        t_s, frame = stamp_to_sec(msg.header.stamp), msg.header.frame_id
        x, y, z, qx, qy, qz, qw = p.x, p.y, p.z, q.x, q.y, q.z, q.w
        surge, yaw_rate = tw.linear.x, tw.angular.z
    if frame != 'map':
        log.warning(f'dropping /odom: frame "{frame}", want "map"', throttle_duration_sec=5.0)
        return None
    if not all_finite(x, y, z, qx, qy, qz, qw, surge, yaw_rate):
        log.warning('dropping /odom: non-finite position, orientation or twist', throttle_duration_sec=5.0)
        return None
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm < 1e-6:
        log.warning('dropping /odom: zero quaternion', throttle_duration_sec=5.0)
        return None
    if abs(norm - 1.0) > 1e-3:
        log.warning(f'/odom quaternion has norm {norm:.4g}: normalised', throttle_duration_sec=5.0)
    k = 1.0 / norm if abs(norm - 1.0) > 1e-9 else 1.0      # a unit quaternion is used as it is
    unit = (qx * k, qy * k, qz * k, qw * k)
    return OdomSample(t_s, x, y, z, yaw_from_quaternion(*unit), surge, yaw_rate, unit)


MAX_HOLD_NS = 500_000_000      # a polled message stamped at most this far after the node's clock waits


def _stamp_ns(data: bytes) -> int:
    """Header stamp [ns] of a serialised message; an unreadable one counts as old (its reader drops it)."""
    try:
        return cdr.header_stamp_ns(data)
    except (ValueError, struct.error):
        return -1


class PolledInput:
    """A subscription the node reads when it needs the data, not on every message.

    No callback is registered with the executor, so a message does not wake the node: the node
    takes what has arrived (oldest first, up to the QoS history depth) at the moments it computes —
    a control tick, a scan.  At 50 Hz ``/odom`` that is 50 wake-ups a second less per node, about
    1 % of a core each in this rclpy (``bench/bench_cpu.py``).  The subscription is the node's own
    (``ros2 topic info`` lists it); :meth:`GuardedNode.destroy_node` destroys it.  Its history keeps
    ``depth`` messages (4 s of 50 Hz /odom by default): more than arrive between two looks.
    """

    def __init__(self, node: Node, msg_type: Any, topic: str, qos: QoSProfile, raw: bool = False,
                 depth: int = 200) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.type_support import check_is_valid_msg_type
        check_is_valid_msg_type(msg_type)
        self.msg_type, self.raw = msg_type, raw
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, qos.depth),
                         reliability=qos.reliability, durability=qos.durability)
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self._held: list[Any] = []

    def take_all(self, until_ns: int | None = None) -> list[Any]:
        """Every message received since the last call, oldest first (bytes when ``raw``).

        With ``until_ns`` [ns] (under sim time: the node's clock) messages stamped later — by up to
        :data:`MAX_HOLD_NS`, the clock owner's lead over this node — stay for the next call: the
        node looks at the world as of its own time, as it would have with a callback per message
        (raw inputs only; their header stamp is read from the bytes).  Messages farther ahead (a
        clock that went back, a bag played again) are not held: the node's own checks see them.
        """
        with self.handle:
            while (got := self.handle.take_message(self.msg_type, self.raw)) is not None:
                self._held.append(got[0])
        if until_ns is None or not self.raw:
            out, self._held = self._held, []
            return out
        n = 0
        while n < len(self._held) and not 0 < _stamp_ns(self._held[n]) - until_ns <= MAX_HOLD_NS:
            n += 1
        out, self._held = self._held[:n], self._held[n:]
        return out

    def destroy(self) -> None:
        """Release the subscription (idempotent)."""
        self.handle.destroy_when_not_in_use()


class GuardedNode(Node):
    """A Node whose callbacks cannot take the process down.

    A subscription, timer or parameter callback that raises is logged at ERROR with its traceback
    (throttled), counted in :attr:`callback_errors` (nodes report it in ``/diagnostics``), and the
    node keeps spinning.
    """

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self.callback_errors = 0
        self.polled_inputs: list[PolledInput] = []
        super().__init__(node_name, **kwargs)

    def create_polled_input(self, msg_type: Any, topic: str, qos: QoSProfile, raw: bool = False,
                            depth: int = 200) -> PolledInput:
        """A :class:`PolledInput` of this node."""
        sub = PolledInput(self, msg_type, topic, qos, raw, depth)
        self.polled_inputs.append(sub)
        return sub

    def polled_until_ns(self) -> int | None:
        """Under sim time the node's clock [ns] (a polled input keeps what is stamped later), else None."""
        clock = self.get_clock()
        return clock.now().nanoseconds if clock.ros_time_is_active else None

    def destroy_node(self) -> None:
        """As Node's, polled inputs too."""
        while self.polled_inputs:
            self.polled_inputs.pop().destroy()
        super().destroy_node()

    def guard(self, callback: Callable[..., Any]) -> Callable[..., Any]:
        """``callback`` wrapped so that an exception is logged and counted, not raised."""
        name = getattr(callback, '__name__', 'callback')

        @functools.wraps(callback)
        def guarded(*args: Any) -> Any:
            try:
                return callback(*args)
            except Exception:  # noqa: BLE001 - the point: log, count, go on
                self.callback_errors += 1
                self.get_logger().error(
                    f'{name} raised (error {self.callback_errors}); the node keeps running:\n'
                    f'{traceback.format_exc()}', throttle_duration_sec=5.0)
                return None
        return guarded

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[..., Any],
                            qos_profile: Any, **kwargs: Any) -> Any:
        """As Node's, with the callback guarded."""
        return super().create_subscription(msg_type, topic, self.guard(callback), qos_profile, **kwargs)

    def create_timer(self, timer_period_sec: float, callback: Callable[..., Any], *args: Any,
                     **kwargs: Any) -> Any:
        """As Node's, with the callback guarded."""
        return super().create_timer(timer_period_sec, self.guard(callback), *args, **kwargs)

    def add_post_set_parameters_callback(self, callback: Callable[..., Any]) -> None:
        """As Node's, with the callback guarded."""
        super().add_post_set_parameters_callback(self.guard(callback))


def _try_shutdown() -> None:
    """``rclpy.try_shutdown``, quiet when Ctrl-C's handler shut the context down in between."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    try:
        rclpy.try_shutdown()
    except _rclpy.RCLError:      # "rcl_shutdown already called": nothing left to do
        pass


def spin_main(factory: Callable[..., Node], args: list[str] | None = None,
              fatal: tuple[type[BaseException], ...] = (), name: str = 'uv_navigation') -> int:
    """The ``main()`` of every node: init, build, spin until Ctrl-C or shutdown, clean up.

    Whatever stops the node being built (a parameter error, an exception in ``fatal``, rclpy's own
    errors such as a params file that does not parse) is logged as one line under the node's
    ``name`` and gives exit code 2; no traceback reaches the user.
    """
    logger = rclpy.logging.get_logger(name)
    try:
        rclpy.init(args=args)
        node = factory()
    except (KeyboardInterrupt, ExternalShutdownException):
        _try_shutdown()
        return 0
    except (ParameterError, *fatal) as exc:
        logger.fatal(str(exc))
        _try_shutdown()
        return 2
    except Exception as exc:  # noqa: BLE001 - rclpy's own (a params file that does not parse...)
        logger.fatal(f'cannot start: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ""}')
        _try_shutdown()
        return 2
    executor = make_executor()
    executor.add_node(node)
    try:
        # EventsExecutor.spin() busy-waits (a whole core) in this rclpy; spin_once with a timeout
        # idles at 0 % and runs timers and subscriptions on time (bench/bench_cpu.py).
        while rclpy.ok():
            executor.spin_once(timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        _try_shutdown()
    return 0


def exit_with(code: int) -> None:
    """sys.exit for console_scripts wrappers."""
    sys.exit(code)


def make_executor(context: Any = None) -> Any:
    """Rclpy's EventsExecutor (much less overhead per callback) when ``UV_EXECUTOR`` is not
    ``single``, else the SingleThreadedExecutor; for in-process runs and tests.
    """
    from rclpy.executors import SingleThreadedExecutor
    if os.environ.get('UV_EXECUTOR', 'events') == 'single':
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)
