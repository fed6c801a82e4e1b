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
over the campaign's CPU time per run, workers and start-up included).  The serial rate the ratio is
set against is the same campaign on one worker, measured the same way in the same run (the same
kind of runs: forked from the run servers by default, fresh processes with ``--fresh``, which runs
both pairs).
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


def row_end_times(proc: subprocess.Popen, csv_file: Path, poll_s: float = 0.05) -> list[float]:
    """Wait for the campaign ``proc``; the monotonic time [s] at which each row of ``csv_file``
    (appended as each run ends) appeared, read every ``poll_s``.
    """
    ended: list[float] = []
    while True:
        done = proc.poll() is not None
        if csv_file.is_file():
            with csv_file.open(newline='') as f:
                rows = max(sum(1 for _ in csv.reader(f)) - 1, 0)
            ended.extend([time.monotonic()] * (rows - len(ended)))
        if done:
            if proc.returncode != 0:
                raise SystemExit(f'bench_campaign: the campaign exited {proc.returncode}')
            return ended
        time.sleep(poll_s)


def steady_rate(ended: list[float], workers: int) -> float:
    """Runs per minute over the middle half of a campaign (from the row at a quarter to the one at
    three quarters, both at the same place in a round of ``workers`` runs): what a campaign of
    thousands of runs does once its start-up and its end (table, plots) are spread out.
    """
    n = len(ended)
    k1 = n // 4 // workers * workers
    k2 = k1 + (n // 2) // workers * workers
    if k2 >= n or ended[k2] <= ended[k1]:
        return float('nan')
    return (k2 - k1) / (ended[k2] - ended[k1]) * 60.0


def campaign(scene: str, runs: int, workers: int, out: Path, domains: str, fresh: bool = False) -> dict[str, float]:
    """One campaign as a process; its figures (``fresh``: each run a fresh process, not forked)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    busy0, t0 = busy_cores_total()
    before = os.times()
    proc = subprocess.Popen([sys.executable, '-m', 'uv_sim.tools.campaign', scene, '--repeats', str(runs),
                             '--workers', str(workers), '--domains', domains, '--quiet', '--out', str(out)]
                            + (['--fresh-processes'] if fresh else []), cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ended = row_end_times(proc, out / 'runs.csv')
    wall = time.monotonic() - t0
    after = os.times()
    busy1, _ = busy_cores_total()
    mine = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    with (out / 'runs.csv').open(newline='') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == runs and all(r['status'] == 'ran' for r in rows), rows
    run_wall = [float(r['run_wall_s']) for r in rows]
    run_cpu = [float(r['run_cpu_s']) for r in rows]
    return {'runs': runs, 'wall_s': wall, 'per_min': runs / wall * 60.0,
            'steady_per_min': steady_rate(ended, workers), 'run_wall_s': sum(run_wall) / runs,
            'run_cpu_s': sum(run_cpu) / runs, 'cores_per_run': sum(run_cpu) / sum(run_wall),
            'campaign_cpu_s': mine, 'others_cores': max(busy1 - busy0 - mine, 0.0) / wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=6)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--scene', default=str(ROOT / 'config/scenes/fig3a.yaml'))
    ap.add_argument('--domains', default='1-101', help='ROS domain ids the campaigns\' runs may take')
    ap.add_argument('--fresh', action='store_true',
                    help='also the same two campaigns with --fresh-processes (each run a new python process)')
    args = ap.parse_args()
    modes = ['forked'] + (['fresh'] if args.fresh else [])
    with tempfile.TemporaryDirectory(prefix='bench_campaign_') as tmp:
        figures = {}
        for mode in modes:
            for n in (1, args.workers):
                figures[mode, n] = campaign(args.scene, args.runs, n, Path(tmp) / f'{mode}{n}', args.domains,
                                            fresh=mode == 'fresh')
    target = 0.85 * args.workers
    cores = os.cpu_count() or 1
    print(f'Machine: {cores} cores; scene {Path(args.scene).stem}, {args.runs} runs per campaign\n')
    print('| kind of run | workers | campaign wall [s] | runs / min | steady runs / min | run wall [s] | run CPU [s] '
          '| cores per run | campaign CPU [s] | fixed CPU [s] | cores it got | other load [cores] '
          '| CPU-bound ceiling [runs / min] |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for (mode, n), f in figures.items():
        got = f['campaign_cpu_s'] / f['wall_s']
        fixed = f['campaign_cpu_s'] - f['runs'] * f['run_cpu_s']
        ceiling = 60.0 * min(n, cores) * f['runs'] / f['campaign_cpu_s']
        print(f'| {mode} | {n} | {f["wall_s"]:.1f} | {f["per_min"]:.2f} | {f["steady_per_min"]:.2f} '
              f'| {f["run_wall_s"]:.1f} | {f["run_cpu_s"]:.1f} '
              f'| {f["cores_per_run"]:.2f} | {f["campaign_cpu_s"]:.1f} | {fixed:.1f} | {got:.2f} '
              f'| {f["others_cores"]:.2f} | {ceiling:.1f} |')
    print()
    for mode in modes:
        one, many = figures[mode, 1], figures[mode, args.workers]
        print(f'{mode}: {args.workers} workers / 1: {many["per_min"] / one["per_min"]:.2f}x the serial rate '
              f'(the same campaign on 1 worker, {mode} runs; target {target:.2f}x = 0.85 x {args.workers}); '
              f'steady (the middle half): {many["steady_per_min"] / one["steady_per_min"]:.2f}x')
    if args.fresh:
        fresh1 = figures['fresh', 1]['per_min']
        print(f'forked on {args.workers} workers against fresh processes on 1: '
              f'{figures["forked", args.workers]["per_min"] / fresh1:.2f}x; '
              f'forked against fresh on 1 worker: {figures["forked", 1]["per_min"] / fresh1:.2f}x')
    print('(run CPU: the run\'s own process; a forked run starts with the imports and kernels its run server '
          'loaded once per worker, which count in the fixed CPU: the campaign\'s processes less the runs)')


if __name__ == '__main__':
    main()
