"""Campaign throughput (issue 27): runs per minute on 1 worker against N workers, in the same run.

    python bench/bench_campaign.py [--runs 6] [--workers 2] [--scene config/scenes/fig3a.yaml]

The same campaign (``--runs`` repeats of one scene, each its own noise seed) runs with
``run_campaign --workers 1`` and then ``--workers N`` into fresh folders; the figure is runs per
minute from the campaign's start to its end (the cluster's start included).  The ratio is set
against the issue's target 0.85 × N.

What limits it is measured in the same run: the CPU time of each run's process (``run_cpu_s``,
its user + system time: a run uses more than one core when this exceeds its wall time: rclpy's
executor threads, DDS's own threads), the machine's cores, and how busy the machine was outside
this bench (``/proc/stat`` busy time less this bench's processes', in cores), the cores the
campaign got (its CPU time over its wall time) and the CPU-bound ceiling (min(N, cores) cores
over the campaign's CPU time per run, workers and start-up included).
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def busy_cores_total() -> tuple[float, float]:
    """(busy CPU seconds of the whole machine, monotonic time) from /proc/stat."""
    fields = [float(v) for v in Path('/proc/stat').read_text().splitlines()[0].split()[1:]]
    tick = os.sysconf('SC_CLK_TCK')
    idle = fields[3] + fields[4]
    return (sum(fields[:8]) - idle) / tick, time.monotonic()


def campaign(scene: str, runs: int, workers: int, out: Path, domains: str) -> dict[str, float]:
    """One campaign as a process; its figures."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    busy0, t0 = busy_cores_total()
    before = os.times()
    subprocess.run([sys.executable, '-m', 'uv_sim.tools.campaign', scene, '--repeats', str(runs), '--workers',
                    str(workers), '--domains', domains, '--quiet', '--out', str(out)], cwd=ROOT, env=env,
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    after = os.times()
    busy1, _ = busy_cores_total()
    mine = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    with (out / 'runs.csv').open(newline='') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == runs and all(r['status'] == 'ran' for r in rows), rows
    run_wall = [float(r['run_wall_s']) for r in rows]
    run_cpu = [float(r['run_cpu_s']) for r in rows]
    return {'runs': runs, 'wall_s': wall, 'per_min': runs / wall * 60.0, 'run_wall_s': sum(run_wall) / runs,
            'run_cpu_s': sum(run_cpu) / runs, 'cores_per_run': sum(run_cpu) / sum(run_wall),
            'campaign_cpu_s': mine, 'others_cores': max(busy1 - busy0 - mine, 0.0) / wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=6)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--scene', default=str(ROOT / 'config/scenes/fig3a.yaml'))
    ap.add_argument('--domains', default='1-101')
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='bench_campaign_') as tmp:
        figures = {}
        for n in (1, args.workers):
            figures[n] = campaign(args.scene, args.runs, n, Path(tmp) / f'w{n}', args.domains)
    one, many = figures[1], figures[args.workers]
    ratio = many['per_min'] / one['per_min']
    target = 0.85 * args.workers
    print(f'Machine: {os.cpu_count()} cores; scene {Path(args.scene).stem}, {args.runs} runs per campaign\n')
    print('| workers | campaign wall [s] | runs / min | run wall [s] | run CPU [s] | cores per run '
          '| campaign CPU [s] | cores it got | other load [cores] | CPU-bound ceiling [runs / min] |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    cores = os.cpu_count() or 1
    for n, f in figures.items():
        got = f['campaign_cpu_s'] / f['wall_s']
        ceiling = 60.0 * min(n, cores) * f['runs'] / f['campaign_cpu_s']
        print(f'| {n} | {f["wall_s"]:.1f} | {f["per_min"]:.2f} | {f["run_wall_s"]:.1f} | {f["run_cpu_s"]:.1f} '
              f'| {f["cores_per_run"]:.2f} | {f["campaign_cpu_s"]:.1f} | {got:.2f} | {f["others_cores"]:.2f} '
              f'| {ceiling:.1f} |')
    print(f'\n{args.workers} workers / 1: {ratio:.2f}x the serial rate (target {target:.2f}x = 0.85 x {args.workers}); '
          f'one run takes {one["cores_per_run"]:.2f} cores while it runs alone, so {args.workers} at once '
          f'want {args.workers * one["cores_per_run"]:.2f} of {os.cpu_count()} cores')


if __name__ == '__main__':
    main()
