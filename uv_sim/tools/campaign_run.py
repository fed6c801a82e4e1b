"""One run of a campaign, done on a worker: the scenario as its own process, in its own ROS domain.

:func:`execute` takes a run's spec (plain data: the scene's text, parameters, limits) and returns
its table row.  The run is ``python -m uv_sim.tools.scenario --json`` (what ``run_scenario`` does)
started in a new session with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID``
that no other run on this machine holds at the same time (a lock file per id, held while the run
lasts, released by the kernel if the worker dies); it dies with its worker (``PR_SET_PDEATHSIG``),
and is killed, with its process group, at the wall-clock time limit.  No rclpy, no Dask here.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import json
import os
import resource
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import yaml

from uv_sim.scene import SceneError, parse_scene
from uv_sim.tools.result import THREE_D_KEYS, ScenarioResult
from uv_sim.tools.scene_gen import optimal_length_m, static_part

LOCK_DIR = Path(tempfile.gettempdir()) / 'uv_campaign_domains'
# Every key of the result JSON, as table columns (planning_ms flattened).
# (``scene``, the scene's name, is the row's own column.)
RESULT_COLUMNS = tuple(k for k in ScenarioResult.__dataclass_fields__ if k not in ('scene', 'trajectory', 'is_3d',
                                                                                    'planning_ms')) + \
    ('planning_ms_median', 'planning_ms_max')
STATUS_OK, STATUS_ERROR, STATUS_UNSOLVABLE = 'ran', 'error', 'unsolvable'


class NoDomainFree(RuntimeError):
    """Every ROS domain id of the campaign's range is held by another run on this machine."""


@contextlib.contextmanager
def domain_lease(ids: Sequence[int], wait_s: float = 60.0) -> Iterator[int]:
    """A ROS domain id of ``ids`` that no other run on this machine holds, held until the block
    ends (an exclusive ``flock`` on a file per id: the kernel drops it when the holder dies).
    """
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + wait_s
    start = os.getpid() % max(len(ids), 1)
    while True:
        for i in range(len(ids)):
            dom = ids[(start + i) % len(ids)]
            fd = os.open(LOCK_DIR / f'{dom}.lock', os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            try:
                yield dom
            finally:
                fcntl.flock(fd, fcntl.LOCK_UN)
                os.close(fd)
            return
        if time.monotonic() > deadline:
            raise NoDomainFree(f'all {len(ids)} ROS domain ids held by other runs for {wait_s:g} s')
        time.sleep(0.2)


def _die_with_parent() -> None:
    """In the child before exec: SIGKILL when the worker that started it dies (Linux)."""
    with contextlib.suppress(Exception):
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG


def command(spec: dict[str, Any], scene_file: str) -> list[str]:
    """The ``run_scenario`` arguments of a run (after the program name)."""
    args = ['--scene', scene_file, '--json', '--quiet', '--timeout-s', f'{spec["sim_timeout_s"]:g}']
    if spec.get('params_dir'):
        args += ['--params-dir', str(spec['params_dir'])]
    for node, values in sorted(spec['overrides'].items()):
        for name, value in sorted(values.items()):
            args += ['--set', f'{node}.{name}={_yaml_value(value)}']
    return args


def _yaml_value(value: Any) -> str:
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    return text.removesuffix('\n...').removesuffix('...').strip()


def reproduce_command(spec: dict[str, Any]) -> str:
    """The shell command that runs this run alone (the scene file as the campaign wrote it)."""
    import shlex
    args = command(spec, spec['scene_file'])
    args = [a for a in args if a != '--quiet']
    return 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST run_scenario ' + ' '.join(shlex.quote(a) for a in args)


def base_row(spec: dict[str, Any]) -> dict[str, Any]:
    """The columns a row has whatever happened: what the run is."""
    row = {'key': spec['key'], 'scene': spec['scene_name'], 'scene_file': spec['scene_file'],
           'scene_hash': spec['scene_hash'], 'scene_seed': spec.get('scene_seed'), 'seed': spec['seed'],
           'repeat': spec['repeat'], 'dim': spec['dim'], 'config': spec['config'],
           'params': json.dumps(spec['overrides'], sort_keys=True)}
    row.update({f'sweep.{k}': v for k, v in spec['sweep'].items()})
    row.update({k: None for k in RESULT_COLUMNS})
    row.update({'status': STATUS_ERROR, 'error': '', 'optimal_length_m': None, 'solvable': None,
                'run_wall_s': None, 'run_cpu_s': None, 'worker': f'{socket.gethostname()}:{os.getpid()}',
                'domain_id': None, 'attempt': spec.get('attempt', 1), 'retryable': False,
                'command': reproduce_command(spec)})
    return row


def execute(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one campaign run on this worker and return its row (never raises for the run's own
    failures: a bad scene, a run that exits without a result, is killed or passes its time limit
    are the row's ``error``; ``retryable`` says the run was killed from outside).
    """
    row = base_row(spec)
    if spec.get('running_dir'):
        with contextlib.suppress(OSError):
            Path(spec['running_dir']).mkdir(parents=True, exist_ok=True)
            (Path(spec['running_dir']) / f'{spec["key"]}.worker').write_text(str(os.getpid()))
    try:
        data = yaml.safe_load(spec['scene_text'])
        length = optimal_length_m(parse_scene(static_part(data), spec['scene_name']), spec['passing_m'])
    except (SceneError, yaml.YAMLError, TypeError, ValueError) as exc:
        row['error'] = f'scene: {exc}'
        return row
    row['optimal_length_m'] = length
    row['solvable'] = length is not None
    if length is None and spec.get('skip_unsolvable'):
        row['status'] = STATUS_UNSOLVABLE
        return row
    with tempfile.TemporaryDirectory(prefix='uv_campaign_') as tmp:
        scene_file = Path(tmp) / f'{spec["scene_name"]}.yaml'
        scene_file.write_text(spec['scene_text'], encoding='utf-8')
        try:
            with domain_lease(spec['domains']) as dom:
                row['domain_id'] = dom
                _run(spec, str(scene_file), tmp, dom, row)
        except NoDomainFree as exc:
            row['error'] = str(exc)
            row['retryable'] = True
    return row


def _run(spec: dict[str, Any], scene_file: str, cwd: str, domain_id: int, row: dict[str, Any]) -> None:
    import uv_sim
    source_root = str(Path(uv_sim.__file__).resolve().parent.parent)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=os.pathsep.join([source_root] + [p for p in os.environ.get('PYTHONPATH', '').split(
                   os.pathsep) if p]))
    cmd = [sys.executable, '-m', 'uv_sim.tools.scenario'] + command(spec, scene_file)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_die_with_parent)
    if spec.get('running_dir'):
        with contextlib.suppress(OSError):
            (Path(spec['running_dir']) / f'{spec["key"]}.run').write_text(str(proc.pid))
    try:
        out, err = proc.communicate(timeout=spec['time_limit_s'])
        timed_out = False
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        timed_out = True
    row['run_wall_s'] = round(time.monotonic() - t0, 3)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    row['run_cpu_s'] = round((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), 3)
    if timed_out:
        row['error'] = f'time limit: killed after {spec["time_limit_s"]:g} s of wall time'
        return
    result = _last_json(out)
    if result is None:
        last = next((ln for ln in reversed(err.splitlines()) if ln.strip()), '')
        if proc.returncode < 0:
            row['error'] = f'killed by signal {-proc.returncode} ({signal.Signals(-proc.returncode).name})'
            row['retryable'] = True
        else:
            row['error'] = f'exit {proc.returncode}: {last[-500:]}' if last else f'exit {proc.returncode}, no result'
        return
    planning = result.pop('planning_ms', {}) or {}
    for k in RESULT_COLUMNS:
        if k in result:
            row[k] = result[k]
    row['planning_ms_median'] = planning.get('median')
    row['planning_ms_max'] = planning.get('max')
    row['status'] = STATUS_OK


def _last_json(out: str) -> dict[str, Any] | None:
    for line in reversed(out.splitlines()):
        line = line.strip()
        if line.startswith('{'):
            try:
                value = json.loads(line)
            except json.JSONDecodeError:
                return None
            return value if isinstance(value, dict) else None
    return None


__all__ = ['RESULT_COLUMNS', 'THREE_D_KEYS', 'execute', 'base_row', 'reproduce_command', 'domain_lease']
