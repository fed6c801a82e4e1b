"""The adapter around rosbags' private storage objects (:mod:`uv_sim.tools.bag_flush`): a rosbags that
changes what it uses fails here by name, and a flush really puts the data on disk."""

from __future__ import annotations

import pytest
from test_bag_recovery import PROBE, probe_cdr, top_level_records

from uv_sim.tools import bag_flush
from uv_sim.tools.bag import BagWriter, TopicQos


def test_the_installed_rosbags_is_the_one_the_adapter_was_written_for():
    version = bag_flush.rosbags_version()
    assert version is not None and version[:2] in bag_flush.SUPPORTED, (
        f'rosbags {version}: check uv_sim/tools/bag_flush.py against it, then add it to SUPPORTED')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_every_private_name_used_is_there(tmp_path, storage):
    w = BagWriter(tmp_path / storage, storage, flush_period_s=0)
    try:
        store = w._writer.storage
        for dotted in bag_flush.PRIVATE_NAMES[storage]:
            obj = store
            for part in dotted.split('.'):
                assert hasattr(obj, part), f'rosbags {storage} storage: {dotted} is gone ({part})'
                obj = getattr(obj, part)
            assert callable(obj), dotted
        assert bag_flush.problem(w._writer, storage) is None and w.flush_problem == ''
    finally:
        w.close()


def test_a_flush_puts_the_pending_chunk_in_the_file(tmp_path):
    """After flush() the file holds a complete chunk with the messages written so far, read while
    the writer is still open (what a killed recorder leaves)."""
    w = BagWriter(tmp_path / 'b', 'mcap', flush_period_s=0)
    w.add_topic('/probe', PROBE, TopicQos())
    mcap = next((tmp_path / 'b').glob('*.mcap'))
    for i in range(5):
        w.write('/probe', 1_000 + i, probe_cdr(float(i)))
    before = [op for op, _, _ in top_level_records(mcap.read_bytes())]
    w.flush()
    after = [op for op, _, _ in top_level_records(mcap.read_bytes())]
    w.close()
    assert 0x06 not in before and after.count(0x06) == 1


def test_sqlite3_flush_commits(tmp_path):
    import sqlite3
    w = BagWriter(tmp_path / 'b', 'sqlite3', flush_period_s=0)
    w.add_topic('/probe', PROBE, TopicQos())
    for i in range(5):
        w.write('/probe', 1_000 + i, probe_cdr(float(i)))
    db = next((tmp_path / 'b').glob('*.db3'))
    w.flush()
    con = sqlite3.connect(db)                      # another connection sees the committed rows
    try:
        assert con.execute('SELECT COUNT(*) FROM messages').fetchone()[0] == 5
    finally:
        con.close()
        w.close()


def test_an_unsupported_rosbags_leaves_flush_a_no_op_and_says_why(tmp_path, monkeypatch):
    monkeypatch.setattr(bag_flush, 'rosbags_version', lambda: (0, 99, 0))
    w = BagWriter(tmp_path / 'b', 'mcap', flush_period_s=0)
    w.add_topic('/probe', PROBE, TopicQos())
    w.write('/probe', 1_000, probe_cdr(1.0))
    assert 'rosbags 0.99.0 is not one of 0.11.x' in w.flush_problem
    w.flush()                                      # nothing, no error
    w.close()
