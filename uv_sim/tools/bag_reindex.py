"""``bag_reindex BAG_DIR``: rebuild a rosbag2 bag whose recording was killed, as ``ros2 bag reindex``.

A recorder killed with SIGKILL (or a power loss) leaves no ``metadata.yaml`` and, in MCAP, a file
without summary and footer, possibly ending in a torn record; in sqlite3, a database with a hot
journal.  ``bag_record`` puts its data on disk about once a second (:meth:`uv_sim.tools.bag.BagWriter.flush`),
so what it wrote up to then is there.  This tool reads it the way it is (MCAP: record by record from
the start, chunks included, up to the first incomplete or damaged record; sqlite3: the committed
rows, after sqlite rolls the hot journal back) and writes a complete bag of the same storage in
its place: storage file, summary, ``metadata.yaml``.  Exit code 0 when done, 2 with one line when
the folder holds nothing it can read.

The files rebuilt are the bag's own: a bag whose ``metadata.yaml`` reads as a complete bag is left
as it is (exit 0, "complete already"), and refused (exit 2, nothing changed) when the folder also
holds a storage file its metadata does not list (a stray copy, another recording): merging it
would add its messages to the bag.  A bag with a ``metadata.yaml`` that does not read is rebuilt
from the files it lists, strays left alone and named; one without is rebuilt from every storage
file, except that two files with the same bytes (a copy) are refused.

MCAP is read with the ``mcap`` library's :class:`~mcap.stream_reader.StreamReader`: records in file
order, chunks decompressed and their CRCs checked, a record longer than the file refused, and a
record cut by the end of the file never handed out (the read runs into the end: ``EndOfFile``, or
``struct.error`` in a cut length field; every cut of a test file checked).  What it does not do,
kept here in a few lines: its ``make_reader``/``iter_messages`` need the summary and footer that a
killed recording never wrote (hence the stream reader, stopped at the data section's end), and it
keeps no byte positions, so where the readable part ends (and how many bytes of the tail are lost,
:attr:`ReindexReport.lost_bytes`) is the file position after each complete record.
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import sqlite3
import struct
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import EndOfFile
from mcap.records import Channel, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg

from uv_sim.tools.bag import STORAGES, BagError, read_messages, storage_files, typestore

MCAP_MAGIC = b'\x89MCAP0\r\n'
SECTION = '=' * 80 + '\n'


@dataclass
class ReindexReport:
    """What was recovered."""

    storage: str
    messages: int = 0
    topics: dict[str, int] = field(default_factory=dict)   # topic -> messages
    lost_bytes: int = 0              # MCAP: bytes after the last complete record (the torn tail)
    problem: str = ''                # why reading stopped before the end of the file, if it did
    complete: bool = False           # the bag read complete already: nothing was rewritten
    strays: list[str] = field(default_factory=list)   # storage files not in metadata.yaml, left alone

    def summary(self) -> str:
        """One line."""
        if self.complete:
            return (f'complete already: {self.messages} messages on {len(self.topics)} topics '
                    f'({self.storage}); nothing changed')
        tail = f'; stopped early: {self.problem}' if self.problem else ''
        strays = f'; left alone, not in its metadata.yaml: {", ".join(self.strays)}' if self.strays else ''
        return (f'{self.messages} messages on {len(self.topics)} topics recovered ({self.storage})'
                f'{tail}{strays}')


@dataclass(frozen=True)
class _Conn:
    """A topic as found in the storage."""

    topic: str
    msgtype: str
    encoding: str            # 'ros2msg' / 'ros2idl'
    msgdef: str
    digest: str
    qos: str                 # offered_qos_profiles as stored (YAML text)
    serialization_format: str = 'cdr'


def type_hash(msgtype: str, msgdef: str) -> str:
    """RIHS01 hash of ``msgtype``: from the Jazzy type store, else from its recorded definition."""
    store = typestore()
    if msgtype in store.fielddefs:
        return store.hash_rihs01(msgtype)
    try:
        own = get_typestore(Stores.EMPTY)
        sections = msgdef.split(SECTION)
        types = get_types_from_msg(sections[0], msgtype)
        for sec in sections[1:]:
            head, _, body = sec.partition('\n')
            name = head.removeprefix('MSG: ').strip()
            if name.count('/') == 1:
                pkg, _, typ = name.partition('/')
                name = f'{pkg}/msg/{typ}'
            types.update(get_types_from_msg(body, name))
        own.register(types)
        return own.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - an unparsable definition still leaves the messages readable
        return 'RIHS01_' + '0' * 64


# ---------------------------------------------------------------- MCAP, with the mcap library


class _McapScan:
    """Schemas, channels and messages of an MCAP file read from the start, summary not needed."""

    def __init__(self, path: Path, report: ReindexReport) -> None:
        self.path = path
        self.report = report

    def messages(self, on_channel: Callable[[int, _Conn], None]) -> Iterator[tuple[int, int, bytes]]:
        """(channel id, log time [ns], data) in file order; ``on_channel`` sees each channel first.

        Raises:
            BagError: the file does not start with the MCAP magic.
        """
        size = self.path.stat().st_size
        schemas: dict[int, Schema] = {}
        with self.path.open('rb') as f:
            if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagError(f'{self.path}: not an MCAP file (bad magic)')
            f.seek(0)
            records = StreamReader(f, validate_crcs=True, record_size_limit=size).records
            end = len(MCAP_MAGIC)               # the end of the last complete record read
            try:
                for rec in records:
                    if isinstance(rec, (DataEnd, Footer)):
                        end = size              # the summary follows: nothing of it is needed
                        break
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        schema = schemas.get(rec.schema_id)
                        if schema is not None and schema.name:
                            msgdef = schema.data.decode()
                            on_channel(rec.id, _Conn(rec.topic, schema.name, schema.encoding or 'ros2msg', msgdef,
                                                     type_hash(schema.name, msgdef),
                                                     rec.metadata.get('offered_qos_profiles', ''),
                                                     rec.message_encoding))
                    elif isinstance(rec, Message):
                        yield rec.channel_id, rec.log_time, rec.data
                    end = f.tell()              # after a chunk's records: the end of the chunk
            except (EndOfFile, struct.error):
                pass                            # the torn tail (a read ran into the end): measured below
            except Exception as exc:  # noqa: BLE001 - a damaged record (CRC, compression, lengths) ends the scan
                self.report.problem = f'record at byte {end}: {type(exc).__name__}: {exc}'
        self.report.lost_bytes = size - end
        if end < size and not self.report.problem:
            self.report.problem = f'{size - end} bytes of an incomplete record at the end'


# ---------------------------------------------------------------- sqlite3


def _sqlite_messages(path: Path, on_channel: Callable[[int, _Conn], None],
                     report: ReindexReport) -> Iterator[tuple[int, int, bytes]]:
    """(topic id, timestamp [ns], data) of the committed rows; opening read-write rolls back a
    hot journal left by a killed writer.
    """
    try:
        con = sqlite3.connect(f'file:{path}?mode=rw', uri=True)
    except sqlite3.Error as exc:
        raise BagError(f'{path}: cannot open the database: {exc}') from exc
    try:
        cur = con.cursor()
        defs = {}
        if cur.execute("SELECT name FROM sqlite_master WHERE type='table' AND name='message_definitions'").fetchone():
            defs = {t: (enc, d, h) for t, enc, d, h in cur.execute(
                'SELECT topic_type, encoding, encoded_message_definition, type_description_hash '
                'FROM message_definitions')}
        cols = [r[1] for r in cur.execute('PRAGMA table_info(topics)')]
        has_hash = 'type_description_hash' in cols
        rows = cur.execute('SELECT id, name, type, serialization_format, offered_qos_profiles' +
                           (', type_description_hash' if has_hash else '') + ' FROM topics').fetchall()
        for row in rows:
            tid, topic, msgtype, fmt, qos = row[:5]
            enc, msgdef, digest = defs.get(msgtype, ('ros2msg', '', ''))
            if not msgdef and msgtype in typestore().fielddefs:
                msgdef = typestore().generate_msgdef(msgtype, ros_version=2)[0]
            digest = (row[5] if has_hash else '') or digest or type_hash(msgtype, msgdef)
            on_channel(tid, _Conn(topic, msgtype, enc or 'ros2msg', msgdef, digest, qos or '', fmt))
        for tid, stamp, data in con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id'):
            yield tid, stamp, bytes(data)
    except sqlite3.DatabaseError as exc:
        report.problem = f'database: {exc}'
        if not report.messages:
            raise BagError(f'{path}: damaged database: {exc}') from exc
    finally:
        con.close()


# ---------------------------------------------------------------- what belongs to the bag


def _listed_names(bag_dir: Path) -> set[str] | None:
    """The storage file names ``metadata.yaml`` lists, or None (no metadata.yaml, or unreadable)."""
    import yaml
    try:
        info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        return {Path(str(x)).name for x in info['relative_file_paths']}
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def _complete_bag(bag_dir: Path, files: list[Path]) -> ReindexReport | None:
    """The report of a bag that reads complete as it is (nothing to rebuild), or None.

    Raises:
        BagError: it is complete, and the folder holds storage files its metadata does not list.
    """
    listed = _listed_names(bag_dir)
    if listed is None:
        return None
    report = ReindexReport('mcap' if all(f.suffix == '.mcap' for f in files if f.name in listed)
                           else 'sqlite3', complete=True)
    try:
        for m in read_messages(bag_dir):
            report.messages += 1
            report.topics[m.topic] = report.topics.get(m.topic, 0) + 1
    except BagError:
        return None                          # damaged: rebuilt from the files it lists
    strays = [f.name for f in files if f.name not in listed]
    if strays:
        raise BagError(f'{bag_dir}: a complete bag ({report.messages} messages in '
                       f'{", ".join(sorted(listed))}); not merging {", ".join(strays)}, which its '
                       f'metadata.yaml does not list (move it to a folder of its own to reindex it); '
                       f'nothing changed')
    return report


def _refuse_copies(bag_dir: Path, files: list[Path]) -> None:
    """Refuse storage files with the same bytes: merging a copy would write every message twice."""
    seen: dict[tuple[int, str], Path] = {}
    by_size: dict[int, list[Path]] = {}
    for f in files:
        by_size.setdefault(f.stat().st_size, []).append(f)
    for size, same in by_size.items():
        if len(same) < 2:
            continue
        for f in same:
            digest = hashlib.sha256()
            with f.open('rb') as fh:
                while chunk := fh.read(1 << 20):
                    digest.update(chunk)
            key = (size, digest.hexdigest())
            if key in seen:
                raise BagError(f'{bag_dir}: {f.name} is a copy of {seen[key].name} (the same bytes); '
                               f'merging them would write every message twice: remove one; nothing changed')
            seen[key] = f


# ---------------------------------------------------------------- the rebuild


def reindex(bag_dir: str | Path) -> ReindexReport:
    """Rebuild ``bag_dir`` (storage file(s) and ``metadata.yaml``) from its storage files.

    A bag that reads complete is left as it is (:attr:`ReindexReport.complete`); files its
    ``metadata.yaml`` does not list are never merged (:attr:`ReindexReport.strays`).

    Raises:
        BagError: no such folder, no storage file, nothing readable in it; a complete bag beside a
            stray storage file, or two files with the same bytes (then nothing is changed).
    """
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir}: no such bag folder')
    files = storage_files(bag_dir)
    if not files:
        raise BagError(f'{bag_dir}: no .mcap or .db3 file to reindex')
    if (complete := _complete_bag(bag_dir, files)) is not None:
        return complete
    listed = _listed_names(bag_dir)
    strays = [f.name for f in files if listed is not None and f.name not in listed]
    files = [f for f in files if f.name not in strays]
    if not files:
        raise BagError(f'{bag_dir}: none of the files its metadata.yaml lists is there '
                       f'({", ".join(sorted(listed or []))}); not merging {", ".join(strays)} into it (remove '
                       f'metadata.yaml to rebuild the bag from them)')
    _refuse_copies(bag_dir, files)
    kinds = {p.suffix for p in files}
    if len(kinds) > 1:
        raise BagError(f'{bag_dir}: both .mcap and .db3 files; keep one storage')
    storage = 'mcap' if kinds == {'.mcap'} else 'sqlite3'
    out_name = f'{bag_dir.name}{".mcap" if storage == "mcap" else ".db3"}'
    if out_name in strays:
        raise BagError(f'{bag_dir}: {out_name} is not in its metadata.yaml, and the rebuilt bag would '
                       f'replace it; move it away first')
    report = ReindexReport(storage, strays=strays)
    tmp_root = Path(tempfile.mkdtemp(prefix=f'.{bag_dir.name}.reindex-', dir=bag_dir.parent))
    out = tmp_root / bag_dir.name
    try:
        writer = Writer(out, version=9, storage_plugin=STORAGES[storage])
        writer.open()
        for f in files:
            conns: dict[int, object] = {}
            topics: dict[int, str] = {}

            def on_channel(cid: int, c: _Conn, conns=conns, topics=topics) -> None:
                if cid in conns:
                    return
                existing = next((x for x in writer.connections
                                 if x.topic == c.topic and x.msgtype == c.msgtype), None)
                conns[cid] = existing or writer.add_connection(
                    c.topic, c.msgtype, msgdef=c.msgdef, rihs01=c.digest,
                    serialization_format=c.serialization_format, offered_qos_profiles=parse_qos(c.qos))
                topics[cid] = c.topic

            source = _McapScan(f, report).messages(on_channel) if storage == 'mcap' \
                else _sqlite_messages(f, on_channel, report)
            for cid, stamp, data in source:
                if cid not in conns:
                    continue                     # a message of a channel never declared
                writer.write(conns[cid], stamp, data)
                report.messages += 1
                report.topics[topics[cid]] = report.topics.get(topics[cid], 0) + 1
        if not writer.connections:
            raise BagError(f'{bag_dir}: nothing readable in {", ".join(f.name for f in files)}'
                           + (f' ({report.problem})' if report.problem else ''))
        for c in writer.connections:
            report.topics.setdefault(c.topic, 0)
        writer.close()
        for f in files:
            f.unlink()
            for extra in (f.with_name(f.name + '-journal'), f.with_name(f.name + '-wal'),
                          f.with_name(f.name + '-shm')):
                extra.unlink(missing_ok=True)
        for p in out.iterdir():
            p.replace(bag_dir / p.name)
    except BagError:
        raise
    except OSError as exc:
        raise BagError(f'{bag_dir}: cannot write the rebuilt bag: {exc}') from exc
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return report


def main(argv: list[str] | None = None) -> None:
    """``bag_reindex BAG_DIR``: print one line; exit 0, or 2 when the bag cannot be rebuilt."""
    ap = argparse.ArgumentParser(prog='bag_reindex', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', help='bag folder (holding the .mcap or .db3 file)')
    args = ap.parse_args(argv)
    try:
        report = reindex(args.bag)
    except BagError as exc:
        print(f'bag_reindex: {exc}', file=sys.stderr)
        sys.exit(2)
    print(f'bag_reindex: {args.bag}: {report.summary()}', file=sys.stderr)
    sys.exit(0)


if __name__ == '__main__':
    main()
