"""The long-mission bench (issue 26): speed, CPU and memory on long scenes against fig3d, in one run.

    python bench/bench_long.py                     # every long scene, full runs (minutes each)
    python bench/bench_long.py --short             # 15 s of simulated time per run, 12 s CPU windows
    python bench/bench_long.py --scenes long/transit_1km --no-processes
    python bench/bench_long.py --sim-only          # bench_world_scale's simulator figures alone

Three parts, each against fig3d measured in the same run (figures from different runs do not compare
on a shared machine: ``/work/shared/measured.md``):

1. one process (``run_scenario --json`` in a fresh process): real-time factor = simulated / wall
   seconds, and simulated seconds per CPU second of the loop (less moved by other load), the outcome,
   and the process's peak memory (RSS); target: each long scene at least 0.8× fig3d's factor (a 3-D
   one against the 3-D reference, box_trap, measured in the same run when a 3-D scene is asked for);
2. four processes at real time (``bench/bench_cpu.py``'s ``start_processes``: the nodes of this
   tree, ``vehicle_sim`` owning ``/clock`` at factor 1): each vehicle-side node's % of one core over
   a window once the vehicle drives, and every node's peak RSS (``VmHWM`` of ``/proc/<pid>/status``)
   at the window's end; targets: the vehicle side's CPU no more than on fig3d, each node's peak
   memory on the 2 km scene within 1.2× of its fig3d figure;
3. the simulator alone (``bench_world_scale.py``): sweeps and steps against the obstacles near
   (now) and against all of them (before issue 26).

It runs on whatever the tree has.  A scene whose ``waypoints`` the tree's ``uv_sim.scene`` does not
parse yet runs as a copy without them (its goal alone: said in the table); a node that refuses a
scene (a fixed grid over 2 km × 2 km is 4e8 cells) is shown with its exit and its last log line.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'bench'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

LONG_SCENES = ['long/field_56x140', 'long/transit_1km', 'long/lawnmower_400m', 'long/seabed_transit_3d',
               'long/wide_2km']
REFERENCE = 'fig3d'
REFERENCE_3D = '3d/box_trap'           # a long 3-D scene is set against the 3-D reference scene
MEMORY_SCENE = 'long/wide_2km'

_WRAPPER = ('import resource, sys, time\n'
            'import uv_sim.tools.runner as R\n'
            'from uv_sim.tools.scenario import main\n'
            'watch, loop = R._watch, []\n'
            'def timed(*a, **k):\n'
            '    c = time.process_time()\n'
            '    try:\n        return watch(*a, **k)\n'
            '    finally:\n        loop.append(time.process_time() - c)\n'
            'R._watch = timed\n'
            'code = 0\n'
            'try:\n    main(sys.argv[1:])\n'
            'except SystemExit as e:\n    code = e.code\n'
            'print("MAXRSS_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\n'
            'print("LOOP_CPU_S", sum(loop), file=sys.stderr)\n'
            'sys.exit(code)\n')


def scene_path(name: str) -> Path:
    p = Path(name)
    return p if p.suffix == '.yaml' else ROOT / 'config' / 'scenes' / f'{name}.yaml'


def runnable(path: Path, tmp: Path) -> tuple[Path, str]:
    """The scene file this tree can load, and a note: the file itself, or a copy without its waypoints
    when ``uv_sim.scene`` refuses them.
    """
    from uv_sim.scene import SceneError, load_scene
    try:
        load_scene(path)
        return path, ''
    except SceneError as exc:
        if 'waypoints' not in str(exc):
            raise
    data = yaml.safe_load(path.read_text())
    n = len(data.pop('waypoints') or [])
    out = tmp / path.name
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out, f'goal only ({n} waypoints not parsed by this tree)'


def in_process(scene_file: Path, timeout_s: float, env: dict[str, str]) -> dict:
    """``run_scenario --json`` in a fresh process: its result, real-time factor and peak RSS [MiB]."""
    from uv_sim.scene import load_scene
    three_d = ['--params-dir', str(ROOT / 'config' / '3d')] if load_scene(scene_file).is_3d else []
    out = subprocess.run([sys.executable, '-c', _WRAPPER, '--scene', str(scene_file), '--json',
                          '--timeout-s', str(timeout_s), *three_d],
                         cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    rss = [int(line.split()[1]) for line in out.stderr.splitlines() if line.startswith('MAXRSS_KB')]
    loop = [float(line.split()[1]) for line in out.stderr.splitlines() if line.startswith('LOOP_CPU_S')]
    lines = [line for line in out.stdout.strip().splitlines() if line.startswith('{')]
    if not lines:
        tail = [line for line in out.stderr.strip().splitlines()
                if not line.startswith(('MAXRSS_KB', 'LOOP_CPU_S'))][-1:]
        return {'error': f'exit {out.returncode}: {tail[0][:160] if tail else "no output"}',
                'rss_mib': rss[0] / 1024 if rss else math.nan}
    r = json.loads(lines[-1])
    r['rtf'] = r['sim_time_s'] / r['wall_time_s'] if r['wall_time_s'] else math.nan
    r['rss_mib'] = rss[0] / 1024 if rss else math.nan
    r['rtf_cpu'] = r['sim_time_s'] / loop[0] if loop and loop[0] > 0 else math.nan
    return r


def reference_of(name: str, files: dict[str, tuple[Path, str]]) -> str:
    """The reference scene a scene is set against: box_trap for a 3-D one, fig3d otherwise."""
    from uv_sim.scene import load_scene
    return REFERENCE_3D if name != REFERENCE_3D and load_scene(files[name][0]).is_3d else REFERENCE


def last_line(log: Path) -> str:
    try:
        lines = [ln for ln in log.read_text(errors='replace').splitlines() if ln.strip()]
    except OSError:
        return ''
    return lines[-1][:200] if lines else ''


def four_processes(scene_file: Path, window_s: float, settle_s: float, env: dict[str, str],
                   log_dir: Path) -> dict:
    """The four nodes at real time (``bench_cpu.measure``): % of one core of each over a window once
    the vehicle drives (by ``/odom`` stamps), each one's peak RSS [MiB] at its end; a node that exits
    is reported as such, with its last log line.
    """
    from bench_cpu import NODES, NoDriving, measure
    try:
        cpu, info = measure(scene_file, window_s, settle_s, [], env, log_dir, start_wait_s=150.0)
    except NoDriving as e:
        return {'cpu': {}, 'rss_mib': e.rss_mib, 'error': 'a node exited' if e.exit_codes else 'no driving after 150 s',
                'exited': {n: f'exit {c}: {last_line(log_dir / f"{n}.log")}' for n, c in e.exit_codes.items()}}
    return {'cpu': cpu, 'rss_mib': info['rss_mib'], 'exited': {}, 'nodes': list(NODES),
            'window': {'wall_s': info['window_wall_s'], 'sim_s': info['window_sim_s'], 'ended': info['ended']}}


def fmt(v: float, spec: str = '.1f') -> str:
    return '—' if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenes', nargs='+', default=LONG_SCENES,
                    help='long scenes (names under config/scenes, or files); fig3d is always measured too')
    ap.add_argument('--short', action='store_true', help='15 s simulated per in-process run, 12 s CPU windows')
    ap.add_argument('--timeout-s', type=float, default=3600.0, help='simulated-time limit of a full run [s]')
    ap.add_argument('--window-s', type=float, default=25.0, help='CPU window of the four-process runs [s wall]')
    ap.add_argument('--settle-s', type=float, default=4.0, help='driving before the window [s]')
    ap.add_argument('--no-inprocess', action='store_true')
    ap.add_argument('--no-processes', action='store_true')
    ap.add_argument('--no-sim', action='store_true', help='skip the simulator-alone figures')
    ap.add_argument('--sim-only', action='store_true')
    ap.add_argument('--logs', help='folder for the node processes\' output (default: a temporary one)')
    ap.add_argument('--json', help='also write the figures to this file')
    args = ap.parse_args(argv)
    timeout_s = 15.0 if args.short else args.timeout_s
    window_s = 12.0 if args.short else args.window_s
    env = dict(os.environ)
    env['PYTHONPATH'] = str(ROOT) + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH') else '')
    names = [REFERENCE] + [s for s in args.scenes if s != REFERENCE]
    figures: dict = {'machine': {'cores': os.cpu_count(), 'load': os.getloadavg()[0]}, 'short': args.short}
    print(f'Machine: {os.uname().machine}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f} at the start'
          f'{"; short mode" if args.short else ""}')
    with tempfile.TemporaryDirectory(prefix='bench_long_') as tmp_s:
        tmp = Path(tmp_s)
        files = {n: runnable(scene_path(n), tmp) for n in names}
        if any(reference_of(n, files) == REFERENCE_3D for n in names) and REFERENCE_3D not in names:
            names.insert(1, REFERENCE_3D)
            files[REFERENCE_3D] = runnable(scene_path(REFERENCE_3D), tmp)
        if not (args.no_inprocess or args.sim_only):
            print()
            print(f'## One process (run_scenario, {"first " if args.short else "up to "}{timeout_s:g} s simulated)')
            print()
            print('(a 3-D scene against box_trap, every other against fig3d; sim / CPU: simulated seconds per '
                  'CPU second of the loop, less moved by other load than the real-time factor)')
            print()
            print('| scene | note | end | sim [s] | × real time | / reference (target >= 0.8) | sim / CPU '
                  '| / reference | peak RSS [MiB] | / reference |')
            print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
            runs = {}
            for n in names:
                r = in_process(files[n][0], timeout_s, env)
                runs[n] = r
                ref = runs.get(reference_of(n, files), {})
                if 'error' in r:
                    print(f'| {n} | {files[n][1]} | {r["error"]} | — | — | — | — | — | {fmt(r["rss_mib"], ".0f")} '
                          '| — |', flush=True)
                    continue
                ratio = r['rtf'] / ref['rtf'] if 'rtf' in ref else math.nan
                cpu_ratio = r['rtf_cpu'] / ref['rtf_cpu'] if 'rtf_cpu' in ref else math.nan
                print(f'| {n} | {files[n][1]} | {r["end_reason"]} | {r["sim_time_s"]:.0f} | {r["rtf"]:.1f} | '
                      f'{fmt(ratio, ".2f")} | {fmt(r["rtf_cpu"])} | {fmt(cpu_ratio, ".2f")} | '
                      f'{fmt(r["rss_mib"], ".0f")} | {fmt(r["rss_mib"] / ref.get("rss_mib", math.nan), ".2f")} |',
                      flush=True)
            figures['in_process'] = runs
        if not (args.no_processes or args.sim_only):
            log_root = Path(args.logs) if args.logs else tmp / 'logs'
            first = next((n for n in names[1:] if n != REFERENCE_3D), None)
            procs_names = [REFERENCE] + [n for n in names[1:] if n in (MEMORY_SCENE, first)]
            print()
            print(f'## Four processes at real time (window {window_s:g} s after {args.settle_s:g} s driving)')
            print()
            print('| scene | note | mapper [%] | planner [%] | regulator [%] | vehicle side [%] | / fig3d '
                  '(target <= 1) | peak RSS [MiB] vehicle_sim / mapper / planner / regulator '
                  '| / fig3d (target <= 1.2) |')
            print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
            four = {}
            for n in procs_names:
                r = four_processes(files[n][0], window_s, args.settle_s, env, log_root / Path(n).name)
                four[n] = r
                ref = four[REFERENCE]
                side = sum(r['cpu'].get(k, math.nan) for k in ('mapper', 'planner', 'regulator')) if r['cpu'] \
                    else math.nan
                ref_side = sum(ref['cpu'].get(k, math.nan) for k in ('mapper', 'planner', 'regulator')) \
                    if ref['cpu'] else math.nan
                rss = ' / '.join(fmt(r['rss_mib'].get(k, math.nan), '.0f')
                                 for k in ('vehicle_sim', 'mapper', 'planner', 'regulator'))
                rss_ratio = ' / '.join(fmt(r['rss_mib'].get(k, math.nan) / ref['rss_mib'].get(k, math.nan), '.2f')
                                       for k in ('vehicle_sim', 'mapper', 'planner', 'regulator'))
                note = files[n][1] + ('; ' if files[n][1] and r.get('error') else '') + (
                    f'{r["error"]}: ' + '; '.join(f'{k} {v}' for k, v in r['exited'].items()) if r.get('error') else '')
                cpu = [fmt(r['cpu'].get(k, math.nan)) for k in ('mapper', 'planner', 'regulator')]
                print(f'| {n} | {note} | {" | ".join(cpu)} | {fmt(side)} | {fmt(side / ref_side, ".2f")} | {rss} | '
                      f'{rss_ratio} |', flush=True)
            figures['four_processes'] = four
    if args.sim_only or not args.no_sim:
        import bench_world_scale
        print()
        print('## The simulator alone (bench_world_scale.py)')
        print()
        long_names = [n for n in names[1:] if n != REFERENCE_3D]
        sim_scenes = [REFERENCE] + [n for n in long_names if 'seabed' not in n] + [REFERENCE_3D] + \
            [n for n in long_names if 'seabed' in n]
        rows = [bench_world_scale.measure(s, 60 if args.short else 200, 6.0 if args.short else 20.0)
                for s in sim_scenes]
        bench_world_scale.print_table(rows)
        figures['sim_alone'] = [{k: v for k, v in r.items() if not k.startswith('_')} for r in rows]
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1, default=str))


if __name__ == '__main__':
    main()
