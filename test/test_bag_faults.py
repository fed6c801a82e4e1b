"""``bag_record`` when its storage fails while recording: a full disk (a 2 MB tmpfs), a file-size
limit (``RLIMIT_FSIZE``: EFBIG), a disk full before the first flush, the bag folder made read-only
(a read-only bind mount over it), the storage file made immutable (``chattr +i``: EPERM).
Each row: exit 2, one ERROR line naming the path and the reason, no traceback, and what the line
says was kept is there: ``bag_reindex`` (once the storage is writable again) reads the first
messages sent, in order, at least as many as the line says.  The recorder runs as a real process.

Mounting and ``chattr`` need root: those rows are skipped, with the reason, where they are refused.
"""

from __future__ import annotations

import re
import resource
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from test_bag_recovery import tool, tool_env, values

from uv_sim.tools.bag_reindex import reindex

#: Doubles per message: 64 kB messages fill a 2 MB disk within a second.
PAYLOAD = 8000
FSIZE_LIMIT_B = 2 * 1024 * 1024


def _mount(*args: str) -> None:
    done = subprocess.run(['mount', *args], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        pytest.skip(f'mount {" ".join(args)} refused here: {done.stderr.strip() or done.returncode}')


def _chattr(flag: str, path: Path) -> None:
    done = subprocess.run(['chattr', flag, str(path)], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        pytest.skip(f'chattr {flag} refused here: {done.stderr.strip() or done.returncode}')


def _storage_file(bag: Path) -> Path:
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def _umount(path: Path) -> None:
    subprocess.run(['umount', '-l', str(path)], capture_output=True, timeout=30)


@dataclass
class Fault:
    """How the storage is made to fail; ``start`` before the recorder, ``strike`` while it records
    (None: the fault is there from the start), ``release`` before ``bag_reindex``."""

    name: str
    start: Callable[[Path], Path]                  # a fresh folder -> the bag path to record to
    strike: Callable[[Path], None] | None = None
    interrupt: bool = False                        # SIGINT after the strike: closing is what fails
    release: Callable[[Path], None] = lambda _bag: None
    preexec: Callable[[], None] | None = None
    cleanup: Callable[[Path], None] = lambda _tmp: None


def _tmpfs_start(tmp: Path) -> Path:
    (tmp / 'disk').mkdir()
    _mount('-t', 'tmpfs', '-o', 'size=2m', 'tmpfs', str(tmp / 'disk'))
    return tmp / 'disk' / 'bag'


def _full_tmpfs_start(tmp: Path) -> Path:
    bag = _tmpfs_start(tmp)
    with (tmp / 'disk' / 'filler').open('wb') as f:
        try:
            while True:
                f.write(b'\0' * 65536)
                f.flush()
        except OSError:
            pass
    return bag


def _tmpfs_release(bag: Path) -> None:
    _mount('-o', 'remount,size=32m', str(bag.parent))   # room for bag_reindex's rebuilt copy


def _fsize_limit() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (FSIZE_LIMIT_B, FSIZE_LIMIT_B))


def _read_only_strike(bag: Path) -> None:
    _mount('--bind', str(bag), str(bag))
    _mount('-o', 'remount,bind,ro', str(bag))


FAULTS = {
    'disk-full': Fault('disk-full', _tmpfs_start, release=_tmpfs_release,
                       cleanup=lambda tmp: _umount(tmp / 'disk')),
    'file-size-limit': Fault('file-size-limit', lambda tmp: tmp / 'bag', preexec=_fsize_limit),
    'disk-full-at-start': Fault('disk-full-at-start', _full_tmpfs_start, cleanup=lambda tmp: _umount(tmp / 'disk')),
    'folder-read-only': Fault('folder-read-only', lambda tmp: tmp / 'bag', strike=_read_only_strike,
                              interrupt=True, release=_umount, cleanup=lambda tmp: _umount(tmp / 'bag')),
    'file-immutable': Fault('file-immutable', lambda tmp: tmp / 'bag',
                            strike=lambda bag: _chattr('+i', _storage_file(bag)),
                            release=lambda bag: _chattr('-i', _storage_file(bag)),
                            cleanup=lambda tmp: [_chattr('-i', f) for f in (tmp / 'bag').glob('*.*')]),
}

CASES = [  # (fault, storage, words the ERROR line holds besides the path and bag_reindex)
    ('disk-full', 'mcap', ['No space left on device', 'ENOSPC', 'kept on disk']),
    ('disk-full', 'sqlite3', ['database or disk is full', 'SQLITE_FULL', 'disk is full', 'kept on disk']),
    ('file-size-limit', 'mcap', ['File too large', 'EFBIG', 'kept on disk']),
    ('file-size-limit', 'sqlite3', ['disk I/O error', 'SQLITE_IOERR', 'kept on disk']),
    ('disk-full-at-start', 'mcap', ['No space left on device', 'disk is full', 'none of the']),
    ('disk-full-at-start', 'sqlite3', ['cannot create the bag', 'database or disk is full', 'SQLITE_FULL']),
    ('file-immutable', 'mcap', ['Operation not permitted', 'EPERM', 'kept on disk']),
    ('file-immutable', 'sqlite3', ['kept on disk']),
    ('folder-read-only', 'mcap', ['Read-only file system', 'EROFS', 'not writable', 'metadata.yaml is missing']),
    ('folder-read-only', 'sqlite3', ['SQLITE_', 'the folder is not writable', 'kept on disk']),
]


def _kept(line: str) -> int:
    """How many messages the ERROR line says are kept (0: none had reached the disk)."""
    if 'none of the' in line:
        return 0
    m = re.search(r'the first (\d+) of \d+ messages|all (\d+) messages', line)
    assert m, line
    return int(m.group(1) or m.group(2))


@pytest.mark.parametrize('fault,storage,words', CASES, ids=[f'{f}-{s}' for f, s, _ in CASES])
def test_a_failing_storage_stops_the_recording_with_one_line_and_keeps_what_was_on_disk(
        ros, tmp_path, fault, storage, words):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    f = FAULTS[fault]
    err_file = tmp_path / 'stderr.txt'
    proc = None
    sent: list[float] = []
    try:
        bag = f.start(tmp_path)
        with err_file.open('w') as err:
            proc = subprocess.Popen(tool('bag_record_node') + [
                '--ros-args', '-p', f'output:={bag}', '-p', f'storage:={storage}', '-p', 'topics:=[/probe]',
                '-p', 'discovery_period_s:=0.05', '-p', 'flush_period_s:=0.2'],
                env=tool_env(), stdout=subprocess.DEVNULL, stderr=err, preexec_fn=f.preexec)
        node = ros.node('talker')
        pub = node.create_publisher(Float64MultiArray, '/probe', QoSProfile(
            depth=1000, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE))
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0 or proc.poll() is not None, 30)
        struck = f.strike is None
        t0 = time.monotonic()
        while proc.poll() is None and time.monotonic() - t0 < 40:    # ~50 Hz until it gives up
            if not struck and time.monotonic() - t0 > 0.6:
                f.strike(bag)
                struck = True
            if struck and f.interrupt and time.monotonic() - t0 > 1.0:
                proc.send_signal(signal.SIGINT)                      # closing is what fails
                break
            pub.publish(Float64MultiArray(data=[float(len(sent))] * PAYLOAD))
            sent.append(float(len(sent)))
            ros.executor.spin_once(timeout_sec=0.02)
        rc = proc.wait(timeout=30)
        stderr = err_file.read_text()
        lines = [ln for ln in stderr.splitlines() if ln.strip()]
        assert rc == 2, stderr
        assert 'Traceback' not in stderr, stderr
        errors = [ln for ln in lines if not ln.startswith('[INFO]')]
        assert len(errors) == 1 and errors[0].startswith(('[ERROR]', '[FATAL]')), stderr
        if 'cannot create the bag' in errors[0]:             # refused at start: nothing left behind
            assert not bag.exists()
            return
        kept = _kept(errors[0])
        for w in [str(bag), *words] + ([f'run bag_reindex {bag}'] if kept else []):
            assert w in errors[0], errors[0]
        if not kept:
            return
        f.release(bag)
        reindex(bag)                                   # the tool's own exit codes: test_bag_recovery
        got = values(bag)
        assert len(got) >= kept and got == sent[:len(got)]             # the first ones, in order
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        f.cleanup(tmp_path)


def test_in_process_the_recorder_stops_alone_and_the_rest_spins_on(ros, tmp_path):
    """``run_scenario --bag`` records in its own process: a full disk stops the recorder (one ERROR,
    no more subscriptions), raises nothing into the executor, and the other nodes keep running."""
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    from uv_sim.tools.bag_record_node import BagRecordNode
    bag = _tmpfs_start(tmp_path)
    try:
        rec = BagRecordNode(context=ros.context, parameter_overrides=[
            Parameter('output', value=str(bag)), Parameter('topics', value=['/probe']),
            Parameter('discovery_period_s', value=0.05), Parameter('flush_period_s', value=0.2)])
        ros.nodes.append(rec)
        ros.executor.add_node(rec)
        node = ros.node('talker')
        pub = node.create_publisher(Float64MultiArray, '/probe',
                                    QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        ticks: list[int] = []
        node.create_timer(0.01, lambda: ticks.append(1))
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 30)
        sent = 0
        t0 = time.monotonic()
        while not rec.failed and time.monotonic() - t0 < 30:
            pub.publish(Float64MultiArray(data=[float(sent)] * PAYLOAD))
            sent += 1
            ros.executor.spin_once(timeout_sec=0.02)
        assert 'No space left on device' in rec.failed and str(bag) in rec.failed
        assert all(s is None for s in rec.subs.values())      # recording stopped
        assert ros.spin_until(lambda: pub.get_subscription_count() == 0, 10)
        before = len(ticks)
        assert ros.spin_until(lambda: len(ticks) > before + 10, 10)   # the others still run
        ros.executor.remove_node(rec)
        rec.destroy_node()                                    # no second line, nothing raised
        ros.nodes.remove(rec)
    finally:
        _umount(tmp_path / 'disk')
