"""What the simulator's sensors and hull check cost as the world grows (issue 26), before and after
the spatial index, in one run.

    python bench/bench_world_scale.py                 # every scene below, 200 poses, 20 s of simulation each
    python bench/bench_world_scale.py --short         # 60 poses, 6 s
    python bench/bench_world_scale.py --scenes fig3d config/scenes/long/wide_2km.yaml

For each scene, at poses spread along its route (start, waypoints, goal): one radar sweep (360 beams,
10 m), one sonar ping in 3-D (64 × 16 beams, 20 m), one hull clearance, each cast or measured

- ``whole``: against every obstacle of the scene (the code before issue 26: ``Radar.scan`` on the
  scene's geometry, ``cast_rays_3d`` on its solids, ``distance`` / ``distance_3d``);
- ``near``: as the simulator now does (``uv_sim.radar.Worlds``: the obstacles within reach, through
  ``uv_sim.spatial``).

Then the simulator alone (``uv_sim.simulator.Simulator``, 50 Hz ticks with the sensors due, the
vehicle carried along the route at 1 m/s) in both ways: simulated seconds per wall second.  Ratios:
each figure over fig3d's (box_trap's in 3-D) of the same run and kind, and near / whole.  The two
ways agree: the bench also counts beams whose ranges differ (must be 0).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_common.frames import Mount  # noqa: E402
from uv_sim.dynamics import VehicleModel, VehicleParams  # noqa: E402
from uv_sim.radar import Radar, RadarConfig, Worlds  # noqa: E402
from uv_sim.scene import distance  # noqa: E402
from uv_sim.simulator import Output, SimConfig, Simulator  # noqa: E402
from uv_sim.sonar import Sonar, SonarConfig  # noqa: E402
from uv_sim.tools.long_scenes import load_mission, parse_mission, seabed_transit  # noqa: E402

SCENES = ['fig3d', 'long/field_56x140', 'long/transit_1km', 'long/lawnmower_400m', 'long/wide_2km',
          '3d/box_trap', 'long/seabed_transit_3d', 'gen/seabed_transit_1km']
TICK_S = 0.02


def scene_path(name: str) -> Path:
    p = Path(name)
    return p if p.suffix == '.yaml' else ROOT / 'config' / 'scenes' / f'{name}.yaml'


class WholeWorld:
    """The world as the simulator met it before issue 26: every obstacle, every time."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.solids = scene.solids

    def point(self, pos):
        return pos if self.scene.is_3d else pos[:2]

    def clearance_m(self, pos) -> float:
        return float(self.scene.distance_3d(pos)[0]) if self.scene.is_3d else float(distance(self.scene.geometry,
                                                                                            pos[:2])[0])

    def level_fan(self, radar, x, y, z, yaw):
        if self.scene.is_3d:
            return radar.scan_3d(self.scene.solids, x, y, z, yaw)
        return radar.scan(self.scene.geometry, x, y, yaw)

    def solids_near(self, x, y, reach):
        return self.scene.solids


class WholeWorlds:
    moving = False

    def __init__(self, scene) -> None:
        self.world = WholeWorld(scene)

    def at(self, t_s: float) -> WholeWorld:
        return self.world


def route_poses(mission, n: int) -> np.ndarray:
    """(n, 4) x, y, z [m] ENU and yaw [rad] evenly along the mission's route."""
    t = np.array(mission.targets(), float)
    seg = np.hypot(*np.diff(t[:, :2], axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.linspace(0.0, s[-1], n)
    x, y, d = (np.interp(at, s, t[:, k]) for k in range(3))
    k = np.clip(np.searchsorted(s, at, side='right') - 1, 0, len(seg) - 1)
    yaw = np.arctan2(t[k + 1, 1] - t[k, 1], t[k + 1, 0] - t[k, 0])
    return np.column_stack([x, y, -d, yaw])


def timed_ms(f, items) -> tuple[float, list]:
    out, times = [], []
    for it in items:
        t0 = time.perf_counter()
        out.append(f(*it))
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times), out


#: The clock of the sim-alone figure: wall time, or the process's CPU time (``--cpu``).
CLOCK = {'now': time.perf_counter}


def sim_alone(scene, mission, worlds, sim_s: float, three_d: bool) -> float:
    """Simulated seconds per wall (``--cpu``: CPU) second of the simulator ticking at 50 Hz with its
    sensors, carried along the route at 1 m/s in five stretches.
    """
    now = CLOCK['now']
    model = VehicleModel(VehicleParams())
    cfg = SimConfig(tick_s=TICK_S, substeps=2, command_timeout_s=0.5, vehicle_radius_m=0.5,
                    collision_behavior='continue', radar_rate_hz=10.0,
                    sonar_rate_hz=5.0 if three_d else None, altimeter_rate_hz=10.0 if three_d else None)
    sim = Simulator(scene, model, Radar(RadarConfig(beams=360, range_max_m=10.0)), cfg,
                    Mount('base_link', 'radar_link'), Sonar(SonarConfig()) if three_d else None)
    sim.worlds = worlds
    ticks = int(round(sim_s / TICK_S))
    starts = route_poses(mission, 7)[1:-1]
    per = ticks // len(starts)
    wall = 0.0
    for x, y, z, yaw in starts:
        t0 = now()
        for k in range(per):
            d = k * TICK_S                                   # 1 m/s along the heading
            model.set_pose_enu(x + d * math.cos(yaw), y + d * math.sin(yaw), z, yaw)
            step = sim.step(sim.time_s)
            if Output.SCAN in step.due:
                sim.radar_ranges()
            if Output.SONAR in step.due:
                sim.sonar_points()
            if Output.ALTITUDE in step.due:
                sim.altitude_m()
        wall += now() - t0
    return per * len(starts) * TICK_S / wall


#: Generated scenes: the 3-D long scene's kind at twice its length with the same density of hills and
#: solids (what the sensors see along it is alike: its figures over the 500 m one's say what length costs).
GENERATED = {'gen/seabed_transit_1km': lambda: {**seabed_transit(3, length_m=1000.0, hills=60, obstacles=120),
                                                'name': 'seabed_transit3_1km'}}


def mission_of(name: str):
    """The mission of a scene name, file or generated scene (:data:`GENERATED`)."""
    if name in GENERATED:
        return parse_mission(GENERATED[name](), name)
    return load_mission(scene_path(name))


def measure(name: str, n: int, sim_s: float) -> dict:
    mission = mission_of(name)
    scene = mission.scene
    three_d = scene.is_3d
    poses = route_poses(mission, n)
    radar = Radar(RadarConfig(beams=360, range_max_m=10.0))
    sonar = Sonar(SonarConfig())
    near, whole = Worlds(scene).at(0.0), WholeWorld(scene)
    row: dict = {'scene': scene.name, 'obstacles': len(scene.obstacles), 'dim': 3 if three_d else 2,
                 'area_m2': (scene.bounds.x_max - scene.bounds.x_min) * (scene.bounds.y_max - scene.bounds.y_min)}
    scans = [(x, y, z, yaw) for x, y, z, yaw in poses]
    for w in (near, whole):                                      # compile, cache
        w.level_fan(radar, *scans[0])
        w.clearance_m(poses[0, :3])
    for key, w in (('near', near), ('whole', whole)):
        row[f'scan_{key}_ms'], out = timed_ms(lambda x, y, z, yaw, w=w: w.level_fan(radar, x, y, z, yaw), scans)
        row[f'_scan_{key}'] = out
        row[f'clear_{key}_ms'], cl = timed_ms(lambda x, y, z, yaw, w=w: w.clearance_m(np.array([x, y, z])), scans)
        row[f'_clear_{key}'] = cl
        if three_d:
            pings = [(np.array([x, y, z]), np.array([0.0, 0.3, yaw])) for x, y, z, yaw in poses]
            w.solids_near(0.0, 0.0, 20.0)
            row[f'ping_{key}_ms'], pg = timed_ms(
                lambda p, rpy, w=w: sonar.ranges(w.solids_near(float(p[0]), float(p[1]), 20.0), p, rpy), pings)
            row[f'_ping_{key}'] = pg
    row['differ'] = int(sum(int(np.sum(~np.isclose(a, b, rtol=0, atol=1e-6, equal_nan=True)))
                            for a, b in zip(row['_scan_near'], row['_scan_whole'])))
    row['clear_max_diff_m'] = float(np.max(np.abs(np.subtract(row['_clear_near'], row['_clear_whole']))))
    if three_d:
        row['differ'] += int(sum(int(np.sum(~np.isclose(a, b, rtol=0, atol=1e-6, equal_nan=True)))
                                 for a, b in zip(row['_ping_near'], row['_ping_whole'])))
    row['sim_near_x'] = sim_alone(scene, mission, Worlds(scene), sim_s, three_d)
    row['sim_whole_x'] = sim_alone(scene, mission, WholeWorlds(scene), sim_s, three_d)
    return row


def print_table(rows: list[dict]) -> None:
    print(f'Machine: {os.uname().machine}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; '
          f'medians over poses along each route')
    print()
    unit = 'sim s / CPU s' if CLOCK['now'] is time.process_time else '× real time'
    print('| scene | obstacles | area [m²] | scan near / whole [ms] | clearance near / whole [ms] '
          f'| ping near / whole [ms] | sim alone near / whole [{unit}] | beams differing |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- |')
    for r in rows:
        ping = f'{r["ping_near_ms"]:.2f} / {r["ping_whole_ms"]:.2f}' if 'ping_near_ms' in r else '—'
        print(f'| {r["scene"]} | {r["obstacles"]} | {r["area_m2"]:.3g} | {r["scan_near_ms"]:.2f} / '
              f'{r["scan_whole_ms"]:.2f} | {r["clear_near_ms"]:.3f} / {r["clear_whole_ms"]:.3f} | {ping} | '
              f'{r["sim_near_x"]:.0f} / {r["sim_whole_x"]:.0f} | {r["differ"]} |')
    print()
    print('Ratios to the reference scene of the same dimension (fig3d in 2-D, box_trap in 3-D; the 1 km 3-D '
          'scene to the 500 m one of the same density), same run:')
    print('| scene | scan near | scan whole | sim alone near | sim alone whole |')
    print('| --- | --- | --- | --- | --- |')
    refs = {r['dim']: r for r in rows if r['scene'] in ('fig3d', 'box_trap')}
    half = next((r for r in rows if r['scene'] == 'seabed_transit3'), None)
    for r in rows:
        ref = half if half is not None and r['scene'] == 'seabed_transit3_1km' else refs.get(r['dim'])
        if ref is None:
            continue
        print(f'| {r["scene"]} | {r["scan_near_ms"] / ref["scan_near_ms"]:.2f} | '
              f'{r["scan_whole_ms"] / ref["scan_whole_ms"]:.2f} | {r["sim_near_x"] / ref["sim_near_x"]:.2f} | '
              f'{r["sim_whole_x"] / ref["sim_whole_x"]:.2f} |')
    print()
    print('Target (issue 26): each long scene\'s "near" figures within 1/0.8 of the reference\'s '
          '(sim alone ratio >= 0.8); beams differing 0.')


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenes', nargs='+', default=SCENES,
                    help='scene names under config/scenes (e.g. long/wide_2km) or files')
    ap.add_argument('--poses', type=int, default=200)
    ap.add_argument('--sim-s', type=float, default=20.0, help='simulated seconds of the sim-alone figure')
    ap.add_argument('--short', action='store_true', help='60 poses, 6 s of simulation')
    ap.add_argument('--cpu', action='store_true',
                    help='time the simulator alone in process CPU time (less moved by other processes)')
    args = ap.parse_args(argv)
    if args.cpu:
        CLOCK['now'] = time.process_time
    n, sim_s = (60, 6.0) if args.short else (args.poses, args.sim_s)
    rows = [measure(s, n, sim_s) for s in args.scenes]
    print_table(rows)


if __name__ == '__main__':
    main()
