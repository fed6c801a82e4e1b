"""``bag_record``: record topics into a rosbag2 bag (MCAP by default, sqlite3 on request).

Raw (serialized) subscriptions, written as they arrive with receive-time stamps from the node clock;
topics are discovered as they appear; each topic's offered QoS goes into the bag's metadata.
SIGINT or SIGTERM closes the bag cleanly, after writing what had already been delivered.
Every ``flush_period_s`` (steady clock) what was recorded is put on disk, so a recorder killed
outright (SIGKILL, power loss) loses at most that much: ``bag_reindex <output>`` rebuilds the bag.
A storage that fails while recording (full disk, file-size limit, folder made read-only) stops the
recording with one ERROR line naming the path, the reason and what was kept (``bag_reindex``
reads it); the executable then exits 2.
"""

from __future__ import annotations

import importlib

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from uv_common import ros as rc
from uv_sim.tools.bag import BagError, BagTypeError, BagWriteError, BagWriter, TopicQos

PARAMS = [
    rc.Param('output', '', 'bag folder to create; required', read_only=True),
    rc.Param('topics', [''], 'topics to record; empty list or [""] = all, discovered as they appear',
             read_only=True),
    rc.Param('storage', 'mcap', 'storage: "mcap" or "sqlite3"', read_only=True),
    rc.Param('overwrite', False, 'replace an existing output folder', read_only=True),
    rc.Param('discovery_period_s', 0.5, 'how often to look for new topics [s]', 0.01, 60.0,
             read_only=True),
    rc.Param('flush_period_s', 1.0, 'how often what was recorded is put on disk (what a killed '
             'recorder can lose) [s]', 0.05, 3600.0, read_only=True),
]


def message_class(msgtype: str):
    """The Python class of ``pkg/msg/Type``."""
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


class BagRecordNode(Node):
    """Subscribes raw to the chosen topics and writes every message to the bag."""

    def __init__(self, **kwargs) -> None:
        super().__init__('bag_record', **kwargs)
        rc.declare_parameters(self, PARAMS)
        p = rc.parameter_values(self, PARAMS)
        if not p['output']:
            raise BagError('parameter output is required')
        self.wanted = {t for t in p['topics'] if t}
        self.writer = BagWriter(p['output'], p['storage'], p['overwrite'], p['flush_period_s'])
        self.subs: dict[str, object] = {}
        # The graph is watched, and the bag flushed, on the steady clock: under sim time a held
        # clock would stop them.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = self.create_timer(p['discovery_period_s'], self.discover, clock=steady)
        self.flush_timer = self.create_timer(p['flush_period_s'], self.flush, clock=steady)
        #: Why recording stopped early ('' while it records): the storage failed.
        self.failed = ''
        self.get_logger().info(f'recording {sorted(self.wanted) or "all topics"} to {p["output"]} '
                               f'({p["storage"]})')
        if self.writer.flush_problem and p['flush_period_s'] > 0:
            self.get_logger().warning(f'cannot put the bag on disk every flush_period_s: '
                                      f'{self.writer.flush_problem}; a killed recording may lose it all')
        self.discover()

    def discover(self) -> None:
        """Subscribe to topics that appeared since the last look."""
        if self.failed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or (self.wanted and topic not in self.wanted):
                continue
            if topic in ('/rosout', '/parameter_events') and not self.wanted:
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            offered = pubs[0].qos_profile
            qos = TopicQos(reliable=offered.reliability == ReliabilityPolicy.RELIABLE,
                           transient_local=offered.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                           depth=max(offered.depth, 1))
            msgtype = types[0]
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f'not recording {topic}: unknown type {msgtype}')
                self.subs[topic] = None
                continue
            try:
                if not self._storing(self.writer.add_topic, topic, msgtype, qos):
                    return
            except BagTypeError as exc:
                self.get_logger().warning(f'not recording {topic}: {exc}')
                self.subs[topic] = None
                continue
            sub_qos = QoSProfile(depth=100, reliability=offered.reliability,
                                 durability=offered.durability)
            self.subs[topic] = self.create_subscription(
                cls, topic, lambda data, t=topic: self.on_message(t, data), sub_qos, raw=True)
            self.get_logger().info(f'recording {topic} [{msgtype}]')

    def on_message(self, topic: str, data: bytes) -> None:
        """Write one serialized message with its receive time."""
        self._storing(self.writer.write, topic, self.get_clock().now().nanoseconds, data)

    def flush(self) -> None:
        """Put what was recorded on disk (the flush timer)."""
        self._storing(self.writer.flush)

    def _storing(self, call, *args) -> bool:
        """``call(*args)`` on the writer unless the storage failed (then, or if it fails now: False)."""
        if self.failed:
            return False                            # e.g. a message queued before the failure
        try:
            call(*args)
        except BagWriteError as exc:
            self.stop(exc)
            return False
        return True

    def stop(self, exc: BagWriteError) -> None:
        """The storage failed: one ERROR line, no more subscriptions or timers."""
        self.failed = str(exc)
        self.get_logger().error(self.failed)
        for sub in self.subs.values():
            if sub is not None:
                self.destroy_subscription(sub)
        self.subs = dict.fromkeys(self.subs)
        self.timer.cancel()
        self.flush_timer.cancel()

    def destroy_node(self) -> None:
        """Close the bag (unless the storage failed already), then the node."""
        if self._storing(self.writer.close):
            self.get_logger().info(f'bag closed: {sum(self.writer.counts.values())} messages')
        super().destroy_node()


def record_main(args: list[str] | None = None, drain_s: float = 0.5) -> int:
    """Record until SIGINT/SIGTERM, then take for up to ``drain_s`` [s] what DDS had already
    delivered (acknowledged messages still queued) and close the bag: 0.  Bad input exits 2 at
    once; a storage that fails while recording (or closing) ends it with one ERROR line: 2.
    The process's main: it returns with SIGINT and SIGTERM ignored (the bag is closed by then).
    """
    import signal
    import time

    import rclpy
    from rclpy.exceptions import InvalidParameterValueException, ParameterUninitializedException
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    stop: list[int] = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = BagRecordNode()
    except (BagError, rc.ParameterError, InvalidParameterValueException, ParameterUninitializedException) as exc:
        rclpy.logging.get_logger('bag_record').fatal(str(exc))
        rclpy.try_shutdown()
        return 2
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: stop.append(s))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop and rclpy.ok() and not node.failed:
            executor.spin_once(timeout_sec=0.1)
        deadline = time.monotonic() + drain_s
        last = -1
        while time.monotonic() < deadline and rclpy.ok() and not node.failed:
            count = sum(node.writer.counts.values())
            if count == last:
                break                               # a quiet 50 ms: nothing more queued
            last = count
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        node.destroy_node()                         # closing the bag: a second Ctrl-C waits for it
        rclpy.try_shutdown()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)      # leaving: a late Ctrl-C must not kill the exit code
    return 2 if node.failed else 0


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation bag_record``."""
    rc.exit_with(record_main(args))
