"""The time-aware dynamic window against today's, in the same run (issue 25).

    python bench/bench_dwa_moving.py            # 2-D and 3-D, 0, 1 and 5 tracks
    python bench/bench_dwa_moving.py --repeats 400

Rows: one DWA step (the default window, 21 × 41 rollouts of 30 points) with today's parts —
critics and ``BrakingClearance`` only — and with the moving-obstacle parts (predicted-clearance
check and critic, COLREGs critic, the safe-action fallback) against 0, 1 and 5 tracks, each as the
median of ``--repeats`` steps and its ratio to today's step measured here; then the planner's extra
CPU at real time: (control-rate steps + track messages at ``--tracks-hz`` taken: the A* band and
the band-crossing check) less today's steps, per second of real time, as a share of one core.
The 3-D rows sample the 3-D clearance at the rollouts' expected depths, as the planner does.

With ``--processes``, also as ``bench/bench_cpu.py`` measures: the planner's own process (utime +
stime of ``/proc/<pid>/stat``) over the same ``--window-s`` of a four-process run at real time of
``config/scenes/moving/head_on.yaml``, without tracks (today's planner: nothing on ``/obstacles``)
and with ``/obstacles`` at 10 Hz from the scene's truth (the runner's ``truth_tracks``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'bench'))
os.environ.setdefault('NUMBA_CACHE_DIR', '/tmp/numba_bench')

import numpy as np  # noqa: E402

from uv_planning.grid import GridSpec  # noqa: E402
from uv_planning.grid_parts import GridMap  # noqa: E402
from uv_planning.navigator import Pose  # noqa: E402
from uv_planning.planner_setup import PARAMS, build_navigator  # noqa: E402
from uv_planning.tracks import Track, TrackSet  # noqa: E402


def tracks_of(n: int, stamp_s: float, vertical: bool) -> TrackSet:
    """``n`` tracks spread ahead of the vehicle, crossing its line (z: at 3 m depth in 3-D)."""
    rng = np.random.default_rng(n)
    z = -3.0 if vertical else 0.0
    return TrackSet.of(stamp_s, [Track(i, stamp_s, (float(rng.uniform(8, 30)), float(rng.uniform(-10, 10)), z),
                                       (float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.8, 0.8)), 0.0), 1.0)
                                 for i in range(n)])


def navigator(mode: str, moving: bool):
    """A navigator on an open 60 m × 30 m map (3-D: 15 m deep) with a path to follow."""
    p = {r.name: r.default for r in PARAMS}
    p.update(mode=mode, x_min=-5.0, y_min=-15.0, x_max=55.0, y_max=15.0, depth_max_m=15.0, min_depth_m=0.5)
    if not moving:
        p.update(weight_predicted=0.0, colregs=False)
    nav = build_navigator(p)
    if mode == '3d':
        world = np.array([[50.0, 14.0, -14.0]])             # one voxel far away: the map
    else:
        spec = GridSpec.from_bounds(-5, -15, 55, 15, 0.25)
        world = GridMap(np.zeros((spec.height, spec.width), np.int8), spec)
    nav.take_map(0.0, world, 0.0)
    nav.set_goal(45.0, 0.0, 0.0, at=(0.0, 0.0, 3.0), z=-3.0)
    nav.replan(0.0, (0.0, 0.0, 3.0))
    return nav, world


def time_steps(nav, repeats: int, tracks: TrackSet | None, today: bool) -> float:
    """Median [ms] of one control step."""
    pose = Pose(0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 3.0)
    if today:                                   # today's parts: no moving check, no fallback
        crit = nav.critics
        crit.checks = tuple(c for c in crit.checks if c.name != 'predicted_clearance')
        crit.parts = tuple(c for c in crit.parts if c.name not in ('predicted', 'colregs'))
        crit.fallback = None
    if tracks is not None:
        nav.take_tracks(tracks, 0.0, (0.0, 0.0, 3.0))
    out = []
    for _ in range(repeats):
        nav.last_command = None
        t0 = time.perf_counter()
        nav.step(0.0, pose)
        out.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(out))


def time_take(nav, repeats: int, tracks: TrackSet) -> float:
    """Median [ms] of taking one track message (band cells, band-crossing check)."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        nav.take_tracks(tracks, 0.0, (0.0, 0.0, 3.0))
        out.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(out))


def children_matching(pid: int, word: str) -> list[int]:
    """Direct children of ``pid`` whose command line has an argument ending in ``word``."""
    out = []
    for task in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{task}/children') as f:
                kids = [int(k) for k in f.read().split()]
        except OSError:
            continue
        for k in kids:
            try:
                with open(f'/proc/{k}/cmdline', 'rb') as f:
                    args = [a.decode(errors='replace') for a in f.read().split(b'\0') if a]
            except OSError:
                continue
            if any(a.endswith(word) for a in args):
                out.append(k)
    return out


def planner_cpu_percent(truth_tracks: bool, window_s: float, settle_s: float) -> float:
    """The planner process's CPU [% of one core] over ``window_s`` [s] of wall time, ``settle_s`` [s]
    after it appears, in a four-process real-time run of the head-on scene.
    """
    import threading

    from bench_cpu import cpu_seconds  # the same reading as bench_cpu's

    from uv_sim.tools.runner import run_as_processes
    out: dict[str, float] = {}

    def watch() -> None:
        t_end = time.monotonic() + 120.0
        while time.monotonic() < t_end and 'pid' not in out:
            pids = children_matching(os.getpid(), 'planner')
            if pids:
                out['pid'] = pids[0]
            time.sleep(0.2)
        time.sleep(settle_s)
        c0, t0 = cpu_seconds(int(out['pid'])), time.monotonic()
        time.sleep(window_s)
        out['percent'] = 100.0 * (cpu_seconds(int(out['pid'])) - c0) / (time.monotonic() - t0)

    th = threading.Thread(target=watch, daemon=True)
    th.start()
    run_as_processes(ROOT / 'config' / 'scenes' / 'moving' / 'head_on.yaml', real_time_factor=1.0,
                     timeout_s=settle_s + window_s + 10.0, wall_timeout_s=settle_s + window_s + 60.0,
                     truth_tracks=truth_tracks)
    th.join(timeout=5.0)
    return out.get('percent', float('nan'))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=200)
    ap.add_argument('--control-hz', type=float, default=10.0)
    ap.add_argument('--tracks-hz', type=float, default=10.0)
    ap.add_argument('--processes', action='store_true', help='also the planner process\'s CPU at real time')
    ap.add_argument('--window-s', type=float, default=20.0)
    ap.add_argument('--settle-s', type=float, default=8.0)
    a = ap.parse_args()
    print('| mode | DWA step | tracks | median [ms] | × today | extra CPU at real time [% of a core] |')
    print('| --- | --- | --- | --- | --- | --- |')
    for mode in ('2d', '3d'):
        nav, _ = navigator(mode, False)
        time_steps(nav, 5, None, today=True)                  # compiled / warm
        today = time_steps(nav, a.repeats, None, today=True)
        print(f'| {mode} | today\'s | – | {today:.2f} | 1.00 | – |', flush=True)
        for n in (0, 1, 5):
            nav, _ = navigator(mode, True)
            tracks = tracks_of(n, 0.0, mode == '3d')
            time_steps(nav, 5, tracks, today=False)
            step = time_steps(nav, a.repeats, tracks, today=False)
            take = time_take(nav, max(a.repeats // 4, 5), tracks) if n else 0.0
            extra = (a.control_hz * (step - today) + (a.tracks_hz * take if n else 0.0)) / 10.0   # ms/s → %
            print(f'| {mode} | time-aware | {n} | {step:.2f} | {step / today:.2f} | {extra:.1f} |', flush=True)
    if a.processes:
        base = planner_cpu_percent(False, a.window_s, a.settle_s)
        with_tracks = planner_cpu_percent(True, a.window_s, a.settle_s)
        print(f'\nplanner process at real time (head_on, {a.window_s:g} s window): today (no tracks) '
              f'{base:.1f} %, with /obstacles {with_tracks:.1f} % of one core; extra {with_tracks - base:.1f} % '
              f'(ratio {with_tracks / base:.2f})')


if __name__ == '__main__':
    main()
