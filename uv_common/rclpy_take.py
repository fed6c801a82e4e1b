"""The one place that uses rclpy's private API: a subscription the node takes messages from when it
wants them, with no callback for the executor to wake (:class:`uv_common.ros.PolledInput`).

rclpy has no public way to take messages without a callback.  Its executors do it through the C
extension's ``Subscription`` object; so does :class:`PrivateTake`, with exactly these private
names (``test_rclpy_take.py`` exercises each, so an rclpy that changes them fails that test by name):

- ``rclpy.impl.implementation_singleton.rclpy_implementation.Subscription(node_handle, msg_type,
  topic, c_qos_profile)``, created inside ``with node.handle:`` (as ``Node.create_subscription`` does);
- its ``take_message(msg_type, raw)`` -> ``(message, info)`` or None, inside ``with handle:``, where
  ``info['publication_sequence_number']`` numbers the publisher's messages (the count of what the
  middleware's history overwrote: :class:`uv_common.stamp_sync.SequenceCount`);
- ``rclpy.subscription.Subscription.handle``: that object of a subscription the executor serves
  (:func:`drain`);
- its ``destroy_when_not_in_use()``.

Written against rclpy 7.1.x (ROS 2 Jazzy), :data:`SUPPORTED`.  Another rclpy, or one without those
names, gets :class:`CallbackTake` instead, with a warning: a public subscription whose callback
keeps the messages, the same messages in the same order, at the cost of one executor wake-up each.
"""

from __future__ import annotations

from collections import deque
from functools import lru_cache
from typing import Any

from uv_common.library_versions import first_missing, installed_version, unsupported

#: rclpy versions (major, minor) this module's private calls were written against: Jazzy's.
SUPPORTED = ((7, 1),)
PRIVATE_NAMES = ('Subscription', 'Subscription.take_message', 'Subscription.destroy_when_not_in_use',
                 'Subscription.__enter__', 'Subscription.__exit__')


def rclpy_version() -> tuple[int, ...] | None:
    """The installed rclpy's version, or None when its distribution says none."""
    return installed_version('rclpy')


@lru_cache(maxsize=1)
def private_api_problem() -> str | None:
    """Why the private take cannot be used with this rclpy (version outside :data:`SUPPORTED`, or a
    private name missing), or None.
    """
    version = rclpy_version()
    if (why := unsupported('rclpy', version, SUPPORTED)) is not None:
        return why
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    if (name := first_missing(_rclpy, PRIVATE_NAMES)) is not None:
        return f'rclpy {".".join(map(str, version))} has no rclpy_implementation.{name}'
    return None


class PrivateTake:
    """Messages taken from the middleware on request through rclpy's private ``Subscription``."""

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: Any) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.type_support import check_is_valid_msg_type
        check_is_valid_msg_type(msg_type)              # also loads its type support, as rclpy does
        self.msg_type = msg_type
        with node.handle:
            self._handle = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())

    def take_all(self, raw: bool) -> list[Any]:
        """Every message waiting, oldest first (bytes when ``raw``)."""
        return [msg for msg, _ in self.take_numbered(raw)]

    def take_numbered(self, raw: bool) -> list[tuple[Any, int | None]]:
        """Every message waiting, oldest first, with its publication sequence number."""
        return _take_numbered(self._handle, self.msg_type, raw)

    def destroy(self) -> None:
        """Release the subscription (idempotent)."""
        self._handle.destroy_when_not_in_use()


class CallbackTake:
    """The same with rclpy's public API: a subscription whose callback keeps what arrives (up to
    the QoS depth, the oldest dropped first, as the middleware's history would).
    """

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: Any, raw: bool) -> None:
        self._node = node
        self._kept: deque[Any] = deque(maxlen=qos.depth)
        self._sub = node.create_subscription(msg_type, topic, lambda m: self._kept.append(m), qos, raw=raw)

    def take_all(self, raw: bool) -> list[Any]:
        """Every message kept since the last call, oldest first."""
        out = list(self._kept)
        self._kept.clear()
        return out

    def take_numbered(self, raw: bool) -> list[tuple[Any, int | None]]:
        """As :meth:`take_all`, with no sequence numbers (None)."""
        return [(msg, None) for msg in self.take_all(raw)]

    def destroy(self) -> None:
        """Release the subscription (idempotent)."""
        if self._sub is not None:
            self._node.destroy_subscription(self._sub)
            self._sub = None


def _take_numbered(handle: Any, msg_type: Any, raw: bool) -> list[tuple[Any, int | None]]:
    out = []
    with handle:
        while (got := handle.take_message(msg_type, raw)) is not None:
            info = got[1] if isinstance(got[1], dict) else {}
            out.append((got[0], info.get('publication_sequence_number')))
    return out


def drain(subscription: Any) -> list[tuple[Any, int | None]]:
    """The messages waiting in a callback subscription's history, taken now (oldest first, with
    their publication sequence numbers), so that the executor does not deliver them; [] on an
    rclpy without the private take (:func:`private_api_problem`).

    The EventsExecutor passes no message info to a callback: a callback that drains what waited
    behind its message learns the numbers (so the losses) and empties the history before it overflows.
    """
    if private_api_problem() is not None:
        return []
    return _take_numbered(subscription.handle, subscription.msg_type, bool(subscription.raw))


def make_take(node: Any, msg_type: Any, topic: str, qos: Any, raw: bool) -> PrivateTake | CallbackTake:
    """:class:`PrivateTake` where this rclpy has what it uses, else :class:`CallbackTake` and a
    warning on the node's logger naming why.
    """
    problem = private_api_problem()
    if problem is None:
        return PrivateTake(node, msg_type, topic, qos)
    node.get_logger().warning(f'{topic}: taking messages with a callback per message ({problem}; '
                              'uv_common/rclpy_take.py was written for it)', once=True)
    return CallbackTake(node, msg_type, topic, qos, raw)
