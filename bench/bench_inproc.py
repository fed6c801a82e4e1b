"""One closed-loop run in one process (``run_scenario``: all four nodes under sim time), next to a
machine reference measured in the same run, so that figures from two machines compare (issue 27).

    python bench/bench_inproc.py                            # fig3d and the 3-D box_trap, 3 runs each
    python bench/bench_inproc.py --runs 5 --scenes fig3d
    python bench/bench_inproc.py --against adfe315          # also the code of a git revision, alternated

Each run is a fresh process (``run_scenario`` on ``config/scenes/<scene>.yaml``; a scene under
``config/scenes/3d`` with the ``config/3d`` parameter files, as ``scripts/scenario_table_3d.py``).
Its figures: the real-time factor (sim time / wall time of the loop, start-up excluded), and the
process CPU time of the loop (sim time / CPU seconds: less moved by other processes on the machine
than the wall time).

The machine reference is a fixed numpy + Python workload (:func:`reference_workload`: small-array
numpy, struct packing, dict and list work in a Python loop, the mix each node does per message; no
code of this package, so a change here never moves it), timed before and after the runs (median of
those).  ``× ref`` = real-time factor × reference time [s]: the sim seconds the loop covers in the
time this machine takes for one reference workload; on a machine twice as fast both the factor and
1 / reference time double, and ``× ref`` stays (on quiet machines: under heavy load the short
reference gets the CPU in bursts the long loop does not, and it moved 3×).  ``CPU × ref`` is the
same in CPU time on both sides (sim / loop CPU × the reference's CPU time): what another process
takes of the cores moves it less.  ``--against REV``
runs the same scenes with the code of git revision ``REV`` (``git archive``) in turn with this
tree's, so that the speed-up is measured under the same load.  With ``--against adfe315`` (issue 17's
last revision, whose fig3d factor on the issue writer's machine is known: 16–22×) the bench also
prints this tree's factors scaled to that machine — the same code as the machine reference — which
is what the issue's targets (fig3d 30×, box_trap 10×, on that machine) are judged on.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

TARGETS = {'fig3d': 30.0, 'box_trap': 10.0}      # × real time on the issue writer's machine (issue 27)
# The issue writer's machine, through code measured on it: issue 17's last revision ran fig3d in one
# process at 16–22× real time there (issue 17's closing note, ``bench_cpu.py --inprocess-runs``: sim /
# wall of the loop, as here).  ``--against WRITER_REV`` measures that code here in the same run.
WRITER_REV, WRITER_FIG3D = 'adfe315', (16.0, 22.0)

# Run in the child: the loop's wall and CPU time around the runner's _watch (both layouts of the
# package: uv_sim.tools.runner now, uv_sim.runner before issue 22).
_CHILD = r'''
import json, sys, time
from pathlib import Path
root = Path(sys.argv[1]); scene = Path(sys.argv[2])
sys.path.insert(0, str(root))
try:
    import uv_sim.tools.runner as R
except ImportError:
    import uv_sim.runner as R
cpu = {}
watch = R._watch
def timed(*a, **k):
    c = time.process_time()
    try:
        return watch(*a, **k)
    finally:
        cpu['loop_cpu_s'] = time.process_time() - c
R._watch = timed
kw = {'params_dir': root / 'config' / '3d', 'timeout_s': 300} if scene.parent.name == '3d' else {}
r = R.run_scenario(scene, **kw)
print(json.dumps({'reached': bool(r.reached_goal), 'end_reason': r.end_reason, 'sim_s': r.sim_time_s,
                  'wall_s': r.wall_time_s, 'min_clearance_m': r.min_clearance_m, 'replans': r.replans, **cpu}))
'''


def reference_workload() -> float:
    """A fixed numpy + Python workload; its wall time [s] (70–90 ms on this VM)."""
    return reference_workload_times()[0]


def reference_workload_times() -> tuple[float, float]:
    """(wall [s], CPU [s]) of the fixed numpy + Python workload."""
    rng = np.random.default_rng(0)
    pts = rng.uniform(-10.0, 10.0, (64, 2))
    pose = struct.Struct('<7d')
    acc = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(2000):
        d = np.hypot(pts[:, 0] - (i % 10), pts[:, 1] + 0.5)
        j = int(np.argmin(d))
        acc += float(d[j]) + float(np.clip(pts[j], -1.0, 1.0).sum())
        data = pose.pack(*pts[j].tolist(), 0.0, 0.0, 0.0, 0.0, 1.0)
        acc += sum(pose.unpack(data)) * 1e-6
        info = {'i': i, 'j': j, 'v': [acc, float(i), 0.5]}
        acc += len(sorted(info, key=str)) * 1e-9 + max(info['v']) * 1e-12
    return time.perf_counter() - t0, time.process_time() - c0


def reference_s(n: int = 5) -> list[tuple[float, float]]:
    """``n`` timings (wall [s], CPU [s]) of :func:`reference_workload_times`."""
    return [reference_workload_times() for _ in range(n)]


def scene_path(tree: Path, name: str) -> Path:
    """A shipped scene by name: 2-D under config/scenes, else 3-D under config/scenes/3d."""
    flat = tree / 'config' / 'scenes' / f'{name}.yaml'
    return flat if flat.is_file() else tree / 'config' / 'scenes' / '3d' / f'{name}.yaml'


def run_once(tree: Path, scene: str) -> dict:
    """One closed-loop run of ``scene`` with the code of ``tree``, in a fresh process."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, '-c', _CHILD, str(tree), str(scene_path(tree, scene))], cwd=tree,
                         env=env, capture_output=True, text=True, check=False)
    lines = out.stdout.strip().splitlines()
    if out.returncode != 0 or not lines:
        raise RuntimeError(f'{scene} ({tree}): exit {out.returncode}: {out.stderr[-1500:]}')
    r = json.loads(lines[-1])
    r['rtf'] = r['sim_s'] / r['wall_s']
    r['rtf_cpu'] = r['sim_s'] / r['loop_cpu_s']
    return r


def checkout(rev: str, into: Path) -> Path:
    """The tree of git revision ``rev`` under ``into``."""
    archive = subprocess.run(['git', '-C', str(ROOT), 'archive', rev], capture_output=True, check=True).stdout
    subprocess.run(['tar', '-x', '-C', str(into)], input=archive, check=True)
    return into


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--runs', type=int, default=3, help='runs per scene (and per tree) [runs]')
    ap.add_argument('--scenes', nargs='+', default=['fig3d', 'box_trap'])
    ap.add_argument('--against', metavar='REV', help='also run the code of this git revision, in turn')
    args = ap.parse_args(argv)
    trees = {'this tree': ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        if args.against:
            trees[args.against] = checkout(args.against, Path(tmp))
        refs = reference_s()
        runs: dict[tuple[str, str], list[dict]] = {}
        for scene in args.scenes:
            for _ in range(args.runs):
                for label, tree in trees.items():
                    runs.setdefault((scene, label), []).append(run_once(tree, scene))
        refs += reference_s()
    ref = statistics.median(w for w, _ in refs)
    ref_cpu = statistics.median(c for _, c in refs)
    print(f'Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, '
          f'load {os.getloadavg()[0]:.1f}, {time.strftime("%Y-%m-%d")}')
    walls = [w for w, _ in refs]
    print(f'machine reference (fixed numpy + Python workload): median {ref * 1e3:.0f} ms, '
          f'min {min(walls) * 1e3:.0f} ms, max {max(walls) * 1e3:.0f} ms ({len(refs)} timings); '
          f'CPU time median {ref_cpu * 1e3:.0f} ms')
    print()
    print('| scene | code | reached | sim [s] | wall [s] | × real time | loop CPU [s] | sim / CPU | × ref '
          '| CPU × ref | target |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for (scene, label), rs in runs.items():
        rtf = [r['rtf'] for r in rs]
        med = statistics.median(rtf)
        target = TARGETS.get(scene)
        met = target is not None and med >= target
        mark = '' if target is None or label != 'this tree' else f'{target:g}× ({"met" if met else "not met"})'
        print(f'| {scene} | {label} | {sum(r["reached"] for r in rs)}/{len(rs)} '
              f'| {statistics.median(r["sim_s"] for r in rs):.1f} | {statistics.median(r["wall_s"] for r in rs):.2f} '
              f'| {med:.1f} ({min(rtf):.1f}–{max(rtf):.1f}) '
              f'| {statistics.median(r["loop_cpu_s"] for r in rs):.2f} '
              f'| {statistics.median(r["rtf_cpu"] for r in rs):.1f} | {med * ref:.2f} '
              f'| {statistics.median(r["rtf_cpu"] for r in rs) * ref_cpu:.2f} | {mark} |')
    if args.against:
        print()
        for scene in args.scenes:
            new, old = runs[(scene, 'this tree')], runs[(scene, args.against)]
            wall = statistics.median(r['wall_s'] for r in old) / statistics.median(r['wall_s'] for r in new)
            cpu = statistics.median(r['loop_cpu_s'] for r in old) / statistics.median(r['loop_cpu_s'] for r in new)
            print(f'{scene}: this tree is {wall:.2f}× as fast as {args.against} in wall time, {cpu:.2f}× in loop CPU '
                  f'(medians of {len(new)} alternated runs)')
        if args.against == WRITER_REV and 'fig3d' in args.scenes:
            print(writer_equivalent(runs, args.scenes))


def writer_equivalent(runs: dict[tuple[str, str], list[dict]], scenes: list[str]) -> str:
    """This tree's factors as the issue writer's machine would give them: scaled by how much faster
    that machine ran :data:`WRITER_REV`'s fig3d (:data:`WRITER_FIG3D`) than this one in this run.
    """
    here = statistics.median(r['rtf'] for r in runs[('fig3d', WRITER_REV)])
    lo, hi = (w / here for w in WRITER_FIG3D)
    lines = [f'the issue writer\'s machine ran {WRITER_REV}\'s fig3d at {WRITER_FIG3D[0]:g}–{WRITER_FIG3D[1]:g}× where '
             f'this one ran it at {here:.1f}× in this run: {lo:.2f}–{hi:.2f}× as fast; this tree there:']
    for scene in scenes:
        med = statistics.median(r['rtf'] for r in runs[(scene, 'this tree')])
        target = TARGETS.get(scene)
        verdict = '' if target is None else (
            f' (target {target:g}×: ' + ('met' if med * lo >= target else 'met at the upper end only'
                                          if med * hi >= target else 'not met') + ')')
        lines.append(f'  {scene}: {med * lo:.1f}–{med * hi:.1f}× real time{verdict}')
    return '\n'.join(lines)


if __name__ == '__main__':
    main()
