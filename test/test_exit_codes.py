"""Exit codes of the executables, run as processes from this tree's sources: every node exits 0 on
SIGINT and 2, with one line and no traceback, on a bad parameter file; ``run_scenario`` 0/1/2.

Each node is started as ``python -c "from <module> import main; main()" --ros-args ...`` in the
repository root (so the local sources are imported), in the test's ROS domain; "up" is its name
appearing in the ROS graph, waited for with a deadline.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import CONFIG, ROOT, SCENES

NODES = {
    'vehicle_sim': ('uv_sim.vehicle_sim_node', ['-p', f'scene_file:={SCENES / "fig3a.yaml"}']),
    'mapper': ('uv_planning.mapper_node', []),
    'planner': ('uv_planning.planner_node', []),
    'regulator': ('uv_control.regulator_node', []),
}


def start(name: str, *ros_args: str) -> subprocess.Popen:
    module, extra = NODES[name]
    return subprocess.Popen(
        [sys.executable, '-c', f'from {module} import main; main()', '--ros-args', *ros_args, *extra],
        cwd=ROOT, env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen, timeout_s: float = 20.0) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f'did not exit within {timeout_s} s:\n{err}')
    return proc.returncode, err


@pytest.mark.parametrize('name', list(NODES))
def test_node_exits_0_on_sigint(ros, name):
    proc = start(name, '--params-file', str(CONFIG / f'{name}.yaml'))
    try:
        probe = ros.node('probe')
        up = ros.spin_until(lambda: name in probe.get_node_names() or proc.poll() is not None, 30)
        assert up and proc.poll() is None, finish(proc)
        proc.send_signal(signal.SIGINT)
        code, err = finish(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 0, err
    assert 'Traceback' not in err, err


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
    code = f'from uv_common.launch import run; run({module!r}, ready=lambda: print("up", flush=True))'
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
