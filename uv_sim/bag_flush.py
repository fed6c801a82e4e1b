"""The one place that uses rosbags' private storage objects: putting what a ``rosbags.rosbag2.Writer``
wrote so far on disk, so that a killed recording keeps it (:meth:`uv_sim.bag.BagWriter.flush`).

rosbags' Writer has no public flush.  :func:`flush` uses exactly these private names, written
against rosbags 0.11.x (:data:`SUPPORTED`; ``test_bag_flush.py`` exercises each, so a rosbags that
changes them fails that test by name):

- ``Writer.storage``: the storage writer that ``Writer.open()`` made;
- MCAP (``rosbags.rosbag2.storage_mcap.McapWriter``): ``chunk.bio`` (the pending chunk's buffer),
  ``close_chunk()`` (writes the chunk and its message indexes), ``bio`` (the open file);
- sqlite3 (``rosbags.rosbag2.storage_sqlite3.Sqlite3Writer``): ``conn`` (the sqlite3 connection).

With another rosbags, or a storage object without those names, :func:`problem` says why and
:func:`flush` does nothing: the bag is still complete after ``close()``, but a killed recording
keeps only what rosbags itself had put on disk.
"""

from __future__ import annotations

import importlib.metadata
import os
from functools import lru_cache
from typing import Any

#: rosbags versions (major, minor) whose storage objects this module was written against.
SUPPORTED = ((0, 11),)
#: The private names used, per storage.
PRIVATE_NAMES = {'mcap': ('chunk.bio.tell', 'close_chunk', 'bio.flush', 'bio.fileno'),
                 'sqlite3': ('conn.commit',)}


@lru_cache(maxsize=1)
def rosbags_version() -> tuple[int, ...] | None:
    """The installed rosbags's version, or None when its distribution says none."""
    try:
        text = importlib.metadata.version('rosbags')
    except importlib.metadata.PackageNotFoundError:
        return None
    return tuple(int(p) for p in text.split('.') if p.isdigit())


def problem(writer: Any, storage: str) -> str | None:
    """Why :func:`flush` cannot put an open ``writer``'s data on disk with this rosbags (a version
    outside :data:`SUPPORTED`, or a private name missing), or None.
    """
    version = rosbags_version()
    if version is None or version[:2] not in SUPPORTED:
        shown = '.'.join(map(str, version)) if version else 'unknown'
        return f'rosbags {shown} is not one of {", ".join(f"{a}.{b}.x" for a, b in SUPPORTED)}'
    store = getattr(writer, 'storage', None)
    if store is None:
        return 'the rosbags Writer has no open storage (Writer.storage)'
    for dotted in PRIVATE_NAMES[storage]:
        obj = store
        for part in dotted.split('.'):
            obj = getattr(obj, part, None)
            if obj is None:
                return f'rosbags {".".join(map(str, version))}: its {storage} storage has no {dotted}'
    return None


def flush(writer: Any, storage: str) -> None:
    """Put everything ``writer`` (an open ``rosbags.rosbag2.Writer`` of ``storage``, 'mcap' or
    'sqlite3') wrote on disk: close the pending MCAP chunk (with its message index) and sync the
    file, or commit the sqlite3 transaction.  Call only where :func:`problem` said None.
    """
    store = writer.storage
    if storage == 'mcap':
        if store.chunk.bio.tell():
            store.close_chunk()
        store.bio.flush()
        os.fsync(store.bio.fileno())
    else:
        store.conn.commit()
