"""The tracker's cost per reading against the map update, and the mapper node's CPU with tracking on
and off at real time (issue 25).

    python bench/bench_tracker.py                       # both parts
    python bench/bench_tracker.py --no-cpu --readings 200
    python bench/bench_tracker.py --cpu-scene config/scenes/moving/head_on.yaml --window-s 20

Part 1, in one process: a scene with walls and 0, 1 or 5 moving obstacles, the simulator's 2-D radar
(360 beams, 10 m) and 3-D sonar (64 × 16 beams, 20 m) along a vehicle's straight run; the mapper's
plain pipeline (:func:`uv_planning.mapper.make_mapper`) with tracking on takes each reading, and one
with tracking off takes the same reading right after (so load falls on both alike).  Per row: the
median CPU time [ms] (``time.process_time``: a shared machine's load does not count) of the tracker
step (clustering, association, filter), of the map update with tracking on and off, and the ratio
of the tracker step to the map update without tracking in the same run.

Part 2, four processes at real time (``bench/bench_cpu.py``'s :func:`measure`, sim clock, no floors)
on a moving scene, once with ``track_moving_obstacles`` true and once false: % of one core of each
node over the window, and the mapper's difference.  No asserts: figures only.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from uv_common.frames import Mount, MountTable, Pose, quaternion_from_rpy  # noqa: E402
from uv_planning.mapper import BASE_FRAME, make_mapper  # noqa: E402
from uv_planning.mapping import Scan  # noqa: E402
from uv_planning.voxel import Cloud  # noqa: E402
from uv_sim.radar import Radar, RadarConfig, Worlds  # noqa: E402
from uv_sim.scene import parse_scene  # noqa: E402
from uv_sim.sonar import Sonar, SonarConfig  # noqa: E402
from uv_sim.tools.track_truth import mapper_values  # noqa: E402


def scene_of(n_moving: int, three_d: bool):
    """Walls along a corridor and ``n_moving`` obstacles crossing it ahead of the vehicle."""
    obstacles = [{'type': 'polyline', 'points': [[0.0, 6.0], [40.0, 6.0]], 'thickness': 0.5},
                 {'type': 'polyline', 'points': [[0.0, -6.0], [40.0, -6.0]], 'thickness': 0.5}]
    for k in range(n_moving):
        x, y0 = 6.0 + 2.5 * k, (-4.0 if k % 2 else 4.0)
        v = [0.0, 0.5 if k % 2 else -0.5]
        if three_d:
            obstacles.append({'type': 'sphere', 'center': [x, y0, 5.0], 'radius': 0.6,
                              'motion': {'velocity': [*v, 0.0]}})
        else:
            obstacles.append({'type': 'circle', 'center': [x, y0], 'radius': 0.6, 'motion': {'velocity': v}})
    data = {'name': f'bench_{n_moving}', 'bounds': {'x_min': -5.0, 'y_min': -10.0, 'x_max': 45.0, 'y_max': 10.0},
            'start': {'x': 0.0, 'y': 0.0, 'depth': 5.0}, 'goal': {'x': 40.0, 'y': 0.0, 'depth': 5.0},
            'obstacles': obstacles}
    if three_d:
        data['seabed'] = {'depth': 15.0}
    return parse_scene(data)


def step_costs(n_moving: int, three_d: bool, readings: int) -> dict[str, float]:
    """Median tracker step and map updates [ms] over ``readings`` readings (part 1)."""
    scene = scene_of(n_moving, three_d)
    values = mapper_values(scene, '<bench>', three_d)
    mounts = [Mount(BASE_FRAME, 'radar_link'), Mount(BASE_FRAME, 'sonar_link')]
    on = make_mapper(values, MountTable(BASE_FRAME, mounts))
    off = make_mapper({**values, 'track_moving_obstacles': False}, MountTable(BASE_FRAME, mounts))
    cpu: dict[str, list[float]] = {'track': [], 'on': [], 'off': []}

    def timed(fn, key):
        def run(*a, **kw):
            t0 = time.process_time()
            got = fn(*a, **kw)
            cpu[key].append((time.process_time() - t0) * 1e3)
            return got
        return run
    on.tracker.step = timed(on.tracker.step, 'track')
    on.map.integrate = timed(on.map.integrate, 'on')
    off.map.integrate = timed(off.map.integrate, 'off')
    worlds = Worlds(scene)
    radar, sonar = Radar(RadarConfig(noise_sigma_m=0.01)), Sonar(SonarConfig(noise_sigma_m=0.02))
    rate = 5.0 if three_d else 10.0
    q = quaternion_from_rpy(0.0, 0.0, 0.0)
    z = -5.0
    tracks = []
    for k in range(readings + 1):
        t = (k + 1) / rate
        x = min(0.5 * t, 30.0)
        ns = int(round(t * 1e9))
        stamp = (ns // 1_000_000_000, ns % 1_000_000_000)
        world = worlds.at(t)
        if three_d:
            pts = sonar.points(world.solids, np.array([x, 0.0, z]), np.zeros(3))
            reading = Cloud('sonar_link', stamp, pts[:, :3].astype(float), 20.0)
        else:
            reading = Scan('radar_link', stamp, radar.angle_min_rad, radar.angle_increment_rad,
                           world.level_fan(radar, x, 0.0, z, 0.0), 0.1, 10.0)
        for m in (on, off):
            m.take_odometry(t, Pose(x, 0.0, 0.0, z, q))
            out = m.take_reading(reading)
            if m is on:
                tracks += [len(p.tracks) for p in out.tracks]
    med = {k: float(np.median(v[1:])) for k, v in cpu.items()}     # the first compiles and allocates
    track_ms, off_ms = med['track'], med['off']
    return {'track_ms': track_ms, 'update_on_ms': med['on'], 'update_off_ms': off_ms,
            'ratio': track_ms / off_ms if off_ms > 0 else math.nan, 'tracks_max': max(tracks) if tracks else 0}


def cpu_on_off(scene_file: Path, window_s: float) -> dict[str, dict[str, float]]:
    """% of one core per node with tracking on and off (part 2)."""
    import bench_cpu

    import uv_sim.tools.run_config as run_config
    original = run_config.scenario_parameters
    out = {}
    env = dict(os.environ)
    for label, on in (('on', True), ('off', False)):
        def params(*a, on=on, **kw):
            p = original(*a, **kw)
            p['mapper']['track_moving_obstacles'] = on
            return p
        run_config.scenario_parameters = params
        try:
            out[label], _ = bench_cpu.measure(scene_file, window_s, 4.0, [], env, None)
        finally:
            run_config.scenario_parameters = original
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--readings', type=int, default=150)
    ap.add_argument('--no-cpu', action='store_true', help='skip part 2 (the four processes)')
    ap.add_argument('--no-steps', action='store_true', help='skip part 1 (the step costs)')
    ap.add_argument('--cpu-scene', default=str(ROOT / 'config' / 'scenes' / 'moving' / 'several_crossing.yaml'))
    ap.add_argument('--window-s', type=float, default=20.0)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / 'bench'))
    print('| reading | moving obstacles | tracker step [ms] | map update, tracking on [ms] | '
          'map update, tracking off [ms] | tracker / map update | most tracks |')
    print('| --- | --- | --- | --- | --- | --- | --- |')
    for three_d in () if args.no_steps else (False, True):
        for n in (0, 1, 5):
            r = step_costs(n, three_d, args.readings)
            kind = '3-D sonar ping (64 × 16)' if three_d else '2-D radar scan (360)'
            print(f'| {kind} | {n} | {r["track_ms"]:.2f} | {r["update_on_ms"]:.2f} | {r["update_off_ms"]:.2f} | '
                  f'{r["ratio"]:.2f} | {r["tracks_max"]} |', flush=True)
    if args.no_cpu:
        return
    try:
        cpu = cpu_on_off(Path(args.cpu_scene).resolve(), args.window_s)
    except RuntimeError as exc:                    # bench_cpu.measure: the run never started driving
        print(f'\nCPU at real time: not measured ({exc})')
        return
    print(f'\nCPU at real time, four processes, sim clock, {Path(args.cpu_scene).name}, {args.window_s:g} s window '
          '[% of one core]:\n')
    print('| node | tracking on | tracking off | on − off |')
    print('| --- | --- | --- | --- |')
    for name in ('vehicle_sim', 'mapper', 'planner', 'regulator'):
        a, b = cpu['on'].get(name, math.nan), cpu['off'].get(name, math.nan)
        print(f'| {name} | {a:.1f} | {b:.1f} | {a - b:+.1f} |')


if __name__ == '__main__':
    main()
