"""The one place that uses rosbags' private storage objects: putting what a ``rosbags.rosbag2.Writer``
wrote so far on disk, so that a killed recording keeps it (:meth:`uv_sim.tools.bag.BagWriter.flush`).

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

import os
from typing import Any

from uv_common.library_versions import first_missing, installed_version, unsupported

#: rosbags versions (major, minor) whose storage objects this module was written against.
SUPPORTED = ((0, 11),)
#: The private names used, per storage.
PRIVATE_NAMES = {'mcap': ('chunk.bio.tell', 'close_chunk', 'bio.flush', 'bio.fileno'),
                 'sqlite3': ('conn.commit',)}


def rosbags_version() -> tuple[int, ...] | None:
    """The installed rosbags's version, or None when its distribution says none."""
    return installed_version('rosbags')


def problem(writer: Any, storage: str) -> str | None:
    """Why :func:`flush` cannot put an open ``writer``'s data on disk with this rosbags (a version
    outside :data:`SUPPORTED`, or a private name missing), or None.
    """
    version = rosbags_version()
    if (why := unsupported('rosbags', version, SUPPORTED)) is not None:
        return why
    store = getattr(writer, 'storage', None)
    if store is None:
        return 'the rosbags Writer has no open storage (Writer.storage)'
    if (name := first_missing(store, PRIVATE_NAMES[storage])) is not None:
        return f'rosbags {".".join(map(str, version))}: its {storage} storage has no {name}'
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
