"""Per-reading cost of the maps' clearing and decay (issue 25), against the maps without it, in one run.

    python bench/bench_decay.py                 # reference: the maps of commit REF (before decay)
    python bench/bench_decay.py --ref <commit> --readings 150

A 2-D radar scan (360 beams, 10 m) and a 3-D sonar ping (64 × 16 beams, 15 m) of a scene with walls
and a moving obstacle, taken by the simulator (``uv_sim``) along a vehicle's straight run, are
integrated into:

- ``before``: the maps as they were at ``--ref`` (read from git into a temporary package: the same
  kernels and distance fields, no evidence, no decay), ``integrate(reading, pose, mount)``;
- ``decay off``: this tree's maps with ``decay_time_constant_s = 0`` (evidence kept, nothing decays);
- ``decay on``: this tree's maps with the default ``decay_time_constant_s`` (10 s).

The three maps take each reading in turn (so the machine's load falls on all alike).  Each row:
median and 90th percentile [ms] per reading over the run (after one warm-up reading), and the ratio
of the median to ``before``'s in the same run.  A second table counts what each map holds at the end:
the walls' cells behind the vehicle (out of view: they must stay) against the map without decay, and
the cells of the moving circle's trail (they should go).  The circle closes head-on at 0.6 m/s while
the vehicle drives at it at 1 m/s: 150 readings (15 s) end before they meet.  No asserts: figures only.
"""

from __future__ import annotations

import argparse
import importlib
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_common.frames import Mount, PlanarMount, Pose  # noqa: E402
from uv_planning.mapping import MapperConfig, OccupancyMapper, Scan  # noqa: E402
from uv_planning.voxel import Cloud, LogOddsVoxelMap, VoxelSpec  # noqa: E402
from uv_sim.radar import Radar, RadarConfig  # noqa: E402
from uv_sim.scene import parse_scene  # noqa: E402
from uv_sim.sonar import Sonar, SonarConfig  # noqa: E402

REF = '45f6534'          # main before issue 25's decay


def reference_maps(ref: str, where: Path):
    """(OccupancyMapper, LogOddsVoxelMap) of commit ``ref``, imported from a temporary package."""
    pkg = where / 'uv_maps_before'
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    for name in ('mapping', 'voxel'):
        text = subprocess.run(['git', '-C', str(ROOT), 'show', f'{ref}:uv_planning/{name}.py'], check=True,
                              capture_output=True, text=True).stdout
        (pkg / f'{name}.py').write_text(text.replace('from uv_planning.mapping import',
                                                     'from uv_maps_before.mapping import'))
    sys.path.insert(0, str(where))
    return (importlib.import_module('uv_maps_before.mapping').OccupancyMapper,
            importlib.import_module('uv_maps_before.voxel').LogOddsVoxelMap)


SCENE = {'bounds': {'x_min': -5.0, 'y_min': -15.0, 'x_max': 45.0, 'y_max': 15.0},
         'start': {'x': 0.0, 'y': 0.0, 'depth': 4.0}, 'goal': {'x': 40.0, 'y': 0.0, 'depth': 4.0},
         'seabed': {'depth': 12.0},
         'obstacles': [{'type': 'polyline', 'points': [[0.0, 6.0], [40.0, 6.0]], 'thickness': 0.5},
                       {'type': 'polyline', 'points': [[0.0, -6.0], [40.0, -6.0]], 'thickness': 0.5},
                       {'type': 'circle', 'center': [30.0, 0.0], 'radius': 1.0,
                        'motion': {'velocity': [-0.6, 0.0]}}]}


def readings(n: int):
    """(2-D scans, 3-D clouds), each a list of (t [s], pose, reading): the vehicle drives east at 1 m/s."""
    sc = parse_scene(SCENE)
    radar = Radar(RadarConfig(beams=360, range_max_m=10.0))
    sonar = Sonar(SonarConfig(range_max_m=15.0))
    scans, clouds = [], []
    for i in range(n):
        t = 0.1 * i
        pose = Pose(1.0 * t, 0.0, 0.0, -4.0)
        now = sc.at(t)
        r = radar.scan_3d(now.solids, pose.x, pose.y, pose.z, 0.0)
        scans.append((t, pose, Scan('radar_link', (0, 0), radar.angle_min_rad, radar.angle_increment_rad, r,
                                    0.1, 10.0)))
        if i % 2 == 0:                                          # the sonar at 5 Hz
            pts = sonar.points(now.solids, pose.position, np.zeros(3))[:, :3].astype(float)
            clouds.append((t, pose, Cloud('sonar_link', (0, 0), pts, 15.0)))
    return scans, clouds


def timed(variants, rows, mount) -> list[np.ndarray]:
    """Milliseconds per reading of fresh maps, one per variant ``(name, make, with_stamp)``, fed
    ``rows`` in turn (reading by reading, so that the machine's load falls on all alike).
    """
    maps = [(make(), stamp) for _, make, stamp in variants]
    ms = [[] for _ in maps]
    for t, pose, reading in rows:
        for (m, stamp), out in zip(maps, ms):
            t0 = time.perf_counter()
            if stamp:
                m.integrate(reading, pose, mount, t)
            else:
                m.integrate(reading, pose, mount)
            out.append((time.perf_counter() - t0) * 1e3)
    return [np.array(x[1:]) for x in ms], [m for m, _ in maps]


def rows_end_s(rows) -> float:
    """Stamp [s] of the last reading."""
    return rows[-1][0]


def held(m, circle_x: float) -> tuple[int, int]:
    """(occupied wall cells behind the vehicle, occupied trail cells of the circle) of a map."""
    idx = np.nonzero(m.occupied)
    if len(idx) == 3:
        x, y, _ = m.spec.voxel_to_world(*idx)
    else:
        x, y = m.spec.cell_to_world(*idx)
    wall = np.abs(np.abs(y) - 5.75) < 0.3
    trail = ~wall & (np.abs(y) < 3.0) & (np.hypot(x - circle_x, y) > 1.5)
    return int((wall & (x < 20.0)).sum()), int(trail.sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--ref', default=REF, help='the commit whose maps are "before"')
    ap.add_argument('--readings', type=int, default=150, help='radar scans (the sonar pings half as many)')
    args = ap.parse_args()
    scans, clouds = readings(args.readings)
    sc = parse_scene(SCENE)
    b = sc.bounds
    grid = (b.x_min, b.y_min, b.x_max, b.y_max)
    from uv_planning.grid import GridSpec
    spec2 = GridSpec.from_bounds(*grid, 0.1)
    spec3 = VoxelSpec.from_bounds(*grid, 16.0, 0.25)
    on, off = MapperConfig(), MapperConfig(decay_time_constant_s=0.0)
    # 3-D as config/3d/mapper.yaml has it: a shorter static_confirm_s (sparse sonar hits)
    on3, off3 = MapperConfig(static_confirm_s=0.4), MapperConfig(decay_time_constant_s=0.0, static_confirm_s=0.4)
    with tempfile.TemporaryDirectory() as tmp:
        Old2, Old3 = reference_maps(args.ref, Path(tmp))
        cases = [
            ('2-D scan (360 beams)', PlanarMount(0.0, 0.0, 0.0), scans, [
                ('before', lambda: Old2(spec2, MapperConfig()), False),
                ('decay off', lambda: OccupancyMapper(spec2, off), True),
                ('decay on (τ = 10 s)', lambda: OccupancyMapper(spec2, on), True)]),
            ('3-D ping (64 × 16 beams)', Mount('base_link', 'sonar_link'), clouds, [
                ('before', lambda: Old3(spec3, MapperConfig()), False),
                ('decay off', lambda: LogOddsVoxelMap(spec3, off3), True),
                ('decay on (τ = 10 s)', lambda: LogOddsVoxelMap(spec3, on3), True)]),
        ]
        kept = []
        print(f'Per-reading cost, {args.readings} scans / {len(clouds)} pings, reference {args.ref}\n')
        print('| reading | map | median [ms] | p90 [ms] | median / before |')
        print('| --- | --- | --- | --- | --- |')
        for what, mount, rows, variants in cases:
            timed(variants, rows[:3], mount)                      # warm the kernels (compile or cache)
            times, maps = timed(variants, rows, mount)
            kept.append((what, maps))
            ref = float(np.median(times[0]))
            for (name, _, _), ms in zip(variants, times):
                med = float(np.median(ms))
                print(f'| {what} | {name} | {med:.2f} | {np.percentile(ms, 90):.2f} | '
                      f'{med / ref if ref > 0 else math.nan:.2f} |', flush=True)
        print('\nWhat the maps hold at the end: the static walls (y = ±5.75 m) behind the vehicle (x < 20 m),'
              ' out of the sensors\' view, against the map without decay; and the moving circle\'s trail'
              ' (cells more than 0.5 m from its surface now, off the walls).\n')
        print('| reading | map | wall cells behind | of decay off | trail cells |')
        print('| --- | --- | --- | --- | --- |')
        circle_x = 30.0 - 0.6 * rows_end_s(scans)
        for (what, maps), (_, _, _, variants) in zip(kept, cases):
            counts = [held(m, circle_x) for m in maps]
            for (name, _, _), (wall, trail) in zip(variants, counts):
                print(f'| {what} | {name} | {wall} | {wall / max(counts[1][0], 1):.2f} | {trail} |')


if __name__ == '__main__':
    main()
