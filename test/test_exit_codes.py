"""Exit codes of the executables, run as processes from this tree's sources: every node exits 0 on
SIGINT (while importing, starting and running, once or twice) and 2, with one line and no
traceback, on a bad parameter file; ``run_scenario`` 0/1/2.

Each node is started as ``python -c "from <module> import main; main()" --ros-args ...`` in the
repository root (so the local sources are imported), in the test's ROS domain; "up" is its name
appearing in the ROS graph, waited for with a deadline.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import CONFIG, ROOT, SCENES

NODES = {
    'vehicle_sim': ('uv_sim.vehicle_sim_node', ['-p', f'scene_file:={SCENES / "fig3a.yaml"}']),
    'mapper': ('uv_planning.mapper_node', []),
    'planner': ('uv_planning.planner_node', []),
    'regulator': ('uv_control.regulator_node', []),
}


def start(name: str, *ros_args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """The node ``name`` as a process, its stdout and stderr piped (``env``: added to ours)."""
    module, extra = NODES[name]
    return subprocess.Popen(
        [sys.executable, '-c', f'from {module} import main; main()', '--ros-args', *ros_args, *extra],
        cwd=ROOT, env={**os.environ, **(env or {})}, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen, timeout_s: float = 20.0) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f'did not exit within {timeout_s} s:\n{err}')
    return proc.returncode, err


BAD_FILES = {  # what is wrong, the file's text ({name} is the node), what the one line must name
    'does-not-parse': ('{name}:\n  ros__parameters: [oops\n', ''),
    'out-of-range': ('{name}:\n  ros__parameters:\n    {param}: -1.0e9\n', '{param}'),
    'wrong-type': ('{name}:\n  ros__parameters:\n    {param}: "fast"\n', '{param}'),
}
PARAM = {'vehicle_sim': 'vehicle_radius_m', 'mapper': 'passing_distance_m', 'planner': 'max_speed_mps',
         'regulator': 'v_max_mps'}


@pytest.mark.parametrize('bad', list(BAD_FILES))
@pytest.mark.parametrize('name', list(NODES))
def test_node_exits_2_with_one_line_on_a_bad_params_file(tmp_path, name, bad):
    text, must_name = BAD_FILES[bad]
    f = tmp_path / 'bad.yaml'
    f.write_text(text.format(name=name, param=PARAM[name]))
    code, err = finish(start(name, '--params-file', str(f)))
    assert code == 2, err
    assert 'Traceback' not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    ours = [ln for ln in lines if '[rcl]' not in ln]         # rcl's own "Failed to parse global arguments"
    assert len(ours) == 1 and '[FATAL]' in ours[0], err
    assert must_name.format(param=PARAM[name]) in ours[0], err


def test_planner_exits_2_with_one_line_on_a_bad_mission():
    code, err = finish(start('planner', '-p', 'waypoints:=10 0; 20 x'))
    assert code == 2 and 'Traceback' not in err, err
    ours = [ln for ln in err.splitlines() if ln.strip() and '[rcl]' not in ln]
    assert len(ours) == 1 and '[FATAL]' in ours[0] and 'waypoint 1' in ours[0], err


@pytest.mark.parametrize('name', NODES)
def test_start_up_error_is_logged_under_the_node_name(tmp_path, name):
    f = tmp_path / 'bad.yaml'
    f.write_text(BAD_FILES['out-of-range'][0].format(name=name, param=PARAM[name]))
    code, err = finish(start(name, '--params-file', str(f)))
    assert code == 2 and '[FATAL]' in err and f'] [{name}]: ' in err, err


def run_scenario(*args: str, timeout_s: float = 120.0) -> tuple[int, str, str]:
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, '-c', 'from uv_sim.tools.scenario import main; main()', *args],
                       cwd=ROOT, env=dict(os.environ), capture_output=True, text=True, timeout=timeout_s)
    assert time.monotonic() - t0 < timeout_s
    return p.returncode, p.stdout, p.stderr


def test_run_scenario_exits_0_when_the_goal_is_reached():
    code, out, err = run_scenario('--scene', str(SCENES / 'fig3a.yaml'), '--json', '--quiet')
    assert code == 0, (out, err)
    assert '"reached_goal": true' in out


def test_run_scenario_exits_1_when_the_goal_is_not_reached():
    code, out, err = run_scenario('--scene', str(SCENES / 'fig3a.yaml'), '--json', '--quiet', '--timeout-s', '2')
    assert code == 1, (out, err)
    assert '"reached_goal": false' in out


def test_run_scenario_exits_2_with_one_line_on_bad_input():
    # The other bad inputs are test_scenarios' (in-process main()); this is the process's exit code.
    code, out, err = run_scenario('--scene', 'no/such/scene.yaml', timeout_s=60.0)
    assert code == 2, (out, err)
    assert 'Traceback' not in err and len([ln for ln in err.splitlines() if ln.strip()]) == 1, err


@pytest.mark.parametrize('attempt', range(3))
@pytest.mark.parametrize('name', list(NODES))
def test_ctrl_c_while_importing_exits_0_quietly(tmp_path, name, attempt):
    """SIGINT as soon as the interpreter runs, while the node's module imports numpy, scipy and
    numba (the console scripts' entry, ``uv_common.launch.run``): exit 0, no traceback."""
    module, extra = NODES[name]
    # "up" is printed when the node's module first imports numpy: inside run(), so the SIGINT lands
    # in the imports (printed before run(), it could land before run's own try: a test race).
    code = '\n'.join([
        'import sys',
        'class Up:',
        '    def find_spec(self, name, path=None, target=None):',
        '        if name == "numpy":',
        '            sys.meta_path.remove(self)',
        '            print("up", flush=True)',
        'sys.meta_path.insert(0, Up())',
        'from uv_common.launch import run',
        f'run({module!r})', ''])
    proc = subprocess.Popen([sys.executable, '-c', code, '--ros-args', *extra], cwd=ROOT, env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'up'
        proc.send_signal(signal.SIGINT)
        code_, err = finish(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code_ == 0, err
    assert 'Traceback' not in err and 'FATAL' not in err, err


# ---- Ctrl-C while starting and while running ------------------------------------------------------
# Each round starts the four nodes at once (the simulator owning time at 3x, the others on its
# clock, so while running every node computes and publishes), reads each one's stderr as it comes,
# and sends SIGINT to each at its moment.  Before, about 1 in 12 SIGINTs to the simulator or the
# regulator landed in a timer callback: "[FATAL] Exception in 'timers' callback" from the executor,
# or a publish after the context was shut down; a second Ctrl-C during teardown gave a traceback.

SYSTEM_ARGS = {
    'vehicle_sim': ['-p', 'publish_clock:=true', '-p', 'real_time_factor:=3.0', '-p', 'wait_for_subscribers:=0'],
    'mapper': ['-p', 'use_sim_time:=true'],
    'planner': ['-p', 'use_sim_time:=true'],
    'regulator': ['-p', 'use_sim_time:=true'],
}
RUNNING_LINE = {'vehicle_sim': 'scene "', 'mapper': 'passing distance', 'planner': 'A* heuristic',
                'regulator': 'V_max'}   # the INFO line each node logs at the end of its start-up


class Proc:
    """A node process whose stderr is read by a thread as it comes."""

    def __init__(self, name: str, env: dict[str, str] | None = None) -> None:
        self.name = name
        self.proc = start(name, '--params-file', str(CONFIG / f'{name}.yaml'), *SYSTEM_ARGS[name], env=env)
        self.lines: list[str] = []
        self.reader = threading.Thread(target=lambda: self.lines.extend(self.proc.stderr), daemon=True)
        self.reader.start()

    def said(self, text: str) -> bool:
        return any(text in ln for ln in list(self.lines))

    def interrupt(self, twice: bool = False) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        if twice:
            time.sleep(0.02)
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGINT)

    def finish(self, timeout_s: float = 20.0) -> tuple[int, str]:
        try:
            code = self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            code = None
        self.reader.join(5.0)
        return code, ''.join(self.lines)


def ctrl_c_round(ros, when: str, twice: frozenset[str], after_s: float = 0.5) -> dict[str, tuple[int, str]]:
    """One round: the four nodes, each sent SIGINT (those in ``twice``: two, 20 ms apart) ``when``
    ('starting': as soon as it is in the
    ROS graph, its constructor still running; 'running': ``after_s`` after all four logged their
    start-up line, the regulator, planner and mapper first and the simulator last, 0.2 s apart, so
    no node outlives its clock to say so)."""
    probe = ros.node(f'probe_{when}_{time.monotonic_ns() % 10**6}')
    # the names in the graph must be the processes' own (a node an earlier test left alive, e.g.
    # one whose action servers held it, would be taken for them)
    ros.spin_until(lambda: not set(NODES) & set(probe.get_node_names()), 30.0)
    assert not set(NODES) & set(probe.get_node_names()), probe.get_node_names()
    procs = {name: Proc(name) for name in NODES}
    deadline = time.monotonic() + 60.0
    try:
        if when == 'starting':
            pending = set(procs)
            while pending and time.monotonic() < deadline:
                names = probe.get_node_names()
                for name in [n for n in pending if n in names or procs[n].proc.poll() is not None]:
                    procs[name].interrupt(name in twice)
                    pending.discard(name)
                ros.executor.spin_once(timeout_sec=0.01)
        else:
            pending = {n for n in procs if not procs[n].said(RUNNING_LINE[n])}
            while pending and time.monotonic() < deadline:
                pending = {n for n in pending if not procs[n].said(RUNNING_LINE[n]) and procs[n].proc.poll() is None}
                ros.executor.spin_once(timeout_sec=0.02)
            ros.spin_until(lambda: False, after_s)
            for name in reversed(list(NODES)):
                procs[name].interrupt(name in twice)
                ros.spin_until(lambda: False, 0.2)
        assert not pending, f'not up within 60 s: {sorted(pending)}'
        return {name: p.finish() for name, p in procs.items()}
    finally:
        for p in procs.values():
            if p.proc.poll() is None:
                p.proc.kill()
                p.proc.wait()


A, B = frozenset({'mapper', 'regulator'}), frozenset({'vehicle_sim', 'planner'})    # who gets a second Ctrl-C


@pytest.mark.parametrize('when, twice, after_s', [
    ('starting', A, 0.0), ('starting', B, 0.0), ('running', B, 0.3), ('running', A, 1.1)],
    ids=['starting-1', 'starting-2', 'running-early', 'running-later'])
def test_ctrl_c_exits_0_quietly_while_starting_and_running(ros, when, twice, after_s):
    for name, (code, err) in ctrl_c_round(ros, when, twice, after_s).items():
        assert code == 0, (name, err)
        assert 'Traceback' not in err and 'FATAL' not in err and 'ERROR' not in err, (name, err)


def test_the_slow_start_notice_speaks_once_and_only_while_numba_compiles():
    """A start-up that a loaded machine slows says nothing (so a bad parameter stays the one FATAL
    line, as CI once saw it not be); a real compile past ``after_s`` says so, once."""
    import numba

    from uv_common.ros import SlowStartNotice

    class Log:
        def __init__(self) -> None:
            self.lines: list[str] = []

        def info(self, text: str) -> None:
            self.lines.append(text)

    quiet = Log()
    n = SlowStartNotice(quiet, after_s=0.0)
    n.start()
    n.stop()
    assert quiet.lines == [] and n._timer is None            # nothing compiled: nothing said

    told = Log()
    n = SlowStartNotice(told, after_s=0.0)
    n.start()
    try:
        numba.njit(lambda x: x + 1)(1)                        # a fresh function: a real compile
        assert n._timer is not None
        n._timer.join(10.0)
        numba.njit(lambda x: x * 2)(1)
    finally:
        n.stop()
    assert told.lines == [SlowStartNotice.TEXT]
