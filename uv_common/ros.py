"""What every node of the package shares: QoS profiles, parameter declaration, diagnostics, the
executor, ``main()``.

Parameters are declared from a table of :class:`Param` rows (name, default, unit and description,
range), with descriptors whose ranges rclpy enforces both at start-up (a parameter file holding an
out-of-range value makes the node refuse to start, naming the parameter) and at ``set_parameters``
(the call fails with the reason).
"""

from __future__ import annotations

import faulthandler
import functools
import math
import os
import signal
import struct
import sys
import threading
import time
import traceback
import warnings
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from uv_common import cdr, odometry, rclpy_take
from uv_common.config import Param, _float_list, param_rows  # noqa: F401 - rc.Param, rc.param_rows for the nodes
from uv_common.odometry import OdomSample
from uv_common.stamp_sync import SequenceCount
from uv_common.status import Status

RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
RELIABLE_1 = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
SENSOR = qos_profile_sensor_data
# The environment of node processes that a test or a fault plan may SIGKILL: DDS over UDP loopback
# only.  Fast DDS's shared-memory transport can leave a topic stalled or broken for the other
# participants when one is killed mid-write (eProsima/Fast-DDS#5469); other RMWs ignore it.
KILLABLE_PROCESS_ENV = {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


class ParameterError(ValueError):
    """A parameter value that cannot be used; the message names the node, the parameter and why."""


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
    stray = undeclared_overrides(node, rows)
    if stray:
        raise ParameterError(f'parameter {stray[0]}: set by a parameter file or -p but {node.get_name()} has no '
                             f'such parameter{_nested_hint(stray[0], rows)}')
    values = parameter_values(node, table)
    for check in constraints:
        reason = check(values)
        if reason is not None:
            raise ParameterError(f'parameters: {reason}')
    node.add_pre_set_parameters_callback(lambda params: [_as_float(q, rows) for q in params])
    node.add_on_set_parameters_callback(lambda params: _validate(node, rows, constraints, params))


def undeclared_overrides(node: Node, rows: dict[str, Param]) -> list[str]:
    """Names a parameter file or ``-p`` set for this node that neither it nor rclpy declares
    (a mapping where a value was meant arrives as ``name.key``): sorted.
    """
    overrides = getattr(node, '_parameter_overrides', {})
    return sorted(n for n in overrides if n not in rows and not node.has_parameter(n)
                  and not n.startswith('qos_overrides.'))


def _nested_hint(name: str, rows: dict[str, Param]) -> str:
    head = name.split('.')[0]
    return f' (a mapping where the value of {head!r} was expected?)' if head in rows else ''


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


def parameter_values(node: Node, table: Sequence[Param]) -> dict[str, Any]:
    """Current values of the parameters of ``table``."""
    return {p.name: node.get_parameter(p.name).value for p in table}


def status(node: Node, level: bytes, message: str, **values: Any) -> DiagnosticStatus:
    """A DiagnosticStatus named ``<node>: <message key>`` with key/value pairs."""
    fault = getattr(node, 'source_fault', None)
    if fault is not None:                   # a second clock or odometry source outranks the rest
        level, message = bytes([max(level[0], ERROR[0])]), f'{fault}; {message}'
    st = DiagnosticStatus(level=level, name=node.get_name(), message=message,
                          hardware_id=node.get_fully_qualified_name())
    st.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
    return st


def typed_status(node: Node, st: Status) -> DiagnosticStatus:
    """The DiagnosticStatus of a node's typed status (:mod:`uv_common.status`)."""
    level, message = int(st.level), st.message
    fault = getattr(node, 'source_fault', None)
    if fault is not None:                   # a second clock or odometry source outranks the rest
        level, message = max(level, int(ERROR[0])), f'{fault}; {message}'
    msg = DiagnosticStatus(level=bytes([level]), name=node.get_name(), message=message,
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


def read_odometry(node: Node, msg: Any) -> OdomSample | None:
    """:func:`uv_common.odometry.read_odometry` warning on the node's logger."""
    return odometry.read_odometry(node.get_logger(), msg)


MAX_HOLD_NS = 500_000_000      # a polled message stamped at most this far after the node's clock waits
MAX_HELD = 1000                # raw messages held for the node's clock: at most this many (or the depth)
MAX_HELD_BYTES = 64 * 2**20    # and at most this much memory [bytes]


def _stamp_ns(data: bytes) -> int:
    """Header stamp [ns] of a serialised message; an unreadable one counts as old (its reader drops it)."""
    try:
        return cdr.header_stamp_ns(data)
    except (ValueError, struct.error):
        return -1


class LocalFeed:
    """A polled input's source in one process: the publisher hands it each message (no DDS hop);
    it keeps the newest ``depth`` (KEEP_LAST, as the middleware's history) and counts those it
    overwrote (:attr:`overwritten`).
    """

    def __init__(self, depth: int) -> None:
        self._kept: deque[Any] = deque(maxlen=depth)
        self.overwritten = 0

    def push(self, msg: Any) -> None:
        """A message published (bytes for a raw input)."""
        if len(self._kept) == self._kept.maxlen:
            self.overwritten += 1
        self._kept.append(msg)

    def take_numbered(self, raw: bool) -> list[tuple[Any, int | None]]:
        """Every message kept since the last call, oldest first (no sequence numbers: None)."""
        out = [(msg, None) for msg in self._kept]
        self._kept.clear()
        return out

    def destroy(self) -> None:
        """Forget what is kept (idempotent)."""
        self._kept.clear()


class PolledInput:
    """A subscription the node reads when it needs the data, not on every message.

    No callback is registered with the executor, so a message does not wake the node: the node
    takes what has arrived (oldest first, up to the QoS history depth) at the moments it computes —
    a control tick, a scan.  At 50 Hz ``/odom`` that is 50 wake-ups a second less per node, about
    1 % of a core each in this rclpy (``bench/bench_cpu.py``).  The subscription is the node's own
    (``ros2 topic info`` lists it); :meth:`GuardedNode.destroy_node` destroys it.  Its history keeps
    ``depth`` messages (4 s of 50 Hz /odom by default): more than arrive between two looks.
    Taking without a callback needs rclpy's private API: :mod:`uv_common.rclpy_take` holds it
    (and falls back to a callback per message on an rclpy it was not written for).

    Bounded: the middleware keeps ``depth`` messages (KEEP_LAST: the oldest overwritten first),
    and the messages held back for the node's clock are at most :data:`MAX_HELD` (or ``depth``) and
    :data:`MAX_HELD_BYTES` (the oldest dropped first).  :attr:`lost` counts both: what the history
    overwrote (from the publisher's sequence numbers, :class:`~uv_common.stamp_sync.SequenceCount`,
    while there is one publisher) and what the hold dropped.
    """

    def __init__(self, node: Node, msg_type: Any, topic: str, qos: QoSProfile, raw: bool = False,
                 depth: int = 200) -> None:
        self.msg_type, self.raw, self.topic = msg_type, raw, topic
        self.depth = max(depth, qos.depth)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                         reliability=qos.reliability, durability=qos.durability)
        self.source = rclpy_take.make_take(node, msg_type, topic, qos, raw)
        self.sequence = SequenceCount()          # taken soon after it is made: counted from the first
        self._node = node
        self._held: list[Any] = []
        self.dropped_held = 0          # held messages dropped for the bound

    @property
    def lost(self) -> int:
        """Messages this input never gave the node: overwritten in the history, or dropped from the hold."""
        return self.sequence.lost + self.dropped_held + getattr(self.source, 'overwritten', 0)

    @property
    def local(self) -> bool:
        """Fed by its publisher in this process (:meth:`feed_locally`), not by DDS."""
        return isinstance(self.source, LocalFeed)

    def feed_locally(self) -> Callable[[Any], None]:
        """In one process (``run_scenario``): from now on the messages come from the publisher, which
        calls the returned function with each one (the bytes, for a raw input), instead of through
        DDS; the DDS subscription is destroyed (``ros2 topic info`` no longer lists it).  The
        messages, their order and the hold for the node's clock are as they were.
        """
        self.source.destroy()
        self.source = LocalFeed(self.depth)
        return self.source.push

    def take_all(self, until_ns: int | None = None) -> list[Any]:
        """Every message received since the last call, oldest first (bytes when ``raw``).

        With ``until_ns`` [ns] (under sim time: the node's clock) messages stamped later — by up to
        :data:`MAX_HOLD_NS`, the clock owner's lead over this node — stay for the next call: the
        node looks at the world as of its own time, as it would have with a callback per message
        (raw inputs only; their header stamp is read from the bytes).  Messages farther ahead (a
        clock that went back, a bag played again) are not held: the node's own checks see them.
        """
        got = self.source.take_numbered(self.raw)
        if got:
            if self.local:                      # one publisher, in this process; no numbers
                self._held.extend(msg for msg, _ in got)
            else:
                if self._node.count_publishers(self.topic) > 1:
                    self.sequence.reset()
                for msg, seq in got:
                    self.sequence.seen(seq)
                    self._held.append(msg)
            self._bound_held()
        if until_ns is None or not self.raw:
            out, self._held = self._held, []
            return out
        n = 0
        while n < len(self._held) and not 0 < _stamp_ns(self._held[n]) - until_ns <= MAX_HOLD_NS:
            n += 1
        out, self._held = self._held[:n], self._held[n:]
        return out

    def _bound_held(self) -> None:
        """Drop the oldest held messages beyond :data:`MAX_HELD` (or ``depth``) or :data:`MAX_HELD_BYTES`."""
        n = max(len(self._held) - max(self.depth, MAX_HELD), 0)
        if self.raw:
            size = sum(len(m) for m in self._held[n:])
            while n < len(self._held) - 1 and size > MAX_HELD_BYTES:
                size -= len(self._held[n])
                n += 1
        if n:
            del self._held[:n]
            self.dropped_held += n

    def destroy(self) -> None:
        """Release the subscription (idempotent)."""
        self.source.destroy()


def destroy_actions(node: Node) -> None:
    """Destroy the node's action servers and clients: ``Node.destroy_node`` leaves them, and while
    they hold the node's handle the node stays alive (and in the ROS graph) after it.
    """
    from rclpy.action import ActionClient, ActionServer
    for w in [w for w in node.waitables if isinstance(w, (ActionClient, ActionServer))]:
        w.destroy()


class GuardedNode(Node):
    """A Node whose callbacks cannot take the process down.

    A subscription, timer or parameter callback that raises is logged at ERROR with its traceback
    (throttled), counted in :attr:`callback_errors` (nodes report it in ``/diagnostics``), and the
    node keeps spinning.
    """

    #: Topics that must have one publisher in a running system (a second simulator or clock owner on
    #: the domain makes time go back and forth); checked once a second of wall time.  Tools that
    #: publish these themselves (bag_play) set it empty.
    SINGLE_SOURCES: tuple[str, ...] = ('/clock', '/odom')

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self.callback_errors = 0
        self.interrupted = False           # a callback saw Ctrl-C (or the context go down): stop spinning
        self.polled_inputs: list[PolledInput] = []
        self.source_fault: str | None = None
        super().__init__(node_name, **kwargs)
        if self.SINGLE_SOURCES:
            from rclpy.clock import Clock, ClockType
            self.create_timer(1.0, self.check_single_sources, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def check_single_sources(self) -> None:
        """Say once, at ERROR, when a topic of :attr:`SINGLE_SOURCES` has more than one publisher;
        :func:`typed_status` then reports it in ``/diagnostics`` until it is gone.
        """
        fault = None
        for topic in self.SINGLE_SOURCES:
            infos = self.get_publishers_info_by_topic(topic)
            if len(infos) > 1:
                who = ', '.join(sorted({f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos}))
                fault = f'{len(infos)} publishers of {topic} ({who}): a second simulator or clock owner on this domain?'
                break
        if fault is not None and fault != self.source_fault:
            self.get_logger().error(fault)
        elif fault is None and self.source_fault is not None:
            self.get_logger().info(f'one publisher again: {self.source_fault.split(" (")[0]} resolved')
        self.source_fault = fault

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
        """As Node's, polled inputs and action servers and clients too."""
        while self.polled_inputs:
            self.polled_inputs.pop().destroy()
        destroy_actions(self)
        super().destroy_node()

    def guard(self, callback: Callable[..., Any]) -> Callable[..., Any]:
        """``callback`` wrapped so that an exception is logged and counted, not raised.

        Ctrl-C: rclpy's handler shuts the context down, then Python raises KeyboardInterrupt in
        whatever callback runs.  Escaping, it would make the EventsExecutor log a FATAL line; a
        publish after the shutdown raises "context is invalid" (and logging it, too, fails on
        ``/rosout``).  So an interrupt, or any exception once the context is down, ends the
        callback quietly and sets :attr:`interrupted`; :func:`spin_main` then stops spinning.
        """
        name = getattr(callback, '__name__', 'callback')

        @functools.wraps(callback)
        def guarded(*args: Any) -> Any:
            try:
                return callback(*args)
            except KeyboardInterrupt:
                self.interrupted = True
                return None
            except Exception as exc:  # noqa: BLE001 - the point: log, count, go on
                # shutting down (nothing to tell, nowhere to publish), or a Ctrl-C inside a compiled
                # (numba) call, which comes back as a SystemError caused by the KeyboardInterrupt
                if not self.context.ok() or isinstance(exc, SystemError) and (
                        isinstance(exc.__cause__, KeyboardInterrupt) or isinstance(exc.__context__, KeyboardInterrupt)):
                    self.interrupted = True
                    return None
                self._count_error(name)
                return None
        return guarded

    def _count_error(self, name: str) -> None:
        """Count and log (throttled, with the traceback) a callback that raised."""
        self.callback_errors += 1
        self.get_logger().error(f'{name} raised (error {self.callback_errors}); the node keeps running:\n'
                                f'{traceback.format_exc()}', throttle_duration_sec=5.0)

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


class ClockDriver:
    """Sets the ROS clocks of nodes in this process to the time owner's time directly.

    In one process (``run_scenario``) the simulator owns time; instead of each node taking
    ``/clock`` (a message, an executor event and a TimeSource callback per node per tick) the
    simulator calls :meth:`set` once per tick and every driven node's clock reads that time at
    once.  A driven node's TimeSource is detached from ``/clock`` (its clocks stay on ROS time), so
    ``/clock`` is still published for whatever else listens (a recorder, ``ros2 topic echo``) but
    no driven node takes it.  Timers on a driven clock fire as they would on ``/clock``: rcl wakes
    them on the clock's time jump.  A driven clock's ``now()`` returns the Time :meth:`set` made
    (the value rcl holds, without asking it: a node reads its clock several times per callback).

    Reaching a node's TimeSource needs rclpy's private ``Node._time_source`` (rclpy 7.x); a node
    without one is refused (ValueError), so the caller keeps ``/clock`` for it.
    """

    def __init__(self) -> None:
        self.clocks: list[Any] = []
        self.time = _ros_time(0)

    def drive(self, node: Node) -> None:
        """From now on ``node``'s ROS clocks follow :meth:`set`, not ``/clock``.

        Raises:
            ValueError: the node has no TimeSource with ROS time active (not ``use_sim_time``).
        """
        source = getattr(node, '_time_source', None)
        clocks = getattr(source, '_associated_clocks', None)
        if source is None or clocks is None or not source.ros_time_is_active:
            raise ValueError(f'{node.get_name()}: no TimeSource on sim time to drive')
        source.detach_node()                       # its /clock subscription gone; clocks stay on ROS time
        for clock in clocks:
            if clock not in self.clocks:
                self.clocks.append(clock)
                clock.set_ros_time_override(self.time)
                clock.now = self.now               # what rcl now holds, as a Time, without asking it

    def now(self) -> Any:
        """The time last set (an ``rclpy.time.Time`` on ROS time)."""
        return self.time

    @property
    def now_ns(self) -> int:
        """The time last set [ns]."""
        return self.time.nanoseconds

    def set(self, now_ns: int) -> None:
        """Every driven clock to ``now_ns`` [ns] (its timers due by then become ready)."""
        self.time = t = _ros_time(now_ns)
        for clock in self.clocks:
            clock.set_ros_time_override(t)


def _ros_time(ns: int) -> Any:
    from rclpy.clock_type import ClockType
    from rclpy.time import Time
    return Time(nanoseconds=ns, clock_type=ClockType.ROS_TIME)


def _try_shutdown() -> None:
    """``rclpy.try_shutdown``, quiet when Ctrl-C's handler shut the context down in between."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    try:
        rclpy.try_shutdown()
    except _rclpy.RCLError:      # "rcl_shutdown already called": nothing left to do
        pass


def route_warnings(logger: Any) -> None:
    """Python warnings (numpy's ``RuntimeWarning: invalid value``...) as one WARN line of the node's
    log, each place once, instead of a file/line/source dump on stderr.
    """
    def show(message: Any, category: type, filename: str, lineno: int, file: Any = None, line: Any = None) -> None:
        logger.warning(f'{category.__name__} in {Path(filename).name}:{lineno}: {message}')
    warnings.showwarning = show


class SlowStartNotice:
    """One INFO line when a node is still being built ``after_s`` [s of wall time] into its start-up
    while numba compiles a kernel (a first start on a fresh install compiles them, up to a minute).

    Only a real compile says so (numba's ``numba:compile`` event; loading from the cache is no
    compile): a start-up that a loaded machine merely slows says nothing, so a bad parameter
    stays the one FATAL line.
    """

    TEXT = ('still starting: compiling the numba kernels (a first start on a fresh install compiles '
            'them, up to a minute; later starts load them from the cache in seconds)')

    def __init__(self, logger: Any, after_s: float = 1.0) -> None:
        self.logger, self.after_s = logger, after_s
        self.t0_s = time.monotonic()
        self.said = self.stopped = False
        self._timer: threading.Timer | None = None
        self._listener: Any = None
        self._lock = threading.Lock()

    def start(self) -> None:
        """Listen for numba's compiles from now on (nothing without numba)."""
        try:
            from numba.core import event
        except ImportError:
            return
        notice = self

        class Compiles(event.Listener):
            def on_start(self, ev: Any) -> None:
                notice._compiling()

            def on_end(self, ev: Any) -> None:
                pass

        self._listener = Compiles()
        event.register('numba:compile', self._listener)

    def _compiling(self) -> None:
        with self._lock:
            if self.stopped or self.said or self._timer is not None:
                return
            self._timer = threading.Timer(max(self.after_s - (time.monotonic() - self.t0_s), 0.0), self._say)
            self._timer.daemon = True
            self._timer.start()

    def _say(self) -> None:
        with self._lock:
            if self.stopped or self.said:
                return
            self.said = True
        self.logger.info(self.TEXT)

    def stop(self) -> None:
        """The node is built (or failed): no notice from now on."""
        with self._lock:
            self.stopped = True
            if self._timer is not None:
                self._timer.cancel()
        if self._listener is not None:
            from numba.core import event
            event.unregister('numba:compile', self._listener)
            self._listener = None


def spin_main(factory: Callable[..., Node], args: list[str] | None = None,
              fatal: tuple[type[BaseException], ...] = (), name: str = 'uv_navigation') -> int:
    """The ``main()`` of every node: init, build, spin until Ctrl-C or shutdown, clean up.

    Whatever stops the node being built (a parameter error, an exception in ``fatal``, rclpy's own
    errors such as a params file that does not parse) is logged as one line under the node's
    ``name`` and gives exit code 2; no traceback reaches the user.
    """
    logger = rclpy.logging.get_logger(name)
    route_warnings(logger)
    _Interrupt.install()
    slow = SlowStartNotice(logger)     # a first start on a fresh install compiles for up to a minute
    slow.start()
    try:
        rclpy.init(args=args)
        node = factory()
    except (KeyboardInterrupt, ExternalShutdownException):
        _tear_down(None, None)
        return 0
    except (ParameterError, *fatal) as exc:
        if _Interrupt.seen:                # Ctrl-C shut the context down under the constructor
            _tear_down(None, None)
            return 0
        logger.fatal(str(exc))
        _try_shutdown()
        return 2
    except Exception as exc:  # noqa: BLE001 - rclpy's own (a params file that does not parse...)
        if _Interrupt.seen:
            _tear_down(None, None)
            return 0
        logger.fatal(f'cannot start: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ""}')
        _try_shutdown()
        return 2
    finally:
        slow.stop()
    executor, code = None, 0
    try:
        executor = make_executor()
        executor.add_node(node)
        _Interrupt.spinning = True
        # EventsExecutor.spin() busy-waits (a whole core) in this rclpy; spin_once with a timeout
        # idles at 0 % and runs timers and subscriptions on time (bench/bench_cpu.py).
        while rclpy.ok() and not _Interrupt.seen and not getattr(node, 'interrupted', False):
            executor.spin_once(timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - the executor torn down under it by Ctrl-C, or a real fault
        if rclpy.ok() and not _Interrupt.seen:
            logger.fatal(f'executor stopped: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ""}')
            code = 1
    finally:
        _tear_down(executor, node)
    return code


class _Interrupt:
    """Ctrl-C as :func:`spin_main` takes it: while the node is being built, KeyboardInterrupt (a
    first start may compile for a minute); while it spins, only a flag — rclpy's own handler
    (installed by ``rclpy.init``, calling this one after it) has shut the context down and woken
    the executor, so the loop ends by itself, and no KeyboardInterrupt lands in a callback (where
    the EventsExecutor would log it as a FATAL "Exception in 'timers' callback").  After the first,
    Ctrl-C is ignored: a second one while the first unwinds cannot raise again.
    """

    spinning = False
    seen = False

    @classmethod
    def install(cls) -> None:
        """Take SIGINT (main thread only)."""
        cls.spinning = cls.seen = False
        try:
            signal.signal(signal.SIGINT, cls.handle)
        except (ValueError, OSError):      # not the main thread: leave the handlers alone
            pass

    @classmethod
    def handle(cls, signum: int, frame: Any) -> None:
        """The SIGINT handler.  While building, an interrupt that would land in a destructor (numba's
        compiler frees objects all the time; Python would print "Exception ignored in ... __del__"
        with a traceback and carry on) is sent again a moment later instead.
        """
        cls.seen = True
        if not cls.spinning and _in_destructor(frame):
            threading.Timer(0.01, os.kill, (os.getpid(), signal.SIGINT)).start()
            return
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if not cls.spinning:
            raise KeyboardInterrupt


def _in_destructor(frame: Any, depth: int = 4) -> bool:
    """Whether ``frame`` or its next callers (``depth`` frames) run where an exception cannot
    propagate: a ``__del__``, a weakref callback, or llvmlite (its destructors and the ctypes
    callbacks numba's compiler is called back through).
    """
    for _ in range(depth):
        if frame is None:
            return False
        code = frame.f_code
        if code.co_name in ('__del__', 'cb', '_remove') or f'{os.sep}llvmlite{os.sep}' in code.co_filename:
            return True
        frame = frame.f_back
    return False


TEARDOWN_LIMIT_S = 10.0       # the teardown of a node process ends by then [s of wall time]


def _tear_down(executor: Any, node: Node | None) -> None:
    """Shut the executor down, destroy the node, shut rclpy down: quietly, and deaf to a second
    Ctrl-C (which would otherwise raise KeyboardInterrupt in the middle of it: a traceback).
    """
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except (ValueError, OSError):      # not the main thread: nothing to silence
        pass
    # Fast DDS can spin for ever destroying a participant while one of its listener threads waits
    # for the GIL this thread holds (seen once in 16 double Ctrl-Cs): past TEARDOWN_LIMIT_S the
    # process ends (exit 1) from faulthandler's own thread, which needs no GIL.
    with open(os.devnull, 'w') as devnull:
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S, exit=True, file=devnull)
        steps = [getattr(executor, 'shutdown', None), getattr(node, 'destroy_node', None), _try_shutdown]
        for step in filter(None, steps):
            try:
                step()
            except BaseException:  # noqa: BLE001, S110 - tearing down after Ctrl-C: nothing left to tell
                pass
        faulthandler.cancel_dump_traceback_later()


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
