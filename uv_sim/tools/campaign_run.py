"""One run of a campaign, done on a worker: the scenario as its own process, in its own ROS domain.

:func:`execute` takes a run's spec (plain data: the scene's text, parameters, limits) and returns
its table row.  The run is ``run_scenario --json`` on the scene, a process of its own in a new
session with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` that no other run
on this machine holds at the same time (a lock file per id, held while the run lasts, released by
the kernel if the worker dies); it dies with its worker (``PR_SET_PDEATHSIG``), and is killed,
with its process group, at the wall-clock time limit.  By default the process is forked from the
worker's run server (:mod:`uv_sim.tools.campaign_server`: the package imported and its kernels
loaded once per worker, not once per run); with the spec's ``fork`` false it is a fresh
``python -m uv_sim.tools.scenario``.  No rclpy, no Dask here.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import yaml

from uv_sim.scene import SceneError, parse_scene
from uv_sim.tools.campaign_server import die_with_parent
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


def _source_env(domain_id: int | None) -> dict[str, str]:
    """The environment of a run (or of the run server): this package's sources first on the path,
    DDS on this machine only, and the run's ROS domain.
    """
    import uv_sim
    source_root = str(Path(uv_sim.__file__).resolve().parent.parent)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=os.pathsep.join([source_root] + [p for p in os.environ.get('PYTHONPATH', '').split(
                   os.pathsep) if p]))
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    return env


class RunServerGone(RuntimeError):
    """The run server ended (killed, or it failed to start)."""


class RunServer:
    """A worker's run server (:mod:`uv_sim.tools.campaign_server`): a process that imported the
    package and loaded its kernels once and forks each run.  It is started when the worker starts
    (the campaign's worker plugin) or at the first run, dies with the worker (``PR_SET_PDEATHSIG``,
    and the end of its input), and is started again after it died.
    """

    READY_S = 600.0        # a cold numba cache compiles every kernel first [s]

    def __init__(self) -> None:
        from uv_sim.tools.campaign_server import Lines
        self.proc = subprocess.Popen([sys.executable, '-m', 'uv_sim.tools.campaign_server'], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=_source_env(None),
                                     cwd=tempfile.gettempdir(), start_new_session=True,
                                     preexec_fn=die_with_parent)
        self.lines = Lines(self.proc.stdout.fileno())
        self.ready = False

    def alive(self) -> bool:
        return self.proc.poll() is None and not self.lines.eof

    def _read(self, timeout_s: float) -> dict[str, Any]:
        """The server's next message; TimeoutError past ``timeout_s``, RunServerGone at its end."""
        import select
        deadline = time.monotonic() + timeout_s
        while True:
            msg = self.lines.pending()
            if msg is not None:
                return msg
            if self.lines.eof:
                raise RunServerGone('the run server ended')
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.lines.fd], [], [], left)[0]:
                raise TimeoutError
            self.lines.fill()

    def wait_ready(self) -> None:
        if not self.ready:
            try:
                self._read(self.READY_S)
            except TimeoutError:
                self.close()
                raise RunServerGone(f'the run server was not ready within {self.READY_S:g} s') from None
            self.ready = True

    def run(self, request: dict[str, Any], time_limit_s: float, started: Any) -> tuple[int | None, float | None]:
        """Fork one run; (its exit code — negative: the signal that ended it —, its CPU [s]), or
        (None, None) when it passed ``time_limit_s`` and was killed with its process group.
        ``started(pid)`` is called once it runs.
        """
        from uv_sim.tools.campaign_server import send
        self.wait_ready()
        try:
            send(self.proc.stdin.fileno(), request)
        except OSError:
            raise RunServerGone('the run server ended') from None
        pid = int(self._read(60.0)['pid'])
        t0 = time.monotonic()
        started(pid)
        try:
            msg = self._read(max(time_limit_s - (time.monotonic() - t0), 0.0))
        except TimeoutError:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
            try:
                self._read(30.0)
            except TimeoutError:
                self.close()
            return None, None
        return os.waitstatus_to_exitcode(int(msg['status'])), float(msg['cpu_s'])

    def end(self) -> None:
        """Close the server's input (it ends a run still going and exits), not waiting for it."""
        with contextlib.suppress(OSError):
            self.proc.stdin.close()

    def close(self) -> None:
        """End the server (its input closed: it ends a run still going), reaped."""
        self.end()
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        with contextlib.suppress(OSError):
            self.proc.stdout.close()


_LOCAL = threading.local()                 # the run server of this thread's worker (one thread a worker)
_ALL: list[RunServer] = []                 # every run server this process started
_ALL_LOCK = threading.Lock()
_SPARE: list[RunServer] = []               # started before the workers, taken by their first runs
_GONE = '\0the run server ended'     # the stderr of a run whose server died under it


def start_server() -> RunServer:
    """The run server of the calling thread (a worker's thread), started (warming in the
    background) if it is not running.
    """
    server = getattr(_LOCAL, 'server', None)
    if server is None or not server.alive():
        if server is not None:
            stop_server()
        with _ALL_LOCK:
            server = _SPARE.pop() if _SPARE else None
        if server is None or not server.alive():
            server = RunServer()
        _LOCAL.server = server
        with _ALL_LOCK:
            _ALL.append(server)
    return server


def prestart_servers(n: int) -> None:
    """Start ``n`` run servers now, for this process's workers to take (a local cluster's workers
    are threads here): they warm while the cluster starts.
    """
    servers = [RunServer() for _ in range(n)]
    with _ALL_LOCK:
        _SPARE.extend(servers)


def stop_server() -> None:
    """End the calling thread's run server."""
    server = getattr(_LOCAL, 'server', None)
    if server is not None:
        _LOCAL.server = None
        server.close()
        with _ALL_LOCK, contextlib.suppress(ValueError):
            _ALL.remove(server)


def stop_all_servers() -> None:
    """End every run server of this process (its workers end): a run still going is ended too."""
    with _ALL_LOCK:
        servers = list(_ALL) + list(_SPARE)
        _ALL.clear()
        _SPARE.clear()
    for server in servers:
        server.end()
    for server in servers:
        server.close()


def _run(spec: dict[str, Any], scene_file: str, cwd: str, domain_id: int, row: dict[str, Any]) -> None:
    args = command(spec, scene_file)
    t0 = time.monotonic()
    if spec.get('fork', True):
        code, cpu, out, err, t0 = _forked(spec, args, cwd, domain_id, row)
    else:
        code, cpu, out, err = _exec(spec, args, cwd, domain_id)
    row['run_wall_s'] = round(time.monotonic() - t0, 3)
    if cpu is not None:
        row['run_cpu_s'] = round(cpu, 3)
    if code is None:
        if err is _GONE:
            row['error'] = 'the run server died during the run'
            row['retryable'] = True
        else:
            row['error'] = f'time limit: killed after {spec["time_limit_s"]:g} s of wall time'
        return
    result = _last_json(out)
    if result is None:
        last = next((ln for ln in reversed(err.splitlines()) if ln.strip()), '')
        if code < 0:
            row['error'] = f'killed by signal {-code} ({signal.Signals(-code).name})'
            row['retryable'] = True
        else:
            row['error'] = f'exit {code}: {last[-500:]}' if last else f'exit {code}, no result'
        return
    planning = result.pop('planning_ms', {}) or {}
    for k in RESULT_COLUMNS:
        if k in result:
            row[k] = result[k]
    row['planning_ms_median'] = planning.get('median')
    row['planning_ms_max'] = planning.get('max')
    row['status'] = STATUS_OK


def _note(spec: dict[str, Any], what: str, pid: int) -> None:
    """``.running/KEY.worker`` (the process whose death costs the run: the run server, or the
    worker) and ``KEY.run`` (the run's process): pids for the one who wants to kill them.
    """
    if spec.get('running_dir'):
        with contextlib.suppress(OSError):
            Path(spec['running_dir']).mkdir(parents=True, exist_ok=True)
            (Path(spec['running_dir']) / f'{spec["key"]}.{what}').write_text(str(pid))


def _forked(spec: dict[str, Any], args: list[str], cwd: str, domain_id: int, row: dict[str, Any]
            ) -> tuple[int | None, float | None, str, str, float]:
    """The run forked by this worker's run server: (exit code or None, CPU [s], stdout, stderr,
    its start on the monotonic clock).
    """
    server = start_server()
    try:
        server.wait_ready()
    except RunServerGone:
        stop_server()
        code, cpu, out, err = _exec(spec, args, cwd, domain_id)     # no server here: the run as a process
        return code, cpu, out, err, time.monotonic()
    _note(spec, 'worker', server.proc.pid)
    row['worker'] = f'{socket.gethostname()}:{server.proc.pid}'
    t0 = time.monotonic()
    files = {'stdout': str(Path(cwd) / 'run.out'), 'stderr': str(Path(cwd) / 'run.err')}
    request = {'argv': args, 'cwd': cwd, 'env': {'ROS_DOMAIN_ID': str(domain_id),
                                                 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}, **files}
    try:
        code, cpu = server.run(request, spec['time_limit_s'], lambda pid: _note(spec, 'run', pid))
    except (RunServerGone, TimeoutError, KeyError, ValueError):
        stop_server()
        return None, None, '', _GONE, t0
    out, err = (Path(files[k]).read_text(encoding='utf-8', errors='replace') if Path(files[k]).is_file() else ''
                for k in ('stdout', 'stderr'))
    return code, cpu, out, err, t0


def _exec(spec: dict[str, Any], args: list[str], cwd: str, domain_id: int
          ) -> tuple[int | None, float | None, str, str]:
    """The run as a fresh ``python -m uv_sim.tools.scenario`` process: (exit code or None past
    the time limit, CPU [s], stdout, stderr).  Its CPU is its own (``wait4``), not that of every
    child of this process: the local cluster's workers are threads of one process.
    """
    from uv_sim.tools.campaign_server import wait_run
    cmd = [sys.executable, '-m', 'uv_sim.tools.scenario'] + args
    files = [Path(cwd) / 'run.out', Path(cwd) / 'run.err']
    with files[0].open('wb') as out, files[1].open('wb') as err:
        proc = subprocess.Popen(cmd, cwd=cwd, env=_source_env(domain_id), stdout=out, stderr=err,
                                stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=die_with_parent)
    _note(spec, 'worker', os.getpid())
    _note(spec, 'run', proc.pid)
    status, cpu = wait_run(proc.pid, spec['time_limit_s'])
    proc.returncode = 0 if status is None else os.waitstatus_to_exitcode(status)    # reaped: Popen must not wait
    text = [f.read_text(encoding='utf-8', errors='replace') for f in files]
    return (None if status is None else proc.returncode), cpu, text[0], text[1]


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
