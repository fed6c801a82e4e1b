"""rosbag2 bags with ``rosbags``: writing raw messages with their QoS, reading them back (no rclpy).

Bags are rosbag2 version 9 (what Jazzy's ``ros2 bag`` writes), MCAP or sqlite3, with message
definitions from the Jazzy type store, so ``ros2 bag info/play`` on a Jazzy machine read them.
QoS is kept per topic as rosbag2 keeps it (``offered_qos_profiles``), so latched topics replay
latched.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


@lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy type store (built once)."""
    return get_typestore(Stores.ROS2_JAZZY)


class BagError(Exception):
    """A bag cannot be written or read."""


@dataclass(frozen=True)
class TopicQos:
    """The QoS a topic was offered with, in plain values."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = 10

    def to_rosbags(self) -> Qos:
        zero = QosTime(0, 0)
        return Qos(QosHistory.KEEP_LAST, self.depth,
                   QosReliability.RELIABLE if self.reliable else QosReliability.BEST_EFFORT,
                   QosDurability.TRANSIENT_LOCAL if self.transient_local else QosDurability.VOLATILE,
                   zero, zero, QosLiveliness.AUTOMATIC, zero, False)

    @classmethod
    def from_rosbags(cls, profiles: Sequence[Qos]) -> TopicQos:
        if not profiles:
            return cls()
        q = profiles[0]
        return cls(reliable=q.reliability != QosReliability.BEST_EFFORT,
                   transient_local=q.durability == QosDurability.TRANSIENT_LOCAL,
                   depth=max(int(q.depth), 1))


class BagWriter:
    """Writes serialized messages as they arrive; ``close()`` leaves a complete bag."""

    def __init__(self, path: str | Path, storage: str = 'mcap', overwrite: bool = False) -> None:
        path = Path(path)
        if storage not in STORAGES:
            raise BagError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        if path.exists():
            if not overwrite:
                raise BagError(f'{path} exists already (set overwrite to replace it)')
            shutil.rmtree(path)
        self.path = path
        self._writer = Writer(path, version=9, storage_plugin=STORAGES[storage])
        self._writer.open()
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    def add_topic(self, topic: str, msgtype: str, qos: TopicQos) -> None:
        """Register a topic (``pkg/msg/Type``) with the QoS it is offered with."""
        if topic in self._connections:
            return
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(), offered_qos_profiles=[qos.to_rosbags()])
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message received at ``stamp_ns``."""
        self._writer.write(self._connections[topic], stamp_ns, data)
        self.counts[topic] += 1

    def close(self) -> None:
        """Finish the bag (metadata.yaml included); safe to call twice."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


@dataclass(frozen=True)
class BagMessage:
    """One message of a bag: topic, type, receive time [ns], CDR bytes."""

    topic: str
    msgtype: str
    stamp_ns: int
    data: bytes


def read_topics(path: str | Path) -> dict[str, tuple[str, TopicQos]]:
    """{topic: (msgtype, QoS)} of a bag."""
    try:
        with Reader(path) as reader:
            return {c.topic: (c.msgtype, TopicQos.from_rosbags(c.ext.offered_qos_profiles))
                    for c in reader.connections}
    except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds; one message
        raise BagError(f'{path}: cannot read bag: {exc}') from exc


def read_messages(path: str | Path, topics: Sequence[str] = ()) -> Iterator[BagMessage]:
    """Messages of a bag in time order, optionally only ``topics``."""
    with Reader(path) as reader:
        conns = [c for c in reader.connections if not topics or c.topic in topics]
        for conn, stamp, data in reader.messages(connections=conns):
            yield BagMessage(conn.topic, conn.msgtype, stamp, bytes(data))


def deserialize(msg: BagMessage):
    """The rosbags object (attribute access like the ROS message) of a bag message."""
    return typestore().deserialize_cdr(msg.data, msg.msgtype)
