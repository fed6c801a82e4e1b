"""Inputs that wait for odometry to reach their stamp (the pattern of tf2's message filter).

The mapper holds each scan, the planner each costmap, until the odometry has caught up with the
message's stamp, so that it is used at the pose of that instant and the result depends on the
stamps, not on arrival order.  A message stamped more than ``max_wait_s`` ahead of the odometry is
not waited for: it comes out at once, marked as not caught up (clocks that disagree, a stamp 0 or
far in the future).  No rclpy here.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

T = TypeVar('T')


class StampQueue(Generic[T]):
    """A FIFO of stamped items released once odometry reaches their stamps, bounded in items
    (``max_len``) and, with ``size_of`` (an item's size [bytes]), in bytes (``max_bytes``): the
    oldest items go first (the newest is always kept).
    """

    def __init__(self, max_len: int, max_wait_s: float = math.inf, max_bytes: float = math.inf,
                 size_of: Callable[[T], int] | None = None) -> None:
        self.max_len = max_len
        self.max_wait_s = max_wait_s
        self.max_bytes = max_bytes
        self.size_of = size_of
        self.bytes = 0                    # total size of the queued items [bytes]
        self.items: deque[tuple[float, T]] = deque()

    def __len__(self) -> int:
        return len(self.items)

    def push(self, stamp_s: float, item: T) -> tuple[float, T] | None:
        """Queue ``item`` stamped ``stamp_s`` [s]; the oldest item when the queue overflows
        (with a byte bound use :meth:`push_all`: more than one may go).
        """
        evicted = self.push_all(stamp_s, item)
        return evicted[0] if evicted else None

    def push_all(self, stamp_s: float, item: T) -> list[tuple[float, T]]:
        """Queue ``item`` stamped ``stamp_s`` [s]; the oldest items the bounds evict, in order."""
        self.items.append((stamp_s, item))
        self.bytes += self._size(item)
        evicted = []
        while len(self.items) > 1 and (len(self.items) > self.max_len or self.bytes > self.max_bytes):
            evicted.append(self._popleft())
        return evicted

    def _size(self, item: T) -> int:
        return 0 if self.size_of is None else self.size_of(item)

    def _popleft(self) -> tuple[float, T]:
        got = self.items.popleft()
        self.bytes -= self._size(got[1])
        return got

    def keep_newest(self) -> int:
        """Drop all but the newest item (nothing to interpolate yet); how many were dropped."""
        n = max(len(self.items) - 1, 0)
        for _ in range(n):
            self._popleft()
        return n

    def pop_ready(self, latest_s: float | None) -> Iterator[tuple[float, T, bool]]:
        """Pop, in order, the items odometry up to ``latest_s`` [s] releases, as (stamp, item,
        caught_up): caught up when the stamp is not after ``latest_s``; an item stamped more
        than ``max_wait_s`` ahead is released too, not caught up.  The first item still worth
        waiting for stops the release.
        """
        while self.items and latest_s is not None:
            stamp_s = self.items[0][0]
            if latest_s < stamp_s <= latest_s + self.max_wait_s:
                return
            _, item = self._popleft()
            yield stamp_s, item, stamp_s <= latest_s

    def clear(self) -> None:
        """Forget every queued item."""
        self.items.clear()
        self.bytes = 0


class StampGuard:
    """Keeps a stream's stamps on one timeline.

    A stamp more than ``max_jump_s`` after the last accepted one is an outlier and is dropped
    (one odometry message stamped +1e5 s must not latch a node off), unless the next one confirms
    it: two stamps within ``max_jump_s`` of each other on the far side start a new timeline.  A
    stamp before the last accepted one (a bag played again, a simulator restarted) starts a new
    timeline at once.  :meth:`check` says which, so the node can reset what it keeps.
    """

    OK, DROP, RESET = 'ok', 'drop', 'reset'

    def __init__(self, max_jump_s: float) -> None:
        self.max_jump_s = max_jump_s
        self.last_s: float | None = None
        self._outlier_s: float | None = None

    def check(self, t_s: float) -> str:
        """``OK`` (use it), ``DROP`` (an outlier) or ``RESET`` (use it; forget the old timeline)."""
        last = self.last_s
        if last is None or last <= t_s <= last + self.max_jump_s:
            self.last_s, self._outlier_s = t_s, None
            return self.OK
        if t_s < last:
            self.last_s, self._outlier_s = t_s, None
            return self.RESET
        if self._outlier_s is not None and abs(t_s - self._outlier_s) <= self.max_jump_s:
            self.last_s, self._outlier_s = t_s, None
            return self.RESET
        self._outlier_s = t_s
        return self.DROP


class SequenceCount:
    """Messages a subscription never got, from the publisher's sequence numbers.

    The middleware's history (KEEP_LAST, ``depth`` messages) overwrites the oldest message when the
    node does not take them fast enough, and says nothing.  Each message's ``publication_sequence_number``
    (rmw's message info: 1, 2, 3... per publisher) tells how many were sent: between two messages
    seen with their numbers ``a`` and ``b``, ``b - a - 1`` were sent, of which ``unseen`` arrived
    without their number (an executor that passes no message info); the rest were lost.

    Counting starts at the first number seen ``b``.  The ``b - 1`` before it, less those that
    arrived, count too when they are at most ``max_first_gap``: a publisher that started with the
    subscription numbers its first messages from 1, while one that ran long before it (a node
    restarted under a running system) has numbers far beyond what could have been lost since.  A
    number that goes back (a new or restarted publisher) starts counting again without loss.  Only
    meaningful with one publisher: :meth:`reset` when there are more.
    """

    def __init__(self, max_first_gap: int = 0) -> None:
        self.max_first_gap = max_first_gap
        self.last: int | None = None
        self.unseen = 0            # messages that arrived without a number since ``last``
        self.lost = 0

    def delivered(self) -> None:
        """A message arrived without its sequence number."""
        self.unseen += 1

    def seen(self, seq: int | None) -> int:
        """A message arrived with sequence number ``seq`` (None or 0: the middleware gives none);
        how many more are now known lost.
        """
        if not seq:
            self.delivered()
            return 0
        if self.last is None:
            gap = seq - 1 - self.unseen
            gap = gap if gap <= self.max_first_gap else 0
        elif seq <= self.last:            # another or a restarted publisher
            gap = 0
        else:
            gap = seq - self.last - 1 - self.unseen
        gap = max(gap, 0)
        self.last, self.unseen = seq, 0
        self.lost += gap
        return gap

    def reset(self) -> None:
        """Forget the last number (several publishers: their numbers interleave)."""
        self.last, self.unseen, self.max_first_gap = None, 0, 0
