"""Bags that go wrong: a recorder killed with SIGKILL (then ``bag_reindex``), a torn MCAP tail, a
topic of a type this machine lacks, a bag damaged mid-file, bad input to the tools; ``bag_play``'s
``start_offset_s`` and ``loop``.  The tools run as real processes from this source tree."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg

from uv_sim.tools.bag import BagError, BagWriter, TopicQos, check_bag_dir, deserialize, read_messages, typestore
from uv_sim.tools.bag_reindex import reindex

ROOT = Path(__file__).resolve().parent.parent
PROBE = 'std_msgs/msg/Float64MultiArray'


def tool(module: str) -> list[str]:
    """The command running ``uv_sim.<module>:main`` from this source tree."""
    return [sys.executable, '-c', f'import sys; from uv_sim.tools.{module} import main; sys.exit(main())']


def tool_env() -> dict[str, str]:
    """This environment with the source tree first on the import path."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get('PYTHONPATH', '')]))


def run_tool(module: str, *args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(tool(module) + list(args), env=tool_env(), capture_output=True, text=True,
                          timeout=timeout_s)


def top_level_records(raw: bytes) -> list[tuple[int, int, int]]:
    """(opcode, body start, body end) of the records of an MCAP file after its magic (chunks not
    opened), up to a torn one: the test's own reading of the format, to cut and damage files."""
    out, pos = [], 8
    while pos + 9 <= len(raw):
        op, length = raw[pos], int.from_bytes(raw[pos + 1:pos + 9], 'little')
        if pos + 9 + length > len(raw):
            break
        out.append((op, pos + 9, pos + 9 + length))
        pos += 9 + length
    return out


def probe_cdr(value: float) -> bytes:
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64MultiArray as Msg
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayLayout as Layout
    return typestore().serialize_cdr(Msg(layout=Layout(dim=[], data_offset=0), data=np.array([value])), PROBE)


def write_probe_bag(path: Path, n: int, storage: str = 'mcap', step_ns: int = 100_000_000,
                    flush_every: int = 0) -> None:
    """``n`` /probe messages with values 0..n-1 at ``step_ns`` apart; a chunk every ``flush_every``."""
    w = BagWriter(path, storage, flush_period_s=0)
    w.add_topic('/probe', PROBE, TopicQos(depth=100))
    for i in range(n):
        w.write('/probe', 1_000_000_000 + i * step_ns, probe_cdr(float(i)))
        if flush_every and (i + 1) % flush_every == 0:
            w.flush()
    w.close()


def values(bag: Path) -> list[float]:
    return [float(deserialize(m).data[0]) for m in read_messages(bag, ['/probe'])]


def one_line_error(proc: subprocess.CompletedProcess, *words: str) -> None:
    """Exit 2, one non-empty stderr line holding ``words``, no traceback."""
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr and len(lines) == 1, proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


# ------------------------------------------------------------------ SIGKILL and bag_reindex


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_keeps_everything_but_the_last_second(ros, tmp_path, storage):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    bag = tmp_path / storage
    flush_period_s = 1.0
    proc = subprocess.Popen(tool('bag_record_node') + [
        '--ros-args', '-p', f'output:={bag}', '-p', f'storage:={storage}', '-p', 'topics:=[/probe]',
        '-p', 'discovery_period_s:=0.05', '-p', f'flush_period_s:={flush_period_s}'],
        env=tool_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sent: list[tuple[float, float]] = []                    # (wall time [s], value)
    try:
        node = ros.node('talker')
        pub = node.create_publisher(Float64MultiArray, '/probe',
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 30), 'recorder never subscribed'
        end = time.monotonic() + 3.5
        i = 0
        while time.monotonic() < end:                       # ~50 Hz for 3.5 s of wall time
            pub.publish(Float64MultiArray(data=[float(i)]))
            sent.append((time.monotonic(), float(i)))
            i += 1
            ros.executor.spin_once(timeout_sec=0.02)
        kill_s = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert not (bag / 'metadata.yaml').exists()             # the recorder never closed the bag
    with pytest.raises(BagError, match='bag_reindex'):
        check_bag_dir(bag)
    done = run_tool('bag_reindex', str(bag))
    assert done.returncode == 0, done.stderr
    got = values(bag)
    # Everything sent more than the flush period (plus scheduling slack on a loaded machine)
    # before the kill is there, in order, with nothing missing in between ...
    must = [v for t, v in sent if t <= kill_s - flush_period_s - 0.5]
    assert len(must) > 50
    assert got[:len(must)] == must
    # ... and what is there is exactly the first messages sent.
    assert got == [v for _, v in sent[:len(got)]]


def test_reindex_of_a_torn_mcap_keeps_every_complete_chunk(tmp_path):
    bag = tmp_path / 'torn'
    write_probe_bag(bag, 100, flush_every=10)               # ten chunks of ten messages
    (bag / 'metadata.yaml').unlink()
    mcap = next(bag.glob('*.mcap'))
    raw = mcap.read_bytes()
    chunks = [(s - 9, e) for op, s, e in top_level_records(raw) if op == 0x06]
    assert len(chunks) == 10
    cut = (chunks[6][0] + chunks[6][1]) // 2                # in the middle of the seventh chunk
    mcap.write_bytes(raw[:cut])
    report = reindex(bag)
    assert values(bag) == [float(i) for i in range(60)]
    assert report.messages == 60 and report.topics == {'/probe': 60}
    assert report.lost_bytes == cut - chunks[6][0] > 0 and report.problem   # the torn chunk only
    from mcap_ros2.reader import read_ros2_messages  # an independent reader agrees
    assert [m.ros_msg.data[0] for m in read_ros2_messages(str(next(bag.glob('*.mcap'))))] == values(bag)


def test_reindex_of_an_mcap_cut_anywhere_keeps_exactly_the_complete_chunks(tmp_path):
    """Cut at 40 places (across records, at chunk boundaries and one byte either side): what comes
    back is the messages of the chunks wholly before the cut, and the bytes after the last
    complete record are counted as lost."""
    src = tmp_path / 'src'
    write_probe_bag(src, 50, flush_every=10)                # five chunks of ten messages
    (src / 'metadata.yaml').unlink()
    mcap = next(src.glob('*.mcap'))
    raw = mcap.read_bytes()
    records = top_level_records(raw)
    data_end = next(s - 9 for op, s, _ in records if op == 0x0F)
    cuts = sorted({int(c) for c in np.linspace(9, data_end + 20, 28)}
                  | {e + d for op, _, e in records if op == 0x06 for d in (-1, 0, 1)})
    for cut in cuts:
        bag = tmp_path / f'cut{cut}'
        bag.mkdir()
        (bag / mcap.name).write_bytes(raw[:cut])
        whole = [(op, e) for op, _, e in top_level_records(raw[:cut])]
        n = 10 * sum(op == 0x06 for op, _ in whole)
        try:
            report = reindex(bag)
        except BagError as exc:
            assert n == 0 and 'nothing readable' in str(exc), (cut, exc)
            continue
        assert values(bag) == [float(i) for i in range(n)], cut
        lost = 0 if any(op == 0x0F for op, _ in whole) else cut - max((e for _, e in whole), default=8)
        assert report.lost_bytes == lost, cut
        assert bool(report.problem) == (lost > 0), (cut, report.problem)


def test_reindex_of_an_mcap_damaged_mid_file_keeps_what_is_before_the_damage(tmp_path):
    bag = tmp_path / 'damaged'
    write_probe_bag(bag, 60, flush_every=20)
    corrupt_second_chunk(bag)
    (bag / 'metadata.yaml').unlink()
    report = reindex(bag)
    assert values(bag) == [float(i) for i in range(20)]
    assert report.problem and report.lost_bytes > 0


def test_reindex_of_a_complete_bag_changes_nothing(tmp_path):
    for storage in ('mcap', 'sqlite3'):
        bag = tmp_path / storage
        write_probe_bag(bag, 30, storage, flush_every=7)
        before = list(read_messages(bag))
        (bag / 'metadata.yaml').unlink()
        report = reindex(bag)
        assert list(read_messages(bag)) == before and report.problem == ''


# ------------------------------------------------------------------ bag_reindex beside stray storage files


def _snapshot(bag: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(bag.iterdir())}


def _stray_copy(bag: Path, tmp: Path) -> None:
    src = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
    (bag / f'stray{src.suffix}').write_bytes(src.read_bytes())


def _stray_other_recording(bag: Path, tmp: Path, storage: str = 'mcap') -> None:
    write_probe_bag(tmp / 'other', 7, storage)
    src = next(p for p in (tmp / 'other').iterdir() if p.suffix in ('.mcap', '.db3'))
    src.replace(bag / f'stray{src.suffix}')


STRAYS = [  # (storage, keep metadata.yaml, how the stray comes, exit code, words of the one line)
    ('mcap', True, _stray_copy, 2, ['a complete bag (20 messages', 'not merging stray.mcap', 'nothing changed']),
    ('mcap', True, _stray_other_recording, 2, ['not merging stray.mcap', 'nothing changed']),
    ('mcap', True, lambda b, t: _stray_other_recording(b, t, 'sqlite3'), 2, ['not merging stray.db3']),
    ('sqlite3', True, _stray_copy, 2, ['not merging stray.db3', 'nothing changed']),
    ('sqlite3', True, lambda b, t: _stray_other_recording(b, t, 'sqlite3'), 2, ['not merging stray.db3']),
    ('sqlite3', True, _stray_other_recording, 2, ['not merging stray.mcap']),
    ('mcap', False, _stray_copy, 2, ['is a copy of', 'twice', 'nothing changed']),
    ('sqlite3', False, _stray_copy, 2, ['is a copy of', 'nothing changed']),
    ('mcap', True, lambda b, t: None, 0, ['complete already: 20 messages on 1 topics', 'nothing changed']),
    ('sqlite3', True, lambda b, t: None, 0, ['complete already: 20 messages', 'nothing changed']),
]


@pytest.mark.parametrize('storage,keep_meta,stray,code,words', STRAYS,
                         ids=[f'{i}-{r[0]}-{"meta" if r[1] else "killed"}' for i, r in enumerate(STRAYS)])
def test_reindex_never_merges_a_stray_into_a_bag_and_leaves_it_as_it_was(tmp_path, storage, keep_meta,
                                                                         stray, code, words):
    bag = tmp_path / 'bag'
    write_probe_bag(bag, 20, storage, flush_every=5)
    if not keep_meta:
        (bag / 'metadata.yaml').unlink()
    stray(bag, tmp_path)
    before = _snapshot(bag)
    proc = run_tool('bag_reindex', str(bag))
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == code and len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    for w in [str(bag), *words]:
        assert w in lines[0], lines[0]
    assert _snapshot(bag) == before                          # not a byte changed, stray still there
    if keep_meta:
        assert values(bag) == [float(i) for i in range(20)]  # and the bag reads as it did


def test_reindex_of_a_damaged_bag_rebuilds_its_own_files_and_leaves_a_stray_alone(tmp_path):
    bag = tmp_path / 'bag'
    write_probe_bag(bag, 60, flush_every=20)
    corrupt_second_chunk(bag)                                # metadata.yaml there, the bag unreadable
    _stray_other_recording(bag, tmp_path)
    stray = (bag / 'stray.mcap').read_bytes()
    proc = run_tool('bag_reindex', str(bag))
    assert proc.returncode == 0, proc.stderr
    assert 'left alone, not in its metadata.yaml: stray.mcap' in proc.stderr
    assert values(bag) == [float(i) for i in range(20)]      # its first chunk, none of the stray's 7
    assert (bag / 'stray.mcap').read_bytes() == stray


# ------------------------------------------------------------------ bag_play on foreign or damaged bags


def write_bag_with_foreign_type(path: Path) -> None:
    """/foo of type test_msgs/msg/Foo (not installed here) and ten /probe messages."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg('float64 x\nstring name', 'test_msgs/msg/Foo'))
    foo_cls = store.types['test_msgs/msg/Foo']
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        qos = [TopicQos(depth=100).to_rosbags()]
        foo = w.add_connection('/foo', 'test_msgs/msg/Foo', typestore=store, offered_qos_profiles=qos)
        probe = w.add_connection('/probe', PROBE, typestore=store, offered_qos_profiles=qos)
        for i in range(10):
            t = 1_000_000_000 + i * 10_000_000
            w.write(foo, t, store.serialize_cdr(foo_cls(x=float(i), name='f'), 'test_msgs/msg/Foo'))
            w.write(probe, t + 1, probe_cdr(float(i)))


def test_bag_play_skips_a_type_this_machine_lacks_and_plays_the_rest(ros, tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    bag = tmp_path / 'foreign'
    write_bag_with_foreign_type(bag)
    got: list[float] = []
    node = ros.node('listener')
    node.create_subscription(Float64MultiArray, '/probe', lambda m: got.append(m.data[0]),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    proc = subprocess.Popen(tool('bag_play_node') + ['--ros-args', '-p', f'bag:={bag}', '-p', 'rate:=0.5',
                                                     '-p', 'wait_for_subscribers:=1'],
                            env=tool_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert ros.spin_until(lambda: len(got) == 10 or proc.poll() is not None, 60)
        assert ros.spin_until(lambda: proc.poll() is not None, 30)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err
    warnings = [ln for ln in err.splitlines() if 'WARN' in ln]
    assert len(warnings) == 1 and 'test_msgs/msg/Foo' in warnings[0] and '/foo' in warnings[0]
    assert got == [float(i) for i in range(10)]


def corrupt_second_chunk(bag: Path) -> None:
    """Overwrite the first record inside the second MCAP chunk with a record of absurd length."""
    mcap = next(bag.glob('*.mcap'))
    raw = bytearray(mcap.read_bytes())
    chunks = [s for op, s, _ in top_level_records(bytes(raw)) if op == 0x06]
    s = chunks[1]
    compression_len = int.from_bytes(raw[s + 28:s + 32], 'little')
    inner = s + 32 + compression_len + 8
    raw[inner:inner + 9] = b'\x05' + b'\xff' * 8
    mcap.write_bytes(bytes(raw))


def test_bag_play_on_a_bag_damaged_mid_file_ends_with_one_line_and_exit_2(tmp_path):
    bag = tmp_path / 'damaged'
    write_probe_bag(bag, 60, step_ns=1_000_000, flush_every=20)
    corrupt_second_chunk(bag)
    with pytest.raises(BagError, match='cannot read bag'):
        list(read_messages(bag))
    proc = run_tool('bag_play_node', '--ros-args', '-p', f'bag:={bag}', '-p', 'rate:=10.0')
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if 'ERROR' in ln]
    assert len(errors) == 1 and 'cannot read bag' in errors[0] and str(bag) in errors[0]


# ------------------------------------------------------------------ bad input: exit 2, one line


def _not_a_bag(tmp: Path) -> Path:
    (tmp / 'notes').mkdir()
    (tmp / 'notes' / 'readme.txt').write_text('hello')
    return tmp / 'notes'


def _a_file(tmp: Path) -> Path:
    (tmp / 'file.mcap').write_bytes(b'not mcap')
    return tmp / 'file.mcap'


def _killed(tmp: Path) -> Path:
    write_probe_bag(tmp / 'killed', 5)
    (tmp / 'killed' / 'metadata.yaml').unlink()
    return tmp / 'killed'


def _complete(tmp: Path) -> Path:
    write_probe_bag(tmp / 'complete', 5)
    return tmp / 'complete'


def _garbage_mcap(tmp: Path) -> Path:
    (tmp / 'garbage').mkdir()
    (tmp / 'garbage' / 'garbage.mcap').write_bytes(b'\x00' * 100)
    return tmp / 'garbage'


def _cdr_test(tmp: Path, storage: str, version: int = 9) -> Path:
    """A bag like rosbag2's own ``cdr_test`` test bags: /test_topic of ``test_msgs/msg/BasicTypes``
    (a package this machine lacks), in ``storage``, written with a definition of its own."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg('bool bool_value\nint32 int32_value\nfloat64 float64_value\n'
                                      'string string_value', 'test_msgs/msg/BasicTypes'))
    cls = store.types['test_msgs/msg/BasicTypes']
    path = tmp / f'cdr_test_{storage}_v{version}'
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
    with Writer(path, version=version, storage_plugin=plugin) as w:
        conn = w.add_connection('/test_topic', 'test_msgs/msg/BasicTypes', typestore=store)
        for i in range(3):
            w.write(conn, 1_000_000_000 + i, store.serialize_cdr(
                cls(bool_value=True, int32_value=i, float64_value=0.5 * i, string_value='x'),
                'test_msgs/msg/BasicTypes'))
    return path


def _only_foreign_chosen(tmp: Path) -> Path:
    write_bag_with_foreign_type(tmp / 'foreign')
    return tmp / 'foreign'


NOTHING_TO_PLAY = ['nothing to play', 'test_msgs/msg/BasicTypes', '/test_topic']

BAD_INPUT = [  # (tool, arguments from a prepared path, words the one line must hold)
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={t / "missing"}'], ['no such bag folder']),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_not_a_bag(t)}'], ['not a bag']),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_a_file(t)}'], ['not a bag']),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_killed(t)}'], ['bag_reindex']),
    ('bag_play_node', lambda t: ['--ros-args'], ['parameter bag: required']),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_complete(t)}', '-p', 'topics:=[/nothing]'],
     ['none of the topics']),
    # every topic of a type this machine lacks (rosbag2's cdr_test bags): one line, not a KeyError
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_cdr_test(t, "mcap")}'], NOTHING_TO_PLAY),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_cdr_test(t, "sqlite3")}'], NOTHING_TO_PLAY),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_cdr_test(t, "mcap", 8)}'], NOTHING_TO_PLAY),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_cdr_test(t, "sqlite3", 8)}'], NOTHING_TO_PLAY),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_cdr_test(t, "mcap")}', '-p', 'loop:=true',
                                 '-p', 'wait_for_subscribers:=1'], NOTHING_TO_PLAY),
    ('bag_play_node', lambda t: ['--ros-args', '-p', f'bag:={_only_foreign_chosen(t)}', '-p', 'topics:=[/foo]'],
     ['nothing to play', 'test_msgs/msg/Foo', '/foo']),
    ('bag_record_node', lambda t: ['--ros-args', '-p', 'output:=/proc/uv_no_bag_here'], ['cannot create']),
    ('bag_record_node', lambda t: ['--ros-args', '-p', f'output:={t}', '-p', 'storage:=zip'], ['storage']),
    ('bag_record_node', lambda t: ['--ros-args', '-p', f'output:={_not_a_bag(t)}', '-p', 'overwrite:=true'],
     ['not a bag']),
    ('bag_reindex', lambda t: [str(t / 'missing')], ['no such bag folder']),
    ('bag_reindex', lambda t: [str(_not_a_bag(t))], ['no .mcap or .db3']),
    ('bag_reindex', lambda t: [str(_garbage_mcap(t))], ['not an MCAP file']),
]


@pytest.mark.parametrize('module,args,words', BAD_INPUT,
                         ids=[f'{m}-{i}' for i, (m, _, _) in enumerate(BAD_INPUT)])
def test_bad_input_exits_2_with_one_line(tmp_path, module, args, words):
    one_line_error(run_tool(module, *args(tmp_path)), *words)


# ------------------------------------------------------------------ start_offset_s and loop


def _play_in_process(ros, bag: Path, **params) -> tuple[list[float], object]:
    """A listener and a BagPlayNode; playing (re)starts once the listener is matched."""
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    from uv_sim.tools.bag_play_node import BagPlayNode
    got: list[float] = []
    node = ros.node('listener')
    node.create_subscription(Float64MultiArray, '/probe', lambda m: got.append(m.data[0]),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    play = BagPlayNode(context=ros.context, parameter_overrides=[
        Parameter('bag', value=str(bag))] + [Parameter(k, value=v) for k, v in params.items()])
    ros.nodes.append(play)                                  # destroyed in teardown; not spun yet
    assert ros.spin_until(lambda: play.pubs['/probe'].get_subscription_count() > 0, 30)
    play.restart()
    ros.executor.add_node(play)
    return got, play


def test_start_offset_skips_exactly_the_first_seconds(ros, tmp_path):
    bag = tmp_path / 'offset'
    write_probe_bag(bag, 20)                                # at 1.0, 1.1, ... 2.9 s
    got, play = _play_in_process(ros, bag, start_offset_s=1.05, rate=5.0)
    assert ros.spin_until(lambda: play.done, 30)
    assert ros.spin_until(lambda: len(got) >= 9, 10)
    assert got == [float(i) for i in range(11, 20)]         # stamps >= 1.0 + 1.05 s
    assert play.published == 9 and play.error is None


def test_loop_plays_the_bag_again_from_the_start(ros, tmp_path):
    bag = tmp_path / 'loop'
    write_probe_bag(bag, 10, step_ns=10_000_000)            # 0.1 s of bag
    got, play = _play_in_process(ros, bag, loop=True, rate=1.0)
    assert ros.spin_until(lambda: len(got) >= 35, 30)
    assert not play.done and play.loops >= 3
    assert got[:35] == [float(i % 10) for i in range(35)]   # the bag over and over, in order
