"""rosbag2 bags with ``rosbags``: writing raw messages with their QoS, reading them back (no rclpy).

Bags are rosbag2 version 9 (what Jazzy's ``ros2 bag`` writes), MCAP or sqlite3, with message
definitions from the Jazzy type store, so ``ros2 bag info/play`` on a Jazzy machine read them.
QoS is kept per topic as rosbag2 keeps it (``offered_qos_profiles``), so latched topics replay
latched.

A recording survives being killed (SIGKILL, power loss): :meth:`BagWriter.flush`, called about once
a second, closes the pending MCAP chunk and hands it to the disk, or commits the sqlite3
transaction; ``bag_reindex`` (:mod:`uv_sim.tools.bag_reindex`) then rebuilds the bag from what is on disk.
A storage that fails while recording (a full disk, a file-size limit, a folder made read-only)
ends the recording with one :class:`BagWriteError` naming the path, the reason and what was kept.
"""

from __future__ import annotations

import errno
import os
import shutil
import sqlite3
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from uv_sim.tools import bag_flush

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


@lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy type store (built once; :func:`known_type` adds installed packages to it)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _share_dirs(package: str) -> list[Path]:
    """Where an installed message package's ``share/<package>`` may be: the ament prefixes, this
    interpreter's prefix (a venv where ``scripts/build_msgs.sh`` installed it).
    """
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p] + [sys.prefix]
    return [Path(p) / 'share' / package for p in prefixes]


def known_type(msgtype: str) -> str | None:
    """Make ``msgtype`` (``pkg/msg/Type``) known to :func:`typestore`: a Jazzy type is, another is
    read from its installed package's ``msg/*.msg`` definitions (all of the package's messages, so
    nested ones come too). None when known, else why not.
    """
    store = typestore()
    if msgtype in store.fielddefs:
        return None
    package, _, name = msgtype.partition('/msg/')
    if not name:
        return f'{msgtype} is not a message type (pkg/msg/Type)'
    for share in _share_dirs(package):
        files = sorted((share / 'msg').glob('*.msg'))
        if not files:
            continue
        types: dict = {}
        try:
            for f in files:
                types.update(get_types_from_msg(f.read_text(), f'{package}/msg/{f.stem}'))
            store.register(types)
        except Exception as exc:                     # noqa: BLE001 - rosbags' parser raises several kinds
            return f'{msgtype}: the definitions in {share / "msg"} do not parse: {exc}'
        return None if msgtype in store.fielddefs else f'{msgtype} is not among {share / "msg"}'
    return f'{msgtype}: no definition found (share/{package}/msg in AMENT_PREFIX_PATH or {sys.prefix})'


class BagError(Exception):
    """A bag cannot be written or read."""


class BagTypeError(BagError):
    """A topic's type has no definition the bag can store (the topic is left out, the bag goes on)."""


class BagWriteError(BagError):
    """The storage failed while recording; the message says what was kept and how to read it."""


def _reason(exc: BaseException) -> str:
    """Why a write failed, in words: the OS's text and errno name, or sqlite's message."""
    if isinstance(exc, OSError) and exc.errno is not None:
        return f'{exc.strerror or exc} ({errno.errorcode.get(exc.errno, exc.errno)})'
    name = getattr(exc, 'sqlite_errorname', '')      # sqlite3.Error, Python 3.11 on
    return f'{exc or type(exc).__name__}' + (f' ({name})' if name else '')


def _folder_state(path: Path) -> str:
    """What is wrong with the bag folder as the OS sees it now ('' when nothing shows)."""
    try:
        if not os.access(path, os.W_OK):
            return 'the folder is not writable'
        if os.statvfs(path).f_bavail == 0:
            return 'its disk is full'
    except OSError as exc:
        return f'the folder is gone ({exc.strerror})'
    return ''


#: What a failing storage raises: the OS (ENOSPC, EFBIG, EROFS, EACCES, EIO), sqlite (full, read-only).
STORAGE_ERRORS = (OSError, sqlite3.Error)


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
    """Writes serialized messages as they arrive; ``close()`` leaves a complete bag.

    Every ``flush_period_s`` of wall time (checked at each write, and whenever :meth:`flush` is
    called) what was written reaches the disk, so a killed recording loses at most that much;
    ``flush_period_s=0`` leaves it to ``close()``.
    """

    def __init__(self, path: str | Path, storage: str = 'mcap', overwrite: bool = False,
                 flush_period_s: float = 1.0) -> None:
        path = Path(path)
        if storage not in STORAGES:
            raise BagError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        if path.exists():
            if not overwrite:
                raise BagError(f'{path} exists already (set overwrite to replace it)')
            if not (path / 'metadata.yaml').is_file() and not storage_files(path):
                raise BagError(f'{path} exists and is not a bag: not replacing it')
        self.path = path
        self.storage = storage
        self.flush_period_s = flush_period_s
        try:
            if path.exists():
                shutil.rmtree(path)
            self._writer: Writer | None = Writer(path, version=9, storage_plugin=STORAGES[storage])
            self._writer.open()
        except STORAGE_ERRORS as exc:
            shutil.rmtree(path, ignore_errors=True)    # what Writer.open made of it: no half bag left
            raise BagError(f'{path}: cannot create the bag: {_reason(exc)}') from exc
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self._last_flush = time.monotonic()
        self._unflushed = 0
        #: Messages known to be on disk (at the last flush) [count].
        self.on_disk = 0
        #: Why writing stopped ('' while it works): the one line of :class:`BagWriteError`.
        self.failed = ''
        #: Why :meth:`flush` cannot put data on disk with this rosbags ('' when it can).
        self.flush_problem = bag_flush.problem(self._writer, storage) or ''

    def add_topic(self, topic: str, msgtype: str, qos: TopicQos) -> None:
        """Register a topic (``pkg/msg/Type``) with the QoS it is offered with.

        Raises:
            BagTypeError: the type has no definition here (the topic is not recorded).
            BagWriteError: the storage failed, or had failed before.
        """
        if topic in self._connections:
            return
        writer = self._live()
        unknown = known_type(msgtype)
        if unknown:
            raise BagTypeError(unknown)
        try:
            self._connections[topic] = writer.add_connection(
                topic, msgtype, typestore=typestore(), offered_qos_profiles=[qos.to_rosbags()])
        except STORAGE_ERRORS as exc:
            raise self._failure(exc) from None
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message received at ``stamp_ns``.

        Raises:
            BagWriteError: the storage failed (the writer is then closed as far as it can be).
        """
        writer = self._live()
        try:
            writer.write(self._connections[topic], stamp_ns, data)
        except STORAGE_ERRORS as exc:
            raise self._failure(exc) from None
        self.counts[topic] += 1
        self._unflushed += 1
        if self.flush_period_s > 0 and time.monotonic() - self._last_flush >= self.flush_period_s:
            self.flush()

    def flush(self) -> None:
        """Put everything written so far on disk: close the pending MCAP chunk (with its message
        index) and sync the file, or commit the sqlite3 transaction (:mod:`uv_sim.tools.bag_flush`, the
        one user of rosbags' private storage objects).  Does nothing where :attr:`flush_problem`
        says why it cannot.

        Raises:
            BagWriteError: the storage failed.
        """
        self._last_flush = time.monotonic()
        if self._writer is None or not self._unflushed or self.flush_problem:
            return
        try:
            bag_flush.flush(self._writer, self.storage)
        except STORAGE_ERRORS as exc:
            raise self._failure(exc) from None
        self._unflushed = 0
        self.on_disk = sum(self.counts.values())

    def close(self) -> None:
        """Finish the bag (metadata.yaml included); safe to call twice.

        Raises:
            BagWriteError: the storage or metadata.yaml could not be written.
        """
        if self._writer is not None:
            try:
                self._writer.close()
            except STORAGE_ERRORS as exc:
                raise self._failure(exc) from None
            self._writer = None
            self.on_disk = sum(self.counts.values())

    def _live(self) -> Writer:
        """The open rosbags writer; raises BagWriteError once it failed or was closed."""
        if self._writer is None:
            raise BagWriteError(self.failed or f'{self.path}: the bag is closed')
        return self._writer

    def _failure(self, exc: BaseException) -> BagWriteError:
        """Close what can be closed after ``exc`` and say, in :attr:`failed`, what was kept."""
        writer, self._writer = self._writer, None
        storage_complete = writer is not None and writer.storage is None   # only metadata.yaml failed
        if writer is not None and writer.storage is not None:
            try:
                writer.abort()                       # the file descriptor or connection, no more
            except STORAGE_ERRORS:
                pass                                 # the same failure again: nothing more to keep
        where = getattr(exc, 'filename', None) or self.path
        why = '; '.join(x for x in (_reason(exc), _folder_state(self.path)) if x)
        total = sum(self.counts.values())
        if storage_complete:
            kept = f'all {total} messages are in the storage file, but metadata.yaml is missing'
        elif self.flush_problem:
            kept = 'what rosbags had put on disk is kept (perhaps nothing)'
        elif self.on_disk:
            kept = f'the first {self.on_disk} of {total} messages (up to the last flush) are kept on disk'
        else:
            kept = ''
        advice = (f'{kept}: run bag_reindex {self.path} (once it is writable again) to read them' if kept
                  else f'none of the {total} messages recorded had reached the disk')
        self.failed = f'{where}: recording stopped: {why}; {advice}'
        return BagWriteError(self.failed)


@dataclass(frozen=True)
class BagMessage:
    """One message of a bag: topic, type, receive time [ns], CDR bytes."""

    topic: str
    msgtype: str
    stamp_ns: int
    data: bytes


def storage_files(path: Path) -> list[Path]:
    """The storage files (``*.mcap``, ``*.db3``) of a bag folder, by name."""
    return sorted(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3') and p.is_file())


def check_bag_dir(path: str | Path) -> Path:
    """``path`` as a Path if it looks like a readable bag folder.

    Raises:
        BagError: it does not exist, is not a folder, or has no ``metadata.yaml`` (then the message
            says whether ``bag_reindex`` can rebuild it).
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag folder')
    if not path.is_dir():
        raise BagError(f'{path}: not a bag (a rosbag2 bag is a folder with metadata.yaml)')
    if not (path / 'metadata.yaml').is_file():
        if storage_files(path):
            raise BagError(f'{path}: no metadata.yaml (was the recording killed?); '
                           f'run: bag_reindex {path}')
        raise BagError(f'{path}: not a bag (no metadata.yaml, no .mcap or .db3 file)')
    return path


def _reader_error(path: Path, exc: Exception) -> BagError:
    text = str(exc) or type(exc).__name__
    hint = ''
    if 'end magic' in text or 'footer' in text.lower():
        hint = f' (was the recording killed?); run: bag_reindex {path}'
    return BagError(f'{path}: cannot read bag: {text}{hint}')


def read_topics(path: str | Path) -> dict[str, tuple[str, TopicQos]]:
    """{topic: (msgtype, QoS)} of a bag.

    Raises:
        BagError: not a bag, or unreadable (one line saying why).
    """
    path = check_bag_dir(path)
    try:
        with Reader(path) as reader:
            return {c.topic: (c.msgtype, TopicQos.from_rosbags(c.ext.offered_qos_profiles))
                    for c in reader.connections}
    except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds; one message
        raise _reader_error(path, exc) from exc


def read_messages(path: str | Path, topics: Sequence[str] = ()) -> Iterator[BagMessage]:
    """Messages of a bag in time order, optionally only ``topics``.

    Raises:
        BagError: not a bag, or a storage file that is damaged (possibly after some messages).
    """
    path = check_bag_dir(path)
    count = 0
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if not topics or c.topic in topics]
            for conn, stamp, data in reader.messages(connections=conns):
                yield BagMessage(conn.topic, conn.msgtype, stamp, bytes(data))
                count += 1
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - damaged storage: rosbags, zstd, struct, sqlite errors
        err = _reader_error(path, exc)
        raise BagError(f'{err} (after {count} messages)') from exc


def deserialize(msg: BagMessage):
    """The rosbags object (attribute access like the ROS message) of a bag message.

    Raises:
        BagTypeError: its type has no definition here.
    """
    unknown = known_type(msg.msgtype)
    if unknown:
        raise BagTypeError(unknown)
    return typestore().deserialize_cdr(msg.data, msg.msgtype)
