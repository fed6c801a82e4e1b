"""``run_campaign``: many scenario runs on Dask distributed, one row each in a table, a summary, plots.

    run_campaign [SCENE_OR_GLOB ...] [--random N --seed S --dim 2|3 --moving K ...]
                 [--params-dir DIR] [--set NODE.PARAM=V] [--sweep NODE.PARAM=V1,V2,...]
                 [--sweep NODE.PARAM=LO:HI:random:K] [--repeats K] [--workers N | --scheduler ADDR]
                 [--time-limit S] --out DIR

Every run is ``run_scenario`` on one scene with one set of parameters, as its own process in its
own ROS domain, on a Dask worker (``uv_sim.tools.campaign_run``), forked from the worker's run
server (``uv_sim.tools.campaign_server``: the package imported and its kernels loaded once per
worker) unless ``--fresh-processes``; a local cluster of ``--workers`` workers of one thread (threads
of this process: a run is a process of its own) by default, a running scheduler with
``--scheduler``.  A run whose worker (or run server) dies is run once more, then recorded as
failed; a run past its time limit is killed.  Rows go to ``DIR/runs.csv`` as they come and to
``DIR/runs.parquet``; the same ``--out`` again runs only what is missing.  Exit codes: 0 the
campaign ran (whatever the runs did; also after Ctrl-C, which keeps every finished row), 1 some
runs failed to run, 2 bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import glob
import hashlib
import itertools
import json
import logging
import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from uv_sim.tools.run_config import NODE_NAMES, BadInput, check_overrides, check_params_dir, parse_overrides

DEFAULT_DOMAINS = '1-101'
RUN_SERVER_PLUGIN = 'uv-campaign-run-server'      # the Dask worker plugin that starts the run servers
PARQUET_EVERY_S = 60.0      # runs.parquet rewritten from runs.csv at most this often, and at the end [s]

#: Set by SIGINT/SIGTERM: the runs loop stops, keeping every finished row.
STOP = threading.Event()


@dataclass(frozen=True)
class Sweep:
    """One swept parameter (or several tied together: they take the same value) and its values."""

    names: tuple[str, ...]        # 'node.param'
    values: tuple[Any, ...]

    @property
    def name(self) -> str:
        return self.names[0]

    def overrides(self, value: Any) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}
        for name in self.names:
            node, _, param = name.partition('.')
            out.setdefault(node, {})[param] = value
        return out


def parse_sweep(text: str, seed: int) -> Sweep:
    """``node.param=v1,v2,...``, ``node.param=lo:hi:K`` (K evenly spaced) or
    ``node.param=lo:hi:random:K`` (K drawn uniformly, seeded by ``seed``); ``a.p,b.q=...`` sweeps
    both together (e.g. the planner's and the mapper's passing distance).
    """
    key, sep, raw = text.partition('=')
    names = tuple(k.strip() for k in key.split(','))
    for name in names:
        node, dot, param = name.partition('.')
        if not sep or not dot or node not in NODE_NAMES or not param or not raw:
            raise BadInput(f'--sweep {text!r}: expected NODE.PARAM[,NODE.PARAM]=V1,V2,... or '
                           f'NODE.PARAM=LO:HI[:random]:K with NODE one of {", ".join(NODE_NAMES)}')
    parts = raw.split(':')
    try:
        if len(parts) in (3, 4) and (len(parts) == 3 or parts[2] == 'random'):
            lo, hi, k = float(parts[0]), float(parts[1]), int(parts[-1])
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi and 1 <= k <= 10_000):
                raise ValueError
            if len(parts) == 4:
                import numpy as np
                rng = np.random.default_rng([seed, int(hashlib.sha256(key.encode()).hexdigest()[:8], 16)])
                values = tuple(round(float(v), 6) for v in rng.uniform(lo, hi, k))
            else:
                values = tuple(round(lo + (hi - lo) * i / max(k - 1, 1), 6) for i in range(k))
        elif ':' in raw:
            raise ValueError
        else:
            values = tuple(yaml.safe_load(v) for v in raw.split(','))
    except (ValueError, yaml.YAMLError):
        raise BadInput(f'--sweep {text!r}: values must be V1,V2,... (YAML each) or LO:HI:K or '
                       f'LO:HI:random:K (LO <= HI numbers, 1 <= K <= 10000)') from None
    if len(set(map(repr, values))) != len(values):
        raise BadInput(f'--sweep {text!r}: a value is given twice')
    return Sweep(names, values)


def sweep_product(sweeps: list[Sweep]) -> list[dict[str, Any]]:
    """Every combination of the sweeps' values (the product), as {'node.param': value} (tied
    parameters under the first one's name); one empty combination without sweeps.
    """
    return [dict(zip([s.name for s in sweeps], combo)) for combo in itertools.product(*[s.values for s in sweeps])]


def config_label(combo: dict[str, Any]) -> str:
    return ' '.join(f'{k}={v}' for k, v in combo.items()) or 'defaults'


def seeds_range(text: str) -> tuple[int, int]:
    lo, _, hi = text.partition('-')
    return int(lo), int(hi or lo)


def parse_domains(text: str) -> list[int]:
    """``60-99,150-199`` → the ROS domain ids the runs may use."""
    ids: list[int] = []
    try:
        for part in text.split(','):
            lo, hi = seeds_range(part)
            ids += range(lo, hi + 1)
    except ValueError:
        raise BadInput(f'--domains {text!r}: want ranges like 60-99,150-199') from None
    if not ids or min(ids) < 0 or max(ids) > 232:
        raise BadInput(f'--domains {text!r}: ROS domain ids are 0 .. 232')
    return sorted(set(ids))


def scene_files(patterns: list[str]) -> list[Path]:
    """Files, folders (their ``*.yaml``) and globs → scene files; :class:`BadInput` for one that
    names nothing.
    """
    out: list[Path] = []
    for pat in patterns:
        p = Path(pat)
        if p.is_file():
            out.append(p)
        elif p.is_dir():
            found = sorted(p.glob('*.yaml'))
            if not found:
                raise BadInput(f'{pat}: a folder without *.yaml scene files')
            out += found
        elif glob.has_magic(pat):
            found = sorted(Path(f) for f in glob.glob(pat, recursive=True) if Path(f).is_file())
            if not found:
                raise BadInput(f'{pat}: no file matches')
            out += found
        else:
            raise BadInput(f'{pat}: no such scene file')
    return out


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='run_campaign', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('scenes', nargs='*', metavar='SCENE_OR_GLOB', help='scene files, folders or globs')
    g = ap.add_argument_group('generated scenes (uv_sim.tools.scene_gen)')
    g.add_argument('--random', type=int, default=0, metavar='N', help='N generated scenes')
    g.add_argument('--seed', type=int, default=0, help='first generator seed (seeds S .. S+N-1)')
    g.add_argument('--dim', type=int, default=2, choices=(2, 3), help='2-D or 3-D scenes')
    g.add_argument('--moving', type=int, default=0, metavar='K', help='moving obstacles per scene')
    g.add_argument('--obstacles', default='4-11', metavar='LO-HI', help='static obstacles per scene')
    g.add_argument('--size', type=float, default=30.0, help='side of a generated scene [m]')
    g.add_argument('--current', type=float, nargs=2, default=(0.0, 0.0), metavar=('EAST', 'NORTH'),
                   help='ocean current [m/s] (every run)')
    g.add_argument('--noise', type=float, default=0.0, help='force disturbance sigma [N] (every run)')
    g.add_argument('--run-unsolvable', action='store_true',
                   help='run generated scenes without a 2 m-clear way too (default: listed, not run)')
    ap.add_argument('--params-dir', help='folder of <node>.yaml parameter files (default: config/, '
                    'config/3d/ for 3-D scenes)')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override a parameter in every run (repeatable)')
    ap.add_argument('--sweep', action='append', default=[], metavar='NODE.PARAM=VALUES',
                    help='V1,V2,... or LO:HI:K or LO:HI:random:K; several sweeps: their product')
    ap.add_argument('--repeats', type=int, default=1, metavar='K',
                    help='runs per scene and configuration, noise seeds --run-seed + 0 .. K-1')
    ap.add_argument('--run-seed', type=int, default=0, help='first seed of the simulator noises')
    ap.add_argument('--workers', type=int, default=None, help='local cluster of N worker processes '
                    '(default: the number of cores)')
    ap.add_argument('--scheduler', help='a running Dask scheduler, e.g. tcp://HOST:8786')
    ap.add_argument('--time-limit', type=float, default=600.0, metavar='S',
                    help='wall-clock limit of one run [s]; past it the run is killed')
    ap.add_argument('--timeout-s', type=float, default=240.0, help='simulated-time limit of one run [s]')
    ap.add_argument('--domains', default=DEFAULT_DOMAINS, metavar='RANGES',
                    help=f'ROS domain ids the runs may take, one per run at a time (default {DEFAULT_DOMAINS})')
    ap.add_argument('--retry-failed', action='store_true', help='run again the rows that failed to run')
    ap.add_argument('--fresh-processes', action='store_true',
                    help='start each run as a fresh python process (default: forked from the worker\'s '
                    'run server, which imported the package and loaded its kernels once)')
    ap.add_argument('--out', required=True, help='output folder (the same one again resumes)')
    ap.add_argument('--quiet', action='store_true', help='no progress bar')
    return ap


@dataclass
class Plan:
    """What a campaign will run."""

    specs: list[dict[str, Any]]
    sweeps: list[Sweep]
    out: Path
    unsolvable_note: str = ''


def plan(args: argparse.Namespace) -> Plan:
    """Check every input and expand the campaign into run specs (:class:`BadInput` at the first
    problem).
    """
    from uv_sim.tools.run_config import default_params_dir, load_scene_input
    from uv_sim.tools.runner import declared_parameters
    from uv_sim.tools.scene_gen import GenOptions, random_scene, scene_hash

    if args.random < 0 or args.repeats < 1:
        raise BadInput('--random must be >= 0 and --repeats >= 1')
    if not args.scenes and not args.random:
        raise BadInput('nothing to run: give scene files or globs, or --random N')
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise BadInput(f'--time-limit {args.time_limit}: want a positive number of seconds')
    if not (math.isfinite(args.timeout_s) and args.timeout_s > 0):
        raise BadInput(f'--timeout-s {args.timeout_s}: want a positive number of seconds')
    if args.workers is not None and args.workers < 1:
        raise BadInput(f'--workers {args.workers}: want at least 1')
    if args.workers is not None and args.scheduler:
        raise BadInput('--workers and --scheduler: give one (the scheduler has its own workers)')
    domains = parse_domains(args.domains)
    out = _check_out(Path(args.out))
    tables = declared_parameters()
    fixed = parse_overrides(args.set)
    check_overrides(fixed, tables)
    sweeps = [parse_sweep(s, args.seed) for s in args.sweep]
    every = [n for s in sweeps for n in s.names]
    if len(set(every)) != len(every):
        raise BadInput('--sweep: a parameter is swept twice')
    for s in sweeps:
        for v in s.values:
            trial = s.overrides(v)
            try:
                check_overrides(trial, tables)
            except BadInput as exc:
                raise BadInput(str(exc).replace('--set ', '--sweep ', 1)) from None
    combos = sweep_product(sweeps)
    # run_scenario's own default for 2-D scenes (no --params-dir), the package's config/3d for 3-D
    if args.params_dir:
        given = str(check_params_dir(args.params_dir, tables).resolve())
        params_dirs: dict[int, str | None] = {2: given, 3: given}
    else:
        check_params_dir(None, tables)
        params_dirs = {2: None, 3: str(check_params_dir(default_params_dir() / '3d', tables).resolve())}

    scenes: list[dict[str, Any]] = []          # name, text, file, dim, scene_seed, generated
    for f in scene_files(args.scenes):
        scene = load_scene_input(f)
        scenes.append({'name': scene.name, 'text': f.read_text(encoding='utf-8'), 'file': str(f.resolve()),
                       'dim': 3 if scene.is_3d else 2, 'scene_seed': None, 'generated': False})
    gen_over: dict[str, dict[str, Any]] = {}
    if args.random:
        try:
            lo, hi = seeds_range(args.obstacles)
            opts = GenOptions(dim=args.dim, size_m=args.size, obstacles=(lo, hi), moving=args.moving,
                              current_mps=tuple(args.current), noise_n=args.noise)
        except ValueError as exc:
            raise BadInput(f'generated scenes: {exc}') from None
        gen_over = opts.overrides()
        check_overrides(gen_over, tables)
        (out / 'scenes').mkdir(exist_ok=True)
        for seed in range(args.seed, args.seed + args.random):
            data = random_scene(seed, opts)
            text = yaml.safe_dump(data, sort_keys=False)
            path = out / 'scenes' / f'{data["name"]}.yaml'
            if not path.is_file() or path.read_text(encoding='utf-8') != text:
                path.write_text(text, encoding='utf-8')
            scenes.append({'name': data['name'], 'text': text, 'file': str(path.resolve()), 'dim': args.dim,
                           'scene_seed': seed, 'generated': True})
    passing = _passing_distance(fixed)
    specs = []
    for sc in scenes:
        for combo in combos:
            for r in range(args.repeats):
                seed = args.run_seed + r
                over = copy.deepcopy(gen_over if sc['generated'] else {})
                seeds = {'noise_seed': seed, 'radar_seed': seed}
                if sc['dim'] == 3:
                    seeds['sonar_seed'] = seed
                over.setdefault('vehicle_sim', {}).update(seeds)
                for node, values in fixed.items():
                    over.setdefault(node, {}).update(values)
                for sw in sweeps:
                    for node, values in sw.overrides(combo[sw.name]).items():
                        over.setdefault(node, {}).update(values)
                check_overrides(over, tables)       # ints for floats become floats, as in run_scenario
                pdir = params_dirs[sc['dim']]
                key_src = json.dumps({'scene': scene_hash(sc['text']), 'seed': seed, 'repeat': r, 'params': over,
                                      'params_dir': _dir_hash(Path(pdir) if pdir else default_params_dir()),
                                      'timeout_s': args.timeout_s},
                                     sort_keys=True)
                specs.append({
                    'key': hashlib.sha256(key_src.encode()).hexdigest()[:20], 'scene_name': sc['name'],
                    'scene_text': sc['text'], 'scene_file': sc['file'], 'scene_hash': scene_hash(sc['text']),
                    'scene_seed': sc['scene_seed'], 'dim': sc['dim'], 'seed': seed, 'repeat': r,
                    'config': config_label(combo), 'sweep': combo, 'overrides': over, 'params_dir': pdir,
                    'sim_timeout_s': args.timeout_s, 'time_limit_s': args.time_limit, 'domains': domains,
                    'passing_m': passing, 'skip_unsolvable': sc['generated'] and not args.run_unsolvable,
                    'running_dir': str(out / '.running'), 'fork': not args.fresh_processes})
    if len({s['key'] for s in specs}) != len(specs):
        raise BadInput('the same run is given twice (a scene listed twice?)')
    return Plan(specs, sweeps, out)


def _passing_distance(fixed: dict[str, dict[str, Any]]) -> float:
    return float(fixed.get('planner', {}).get('passing_distance_m', 2.0))


def _dir_hash(folder: Path) -> str:
    """A hash of a parameter folder's <node>.yaml files (a run is the same run only with them)."""
    h = hashlib.sha256()
    for name in NODE_NAMES:
        f = folder / f'{name}.yaml'
        if f.is_file():
            h.update(name.encode() + f.read_bytes())
    return h.hexdigest()[:16]


def _check_out(out: Path) -> Path:
    if out.exists() and not out.is_dir():
        raise BadInput(f'--out {out}: is a file; give a folder')
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f'.probe_{os.getpid()}'
        probe.write_text('')
        probe.unlink()
    except OSError as exc:
        raise BadInput(f'--out {out}: cannot write there ({exc.strerror})') from None
    return out


def columns_for(p: Plan) -> list[str]:
    from uv_sim.tools.campaign_run import base_row
    if p.specs:
        return list(base_row(p.specs[0]))
    return []


class Progress:
    """A tqdm bar on stderr (off when stderr is not a terminal or with --quiet)."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.bar = None
        self.failed = 0
        if not quiet and sys.stderr.isatty() and total:
            from tqdm import tqdm
            self.bar = tqdm(total=total, file=sys.stderr, unit='run', dynamic_ncols=True,
                            bar_format='{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, '
                                       '{rate_fmt}{postfix}]')

    def done(self, failed: bool) -> None:
        self.failed += failed
        if self.bar is not None:
            self.bar.set_postfix_str(f'failed {self.failed}', refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _client(args: argparse.Namespace) -> tuple[Any, Any]:
    """A Dask client on a local cluster or on the given scheduler.

    The local cluster's workers are threads of this process, one thread each (no worker processes,
    no nannies: a run is a process of its own, forked by its worker's run server, and the server is
    the process a kill or the out-of-memory killer can take, which costs only its run).  A task whose
    worker dies is not rescheduled by Dask (``allowed-failures`` 0, for the local cluster's
    scheduler): the campaign itself runs it once more.
    """
    import dask
    from distributed import Client, LocalCluster
    # worker-saturation 1: a worker holds only the task it runs, so one that dies takes no queued
    # run with it (each queued task on a dying worker would count a failure too)
    dask.config.set({'distributed.scheduler.allowed-failures': 0,
                     'distributed.scheduler.worker-saturation': 1.0,
                     'distributed.admin.tick.limit': '60s',
                     'distributed.scheduler.work-stealing': True,
                     # the runs are processes of their own: no sampling profiler over the worker threads
                     # (every 10 ms), and the system monitor less often (CPU the runs would not get)
                     'distributed.worker.profile.enabled': False,
                     'distributed.admin.system-monitor.interval': '2s'})
    if args.scheduler:
        try:
            return Client(args.scheduler, timeout='20s'), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise BadInput(f'--scheduler {args.scheduler}: cannot connect ({exc})') from None
    n = args.workers or os.cpu_count() or 1
    # memory_limit 0: no memory monitor (the workers' memory is small; the runs' is their own)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=False, dashboard_address=None,
                           memory_limit=0, silence_logs=logging.CRITICAL, scheduler_port=0)
    return Client(cluster), cluster


def _run_servers(client: Any) -> None:
    """Every worker (and each that joins later) starts its run server at once, so it warms while the
    first runs are handed out (:mod:`uv_sim.tools.campaign_server`).
    """
    from distributed.diagnostics.plugin import WorkerPlugin

    class RunServers(WorkerPlugin):
        name = RUN_SERVER_PLUGIN
        idempotent = True

        def setup(self, worker: Any) -> None:
            from uv_sim.tools.campaign_run import start_server
            worker.executors['default'].submit(start_server)      # in the thread that runs its runs

        def teardown(self, worker: Any) -> None:
            from uv_sim.tools.campaign_run import stop_all_servers
            stop_all_servers()

    client.register_plugin(RunServers())


def run(args: argparse.Namespace) -> int:
    """The campaign: plan, skip what is done, run the rest on Dask, table, summary, plots."""
    from uv_sim.tools import campaign_run
    from uv_sim.tools.campaign_table import Table, plot, summary

    p = plan(args)
    table = Table(p.out, columns_for(p))
    keys = {s['key'] for s in p.specs}
    if args.retry_failed:
        table.drop({r['key'] for r in table.rows if r.get('status') == campaign_run.STATUS_ERROR})
    done = table.done_keys & keys
    todo = [s for s in p.specs if s['key'] not in done]
    print(f'run_campaign: {len(p.specs)} runs, {len(done)} already in {p.out / "runs.csv"}, {len(todo)} to run',
          file=sys.stderr)
    interrupted = False
    failed = 0
    if todo:
        if not args.fresh_processes and not args.scheduler:
            campaign_run.prestart_servers(min(args.workers or os.cpu_count() or 1, len(todo)))
        client, cluster = _client(args)
        if not args.fresh_processes:
            _run_servers(client)
        progress = Progress(len(todo), args.quiet)
        futures: dict[Any, dict[str, Any]] = {}
        try:
            from distributed import as_completed
            # Only as many runs handed to Dask as the workers have threads (more as workers join):
            # a worker then holds just the run it works on, so one that dies costs only that run.
            waiting = list(reversed(todo))
            pending = as_completed([])

            def submit(spec: dict[str, Any]) -> None:
                fut = client.submit(campaign_run.execute, spec, key=f'run-{spec["key"]}-{spec.get("attempt", 1)}',
                                    pure=False)
                futures[fut] = spec
                pending.add(fut)

            def top_up() -> None:
                threads = max(sum(client.nthreads().values()), 1)
                while waiting and len(futures) < threads:
                    submit(waiting.pop())

            top_up()
            last_parquet = time.monotonic()

            def _take(fut: Any) -> None:
                nonlocal failed, last_parquet
                spec = futures.pop(fut)
                row = _row_of(fut, spec)
                if row.get('retryable') and spec.get('attempt', 1) == 1:
                    submit(dict(spec, attempt=2))
                    top_up()
                    return
                top_up()
                table.append(row)
                bad = row['status'] == campaign_run.STATUS_ERROR
                failed += bad
                progress.done(bad)
                if time.monotonic() - last_parquet > PARQUET_EVERY_S:
                    table.write_parquet()
                    last_parquet = time.monotonic()

            while not pending.is_empty():
                if STOP.is_set():
                    raise KeyboardInterrupt
                if not pending.has_ready():
                    time.sleep(0.1)                  # a signal sets STOP: seen within 0.1 s
                    continue
                for fut in pending.next_batch(block=False):
                    _take(fut)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            progress.close()
            with _quiet_shutdown():
                for f in list(futures):
                    f.cancel()
                campaign_run.stop_all_servers()          # this process's (the local workers'): runs ended
                if args.scheduler and not args.fresh_processes:
                    # the user's workers outlive the campaign: their servers (this campaign's code) end
                    with contextlib.suppress(Exception):
                        client.unregister_worker_plugin(RUN_SERVER_PLUGIN)
                client.close(timeout=10)
                if cluster is not None:
                    cluster.close(timeout=10)
            import shutil
            shutil.rmtree(p.out / '.running', ignore_errors=True)     # the runs' pid notes
    if table.rows:
        table.write_parquet()
        frame = table.frame()
        frame = frame[frame['key'].isin(keys)]
        print(summary(frame, _passing_distance(parse_overrides(args.set))))
        if len(frame):
            pics = plot(frame, p.out, [f'sweep.{s.name}' for s in p.sweeps])
            print(f'\ntable: {table.csv}, {table.parquet}; plots: {", ".join(str(x) for x in pics)}')
    if interrupted:
        print(f'run_campaign: interrupted; {len(table.done_keys & keys)} of {len(p.specs)} runs in '
              f'{table.csv}; the same command again runs the rest', file=sys.stderr)
        return 0
    return 1 if failed else 0


class _quiet_shutdown:
    """Silence Dask's log lines and errors while the cluster is closed (after a Ctrl-C too)."""

    def __enter__(self) -> None:
        self.level = logging.getLogger('distributed').level
        logging.getLogger('distributed').setLevel(logging.CRITICAL)

    def __exit__(self, *exc: Any) -> bool:
        logging.getLogger('distributed').setLevel(self.level)
        return exc[0] is not None and not issubclass(exc[0], (SystemExit,))


def _row_of(fut: Any, spec: dict[str, Any]) -> dict[str, Any]:
    """The row a finished future gives: its result, or a failed row naming what happened to it
    (its worker died: retryable).
    """
    from uv_sim.tools.campaign_run import base_row
    try:
        return fut.result()
    except Exception as exc:  # noqa: BLE001 - a worker died (KilledWorker), or the task raised
        row = base_row(spec)
        name = type(exc).__name__
        row['error'] = f'{name}: {str(exc).splitlines()[0] if str(exc) else ""}'[:500]
        row['worker'] = ''
        row['retryable'] = True
        return row


def main(argv: list[str] | None = None) -> None:
    """``run_campaign``: see the module docstring; exit 0/1/2."""
    import signal
    args = build_parser().parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

    def stop(signum: int, frame: Any) -> None:
        STOP.set()                               # not an exception: it could land in Dask's gc callback
    signal.signal(signal.SIGINT, stop)           # Ctrl-C: the runs loop stops within 0.1 s
    signal.signal(signal.SIGTERM, stop)          # kill (a batch system's stop) ends it as Ctrl-C does
    try:
        code = run(args)
    except BadInput as exc:
        print(f'run_campaign: {exc}', file=sys.stderr)
        sys.exit(2)
    sys.exit(code)


if __name__ == '__main__':
    main()
