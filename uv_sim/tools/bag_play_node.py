"""``bag_play``: publish a rosbag2 bag's messages with their original spacing × ``rate``.

With ``clock`` it publishes ``/clock`` from bag time, as ``ros2 bag play --clock`` does; each topic
is published with the QoS recorded in the bag (latched topics replay latched).  A topic whose
message type this machine lacks is skipped with one warning naming the type, as ``ros2 bag play``
does; when no topic to play has a type installed here, there is nothing to play: one line, exit 2.
The executable exits when the bag has been played (0), and with one line and exit code 2 when the
bag is missing, is not a bag, or turns out damaged while playing.
"""

from __future__ import annotations

import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg

from uv_common import ros as rc
from uv_sim.tools.bag import BagError, read_messages, read_topics
from uv_sim.tools.bag_record_node import message_class

PARAMS = [
    rc.Param('bag', '', 'bag folder to play; required', read_only=True),
    rc.Param('rate', 1.0, 'playback speed factor', 0.001, 1000.0, read_only=True),
    rc.Param('clock', False, 'publish /clock from bag time', read_only=True),
    rc.Param('topics', [''], 'topics to play; empty list or [""] = all', read_only=True),
    rc.Param('start_offset_s', 0.0, 'skip this much of the bag [s]', 0.0, 1e6, read_only=True),
    rc.Param('loop', False, 'start again at the end', read_only=True),
    rc.Param('wait_for_subscribers', 0, 'start playing once the played topics have this many '
             'subscriptions in all; 0 = at once', 0, 1000, read_only=True),
]


class BagPlayNode(Node):
    """Publishes the bag on a steady timer, messages due by wall time × rate."""

    def __init__(self, **kwargs) -> None:
        super().__init__('bag_play', **kwargs)
        rc.declare_parameters(self, PARAMS)
        self.p = p = rc.parameter_values(self, PARAMS)
        if not p['bag']:
            raise BagError('parameter bag is required')
        wanted = [t for t in p['topics'] if t]
        in_bag = read_topics(p['bag'])
        self.topics = {t: v for t, v in in_bag.items() if not wanted or t in wanted}
        self.skipped: dict[str, str] = {}            # topic -> message type this machine lacks
        classes = {}
        for topic, (msgtype, _) in self.topics.items():
            try:
                classes[topic] = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.skipped[topic] = msgtype
        if self.skipped and len(self.skipped) == len(self.topics):
            raise BagError(f'{p["bag"]}: nothing to play: no message type of '
                           f'{"the chosen topics" if wanted else "its topics"} is installed on this '
                           f'machine ({", ".join(f"{t} [{m}]" for t, m in sorted(self.skipped.items()))})')
        if wanted and not self.topics:
            raise BagError(f'{p["bag"]}: none of the topics {wanted} is in the bag '
                           f'(it has {sorted(in_bag)})')
        self.pubs = {}
        for topic, msgtype in self.skipped.items():
            del self.topics[topic]
            self.get_logger().warning(f'skipping {topic}: message type {msgtype} is not '
                                      'installed on this machine')
        for topic, (_, q) in self.topics.items():
            qos = QoSProfile(depth=q.depth,
                             reliability=ReliabilityPolicy.RELIABLE if q.reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if q.transient_local
                             else DurabilityPolicy.VOLATILE)
            self.pubs[topic] = self.create_publisher(classes[topic], topic, qos)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', 10) if p['clock'] else None
        self.done = False
        self.error: str | None = None               # why playing stopped early (damaged bag)
        self.published = 0
        self.loops = 0
        self.started = p['wait_for_subscribers'] == 0
        self.restart()
        self.timer = self.create_timer(0.001, self.tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'playing {len(self.topics)} topics of {p["bag"]} at rate {p["rate"]:g}')

    def wait_for_delivery(self, timeout_s: float) -> None:
        """Give reliable subscribers up to ``timeout_s`` [s] in all to acknowledge what was sent."""
        deadline = time.monotonic() + timeout_s
        for pub in self.pubs.values():
            left = deadline - time.monotonic()
            if left <= 0:
                return
            pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))

    def restart(self) -> None:
        """(Re)open the bag at ``start_offset_s`` (of the bag's first message of the played topics)."""
        self.messages = read_messages(self.p['bag'], list(self.topics))
        self.pending = next(self.messages, None)
        self.t0_bag = None if self.pending is None else self.pending.stamp_ns + int(self.p['start_offset_s'] * 1e9)
        while self.pending is not None and self.pending.stamp_ns < self.t0_bag:
            self.pending = next(self.messages, None)
        self.t0_wall = time.monotonic()

    def tick(self) -> None:
        """Publish every message that is due; a damaged bag stops playing with ``error`` set."""
        if self.done:
            return
        try:
            self._tick()
        except BagError as exc:
            self.error = str(exc)
            self.done = True
            self.get_logger().error(f'stopped after {self.published} messages: {exc}')

    def _tick(self) -> None:
        if not self.started:
            if sum(pub.get_subscription_count() for pub in self.pubs.values()) < self.p['wait_for_subscribers']:
                return
            self.started = True
            self.restart()
        bag_now = self.t0_bag + int((time.monotonic() - self.t0_wall) * self.p['rate'] * 1e9) \
            if self.t0_bag is not None else 0
        if self.clock_pub is not None and self.t0_bag is not None:
            self.clock_pub.publish(ClockMsg(clock=Time(nanoseconds=bag_now).to_msg()))
        while self.pending is not None and self.pending.stamp_ns <= bag_now:
            self.pubs[self.pending.topic].publish(self.pending.data)
            self.published += 1
            self.pending = next(self.messages, None)
        if self.pending is None:
            if self.p['loop'] and self.published:
                self.loops += 1
                self.restart()
            else:
                self.done = True
                self.get_logger().info(f'done: {self.published} messages')


def play_main(args: list[str] | None = None) -> int:
    """Play until the bag ends (0), Ctrl-C (0) or a damaged bag (2); bad input gives 2 at once."""
    from rclpy.exceptions import InvalidParameterValueException, ParameterUninitializedException
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    rclpy.init(args=args)
    try:
        node = BagPlayNode()
    except (BagError, rc.ParameterError, InvalidParameterValueException, ParameterUninitializedException) as exc:
        rclpy.logging.get_logger('bag_play').fatal(str(exc))
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not node.done:
            executor.spin_once(timeout_sec=0.1)
        node.wait_for_delivery(1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 2 if node.error else 0


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation bag_play``."""
    rc.exit_with(play_main(args))
