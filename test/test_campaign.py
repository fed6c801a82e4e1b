"""``run_campaign`` (issue 27): bad input exits 2 with one line; the sweep product; a small campaign
on a local Dask cluster writes one row per run with every result key, equal to the same run alone;
the same --out again skips what is done; a killed worker costs one retry; a run past its time limit
is killed; Ctrl-C keeps the finished rows.

The campaigns run as processes (``python -m uv_sim.tools.campaign``) in the ROS domains 150-199, on
fig3a (the shortest scene); every wait has a deadline.
"""

from __future__ import annotations

import csv
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, SCENES

pytest.importorskip('distributed')
pytest.importorskip('pyarrow')

from uv_sim.tools import campaign  # noqa: E402
from uv_sim.tools.campaign_run import RESULT_COLUMNS, domain_lease  # noqa: E402
from uv_sim.tools.campaign_table import wilson_interval  # noqa: E402
from uv_sim.tools.run_config import BadInput  # noqa: E402
from uv_sim.tools.scene_gen import GenOptions, generate  # noqa: E402

DOMAINS = '150-199'
FIG3A = str(SCENES / 'fig3a.yaml')
# keys of the result that do not depend on the machine's speed
DETERMINISTIC = ('reached_goal', 'collision', 'min_clearance_m', 'min_clearance_static_m', 'time_to_goal_s',
                 'path_length_m', 'sim_time_s', 'replans', 'end_reason')


def env() -> dict[str, str]:
    e = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return e


def start_campaign(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'uv_sim.tools.campaign', '--domains', DOMAINS, '--quiet', *args],
                            cwd=ROOT, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def finish(proc: subprocess.Popen, timeout_s: float) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f'campaign did not end within {timeout_s} s:\n{err[-3000:]}')
    return proc.returncode, out, err


def rows(out: Path) -> list[dict[str, str]]:
    with (out / 'runs.csv').open(newline='') as f:
        return list(csv.DictReader(f))


def wait_for(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.1)
    pytest.fail(f'{what}: not within {timeout_s} s')


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:                                   # a zombie is dead
        return Path(f'/proc/{pid}/stat').read_text().split()[2] != 'Z'
    except OSError:
        return False


# ---- bad input: exit 2, one line, before any work -------------------------------------------------

BAD = {
    'unknown parameter': ['--sweep', 'planner.no_such_param=1,2', FIG3A],
    'value out of range': ['--sweep', 'planner.passing_distance_m=1.0,-5.0', FIG3A],
    'wrong type': ['--set', 'planner.max_speed_mps=fast', FIG3A],
    'bad sweep syntax': ['--sweep', 'planner.passing_distance_m=1:2:many:3', FIG3A],
    'bad range': ['--sweep', 'planner.passing_distance_m=3:1:random:4', FIG3A],
    'unknown node': ['--sweep', 'navigator.x=1', FIG3A],
    'missing scene': ['no/such/scene.yaml'],
    'glob matching nothing': ['no/such/*.yaml'],
    'nothing to run': [],
    'bad time limit': ['--time-limit', '-1', FIG3A],
    'workers and scheduler': ['--workers', '2', '--scheduler', 'tcp://127.0.0.1:1', FIG3A],
    'bad domains': ['--domains', '300-400', FIG3A],
}


@pytest.mark.parametrize('case', list(BAD))
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, case):
    with pytest.raises(SystemExit) as ex:
        campaign.main([*BAD[case], '--out', str(tmp_path / 'out')])
    assert ex.value.code == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('run_campaign: ') and 'Traceback' not in err, err


def test_unwritable_or_file_out_exits_2(tmp_path, capsys):
    a_file = tmp_path / 'file'
    a_file.write_text('x')
    for out in (a_file, a_file / 'below'):
        with pytest.raises(SystemExit) as ex:
            campaign.main([FIG3A, '--out', str(out)])
        assert ex.value.code == 2
        lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert len(lines) == 1 and str(out) in lines[0], lines


def test_a_bad_scene_file_exits_2_naming_it(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\nbounds: {x_min: 0}\n')
    with pytest.raises(SystemExit) as ex:
        campaign.main([str(tmp_path / '*.yaml'), '--out', str(tmp_path / 'out')])
    assert ex.value.code == 2
    assert 'bad.yaml' in capsys.readouterr().err


# ---- what a campaign is made of ----------------------------------------------------------------


def test_sweep_product_expands_every_combination(tmp_path):
    args = campaign.build_parser().parse_args([
        FIG3A, str(SCENES / 'fig3b.yaml'), '--sweep', 'planner.passing_distance_m=1.5,2.0,2.5',
        '--sweep', 'regulator.v_max_mps=0.8:1.2:random:2', '--repeats', '2', '--out', str(tmp_path / 'o')])
    p = campaign.plan(args)
    assert len(p.specs) == 2 * 3 * 2 * 2
    combos = {(s['overrides']['planner']['passing_distance_m'], s['overrides']['regulator']['v_max_mps'])
              for s in p.specs}
    speeds = {v for _, v in combos}
    assert len(combos) == 6 and {d for d, _ in combos} == {1.5, 2.0, 2.5}
    assert len(speeds) == 2 and all(0.8 <= v <= 1.2 for v in speeds)
    assert len({s['key'] for s in p.specs}) == len(p.specs)                  # every run its own key
    assert {s['seed'] for s in p.specs} == {0, 1}                            # a repeat: another noise seed
    again = campaign.plan(args)                                             # stable: the same keys again
    assert [s['key'] for s in again.specs] == [s['key'] for s in p.specs]
    # evenly spaced values, and an integer for a float parameter taken as a float
    assert campaign.parse_sweep('planner.passing_distance_m=1:2:3', 0).values == (1.0, 1.5, 2.0)
    with pytest.raises(BadInput):
        campaign.parse_sweep('planner.passing_distance_m=1,1', 0)
    # two parameters tied: one value for both, not their product
    tied = campaign.build_parser().parse_args([
        FIG3A, '--sweep', 'planner.passing_distance_m,mapper.passing_distance_m=1.5,2.5', '--out', str(tmp_path / 't')])
    specs = campaign.plan(tied).specs
    assert sorted((s['overrides']['planner']['passing_distance_m'], s['overrides']['mapper']['passing_distance_m'])
                  for s in specs) == [(1.5, 1.5), (2.5, 2.5)]


def test_generated_scenes_are_seeded_and_checked():
    a, b = generate(3), generate(3)
    assert a.data == b.data and a.solvable and a.optimal_length_m is not None
    s, g = a.data['start'], a.data['goal']
    straight = ((g['x'] - s['x']) ** 2 + (g['y'] - s['y']) ** 2) ** 0.5
    assert straight <= a.optimal_length_m <= 1.6 * straight
    assert not generate(0).solvable                       # an obstacle within 2 m of the start
    g3 = generate(1, GenOptions(dim=3, moving=1))
    assert 'seabed' in g3.data and any('motion' in ob for ob in g3.data['obstacles'])
    empty = generate(5, GenOptions(obstacles=(0, 0)))      # nothing in the way: the straight line
    s, g = empty.data['start'], empty.data['goal']
    assert empty.optimal_length_m == pytest.approx(((g['x'] - s['x']) ** 2 + (g['y'] - s['y']) ** 2) ** 0.5, rel=0.01)


def test_wilson_interval_against_known_values():
    lo, hi = wilson_interval(9, 10)                        # Wilson 1927; Newcombe 1998 table: 0.596-0.982
    assert (round(lo, 3), round(hi, 3)) == (0.596, 0.982)
    assert wilson_interval(0, 0) == (0.0, 1.0)


# ---- small campaigns on a local cluster --------------------------------------------------------


@pytest.fixture(scope='module')
def three_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp('campaign') / 'out'
    proc = start_campaign(FIG3A, '--repeats', '3', '--workers', '2', '--out', str(out))
    code, stdout, err = finish(proc, 300)
    return out, code, stdout, err


def test_three_runs_on_two_workers_write_three_rows_with_the_result_keys(three_runs):
    out, code, stdout, err = three_runs
    assert code == 0, err
    table = rows(out)
    assert len(table) == 3
    for r in table:
        assert r['status'] == 'ran' and r['error'] == '', r
        assert set(RESULT_COLUMNS) <= set(r)
        assert r['reached_goal'] == 'True' and float(r['min_clearance_m']) >= 2.0
        assert float(r['optimal_length_m']) > 0 and r['worker'] and r['domain_id']
    assert sorted(int(r['seed']) for r in table) == [0, 1, 2]
    import pandas as pd
    frame = pd.read_parquet(out / 'runs.parquet')
    assert len(frame) == 3 and set(RESULT_COLUMNS) <= set(frame.columns)
    assert '3/3' in stdout and '95 % CI' in stdout
    for png in ('success_rate.png', 'clearance.png', 'time_vs_optimum.png'):
        assert (out / png).read_bytes()[:4] == b'\x89PNG'


def test_a_campaign_run_equals_the_same_run_alone(three_runs):
    out, code, _, err = three_runs
    assert code == 0, err
    row = next(r for r in rows(out) if r['seed'] == '1')
    cmd = shlex.split(row['command'])
    assert cmd[0] == 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' and cmd[1] == 'run_scenario'
    with domain_lease(range(150, 200)) as domain:   # one no campaign run on this machine holds meanwhile
        alone = subprocess.run([sys.executable, '-m', 'uv_sim.tools.scenario', *cmd[2:]], cwd=ROOT,
                               env=dict(env(), ROS_DOMAIN_ID=str(domain)), capture_output=True, text=True,
                               timeout=180)
    result = json.loads(alone.stdout.strip().splitlines()[-1])
    for k in DETERMINISTIC:
        want = result[k]
        got = row[k]
        if isinstance(want, bool):
            assert got == str(want), k
        elif isinstance(want, (int, float)):
            assert float(got) == pytest.approx(want, abs=1e-9), k
        else:
            assert got == ('' if want is None else str(want)), k


def test_the_same_out_again_skips_the_runs_done(three_runs):
    out, code, _, _ = three_runs
    before = rows(out)
    t0 = time.monotonic()
    code, stdout, err = finish(start_campaign(FIG3A, '--repeats', '3', '--workers', '2', '--out', str(out)), 120)
    assert code == 0, err
    assert '3 already' in err and '0 to run' in err, err
    assert rows(out) == before
    # one more repeat: only that one runs
    code, stdout, err = finish(start_campaign(FIG3A, '--repeats', '4', '--workers', '1', '--out', str(out)), 300)
    assert code == 0, err
    assert '3 already' in err and '1 to run' in err, err
    assert len(rows(out)) == 4 and rows(out)[:3] == before
    assert time.monotonic() - t0 < 300


def test_a_killed_worker_costs_one_retry(tmp_path):
    out = tmp_path / 'out'
    proc = start_campaign(FIG3A, '--workers', '1', '--repeats', '2', '--out', str(out))
    try:
        running = out / '.running'
        wait_for(lambda: running.is_dir() and any(running.glob('*.run')), 120, 'the run started')
        worker = int(next(running.glob('*.worker')).read_text())
        run_pid = int(next(running.glob('*.run')).read_text())
        for f in running.iterdir():
            f.unlink()
        os.kill(worker, signal.SIGKILL)
        wait_for(lambda: not alive(run_pid), 10, 'the run died with its worker')
        code, stdout, err = finish(proc, 300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 0, err
    table = rows(out)
    assert len(table) == 2 and all(r['status'] == 'ran' and r['reached_goal'] == 'True' for r in table), table
    # the run on the killed worker ran again; the one waiting its turn was not on that worker
    assert sorted(r['attempt'] for r in table) == ['1', '2'], table


def test_a_killed_run_twice_is_recorded_as_failed_with_its_error(tmp_path):
    out = tmp_path / 'out'
    proc = start_campaign(FIG3A, '--workers', '1', '--out', str(out))
    try:
        running = out / '.running'
        for _ in range(2):
            wait_for(lambda: running.is_dir() and any(running.glob('*.run')), 120, 'the run started')
            pid = int(next(running.glob('*.run')).read_text())
            for f in running.iterdir():
                f.unlink()
            os.kill(pid, signal.SIGKILL)
        code, stdout, err = finish(proc, 120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 1, err
    (row,) = rows(out)
    assert row['status'] == 'error' and row['attempt'] == '2' and 'SIGKILL' in row['error'], row
    assert row['command'] in stdout                        # the failure listed with its command


def test_a_run_past_its_time_limit_is_killed(tmp_path):
    out = tmp_path / 'out'
    t0 = time.monotonic()
    code, stdout, err = finish(start_campaign(FIG3A, '--workers', '1', '--time-limit', '2', '--out', str(out)), 120)
    assert code == 1, err
    (row,) = rows(out)
    assert row['status'] == 'error' and 'time limit' in row['error'], row
    assert 2.0 <= float(row['run_wall_s']) < 6.0, row
    assert time.monotonic() - t0 < 120


def test_ctrl_c_keeps_the_finished_rows(tmp_path):
    out = tmp_path / 'out'
    proc = start_campaign(FIG3A, '--repeats', '6', '--workers', '1', '--out', str(out))
    try:
        wait_for(lambda: (out / 'runs.csv').is_file() and len(rows(out)) >= 1, 240, 'a first row')
        proc.send_signal(signal.SIGINT)
        code, stdout, err = finish(proc, 60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 0, err
    assert 'interrupted' in err and 'Traceback' not in err, err
    kept = rows(out)
    assert 1 <= len(kept) < 6 and all(r['status'] == 'ran' for r in kept)
    args = campaign.build_parser().parse_args([FIG3A, '--repeats', '6', '--out', str(out)])
    left = [s for s in campaign.plan(args).specs if s['key'] not in {r['key'] for r in kept}]
    assert len(left) == 6 - len(kept)                      # a rerun runs only the rest


def test_the_run_server_forks_a_run_that_exits_with_its_own_code_and_output(tmp_path):
    """The worker's run server (imports and kernels loaded once) forks each run: a bad scene gives
    run_scenario's exit 2 and its one line on the run's own stderr file; the server then runs the
    next request, and ends when its input closes."""
    from uv_sim.tools.campaign_run import RunServer
    server = RunServer()
    try:
        for i in range(2):
            req = {'argv': ['--scene', str(tmp_path / 'no_such_scene.yaml'), '--json'], 'cwd': str(tmp_path),
                   'env': {'ROS_DOMAIN_ID': '150'}, 'stdout': str(tmp_path / f'out{i}'),
                   'stderr': str(tmp_path / f'err{i}')}
            pids = []
            code, cpu = server.run(req, 120.0, pids.append)
            assert code == 2 and cpu is not None and cpu >= 0.0
            assert pids and pids[0] != server.proc.pid
            err = (tmp_path / f'err{i}').read_text().strip().splitlines()
            assert len(err) == 1 and err[0].startswith('run_scenario: '), err
    finally:
        server.close()
    assert server.proc.returncode == 0


def test_fresh_processes_past_the_time_limit_are_killed_with_their_cpu(tmp_path):
    out = tmp_path / 'out'
    code, stdout, err = finish(start_campaign(FIG3A, '--workers', '1', '--time-limit', '2', '--fresh-processes',
                                              '--out', str(out)), 120)
    assert code == 1, err
    (row,) = rows(out)
    assert row['status'] == 'error' and 'time limit' in row['error'], row
    assert 2.0 <= float(row['run_wall_s']) < 6.0 and float(row['run_cpu_s']) > 0.0, row
