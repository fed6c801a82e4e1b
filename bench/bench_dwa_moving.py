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
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=200)
    ap.add_argument('--control-hz', type=float, default=10.0)
    ap.add_argument('--tracks-hz', type=float, default=10.0)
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


if __name__ == '__main__':
    main()
