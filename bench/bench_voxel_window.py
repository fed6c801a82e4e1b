"""The rolling voxel window (issue 26, 3-D): cost per step on a 2 km world against the 3-D box_trap's
world, measured side by side in one run; printed only.

    python bench/bench_voxel_window.py [--pings N] [--cpu]

(``--cpu``: every figure in the process's CPU time, less moved by other processes than wall time.)

mapper:  one 64 × 16-beam sonar ping (90° × 45° fan ahead, 20 m range, a flat seabed at 16 m, the
         other beams returning at 8–25 m) into LogOddsVoxelMap, the vehicle moving 0.3 m per ping
         (1.5 m/s at 5 Hz) along x: the box_trap world (35 × 35 m × 20 m at 0.25 m, no window) against
         a 2 km × 2 km × 20 m world in a 50 m window (it moves every few pings: its shifts are counted
         in the figures).  Median and 95th percentile [ms] per ping, and the ratio.
planner: VoxelPlanner.take_map (the mapper's occupied centres) and plan: box_trap's world, a goal
         28 m away; the 2 km world, a goal 1 km away diagonally with 200 pillars (4 m wide) in the
         coarse layer (seen earlier, as if mapped on the way), the route planned on the coarse layer
         then refined in the window.  Median [ms] and the ratio; the route's length against the
         straight line.
memory:  bytes of each map's arrays (mapper; planner arrays, A* workspace, coarse tiles), bytes per
         voxel, and a 100 m water column's window (50 × 50 × 100 m).
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_planning import astar3d as A3  # noqa: E402
from uv_planning.dwa import DwaConfig  # noqa: E402
from uv_planning.mapping import MapperConfig  # noqa: E402
from uv_planning.navigator import NavigatorConfig  # noqa: E402
from uv_planning.voxel import LogOddsVoxelMap, VoxelSpec, VoxelWindow  # noqa: E402
from uv_planning.voxel_parts import Nav3DConfig, VoxelPlanner, warm_kernels3d  # noqa: E402

RES = 0.25
SEABED_M = 16.0
BEAMS_H, BEAMS_V, RANGE_M = 64, 16, 20.0


def ping(rng: np.random.Generator, origin: np.ndarray) -> np.ndarray:
    """Returns (N, 3) in map of one ping from ``origin`` looking along +x."""
    az = np.radians(np.linspace(-45.0, 45.0, BEAMS_H))
    el = np.radians(np.linspace(-22.5, 22.5, BEAMS_V))
    a, e = np.meshgrid(az, el)
    d = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)
    r = rng.uniform(8.0, 25.0, len(d))
    down = d[:, 2] < 0
    to_bed = (SEABED_M + origin[2]) / np.maximum(-d[:, 2], 1e-9)
    r = np.where(down, np.minimum(r, to_bed), r)
    return origin + d * r[:, None]


def bench_mapper(world: VoxelSpec, window: VoxelWindow | None, x0: float, y0: float, pings: int
                 ) -> tuple[list[float], LogOddsVoxelMap]:
    cfg = MapperConfig(passing_distance_m=2.0, soft_cost_distance_m=1.0, static_confirm_s=0.4)
    vm = LogOddsVoxelMap(world, cfg, window)
    rng = np.random.default_rng(1)
    ms = []
    for i in range(pings):
        origin = np.array([x0 + 0.3 * i, y0, -8.0])
        pts = ping(rng, origin)
        t0 = time.perf_counter()
        vm.follow(origin[0], origin[1])
        vm.insert_cloud(pts, origin, RANGE_M, t_s=0.2 * i)
        ms.append((time.perf_counter() - t0) * 1e3)
    return ms, vm


def planner_for(world: VoxelSpec, window: VoxelWindow | None) -> VoxelPlanner:
    p = VoxelPlanner(Nav3DConfig(spec=world, window=window, astar=A3.AStar3DConfig(min_depth_m=1.0)))
    p.configure(NavigatorConfig(dwa=DwaConfig(passing_distance_m=2.0), planning_margin_m=0.3))
    return p


def planner_bytes(p: VoxelPlanner) -> int:
    arrays = (p.occupied3d, p.costmap3d, p.distance3d, p.margin3d)
    coarse = p.coarse.memory_bytes if p.coarse is not None else 0
    return sum(a.nbytes for a in arrays if a is not None) + p.workspace.memory_bytes + coarse


def bench_planner(p: VoxelPlanner, points: np.ndarray, at: tuple, goal: tuple, runs: int
                  ) -> tuple[list[float], list[float], float]:
    take, plan, length = [], [], 0.0
    p.progress(at, None)
    for _ in range(runs):
        t0 = time.perf_counter()
        p.take_map(points)
        t1 = time.perf_counter()
        found = p.plan(at, goal, 0, False)
        t2 = time.perf_counter()
        take.append((t1 - t0) * 1e3)
        plan.append((t2 - t1) * 1e3)
        length = float(np.linalg.norm(np.diff(found.points, axis=0), axis=1).sum())
    return take, plan, length


def stats(ms: list[float]) -> str:
    return f'{statistics.median(ms):8.2f} / {float(np.percentile(ms, 95)):8.2f}'


def main() -> None:
    pings = int(sys.argv[sys.argv.index('--pings') + 1]) if '--pings' in sys.argv else 150
    if '--cpu' in sys.argv:
        time.perf_counter = time.process_time          # the timings below read it at each call
        print('(times in process CPU time)')
    warm_kernels3d()
    small = VoxelSpec.from_bounds(-10.0, -10.0, 25.0, 25.0, 20.0, RES)
    big = VoxelSpec.from_bounds(0.0, 0.0, 2000.0, 2000.0, 20.0, RES)
    win = VoxelWindow.of(big, 50.0, 1.0)
    bench_mapper(small, None, -8.0, 7.5, 5)                                 # warm the shapes
    ms_s, vm_s = bench_mapper(small, None, -8.0, 7.5, min(pings, 100))      # 30 m across box_trap's world
    ms_b, vm_b = bench_mapper(big, win, 500.0, 1000.0, pings)
    mid = VoxelSpec.from_bounds(0.0, 0.0, 400.0, 400.0, 20.0, RES)
    ms_m, _ = bench_mapper(mid, VoxelWindow.of(mid, 50.0, 1.0), 100.0, 200.0, pings)
    print(f'mapper, one ping (median / p95 [ms]); {pings} pings, 0.3 m apart')
    print(f'  box_trap world {small.nx}×{small.ny}×{small.nz} (no window)  {stats(ms_s)}')
    print(f'  2 km world, 50 m window {win.nx}×{win.ny}×{big.nz}      {stats(ms_b)}   ({vm_b.shifts} shifts)')
    per_voxel = small.nx * small.ny / (win.nx * win.ny)           # box_trap's voxels over the window's
    print(f'  400 m world, 50 m window             {stats(ms_m)}')
    print(f'  ratio 2 km / box_trap (median)       {statistics.median(ms_b) / statistics.median(ms_s):8.2f}   '
          f'per voxel {statistics.median(ms_b) / statistics.median(ms_s) * per_voxel:.2f}'
          f';  2 km / 400 m {statistics.median(ms_b) / statistics.median(ms_m):.2f}')

    p_s = planner_for(small, None)
    take_s, plan_s, len_s = bench_planner(p_s, vm_s.occupied_centres(), (0.0, 0.0, 8.0), (20.0, 20.0, 8.0), 5)
    p_b = planner_for(big, win)
    rng = np.random.default_rng(7)
    at, goal = (1000.0, 1000.0, 8.0), (1707.0, 1707.0, 8.0)
    step = win.step
    for _ in range(200):                                    # pillars seen before, in the coarse layer
        cx, cy = rng.uniform(1030.0, 1700.0, 2)
        p_b.coarse.write((0, int(cy) - 2, int(cx) - 2), np.ones((int(20 / (RES * step)), 4, 4), bool), 'max')
    # the mapper's returns moved to the vehicle's place
    centres = vm_b.occupied_centres() + np.array([at[0] - vm_b.spec.origin_x - 25.0,
                                                  at[1] - vm_b.spec.origin_y - 25.0, 0.0])
    take_b, plan_b, len_b = bench_planner(p_b, centres, at, goal, 5)
    straight = math.dist(at[:2], goal[:2])
    print('planner (median [ms]): take_map, plan')
    print(f'  box_trap world, goal 28 m away       {statistics.median(take_s):8.2f} {statistics.median(plan_s):8.2f}')
    print(f'  2 km world, goal {straight:.0f} m away, 200 pillars  {statistics.median(take_b):8.2f} '
          f'{statistics.median(plan_b):8.2f}   route {len_b:.0f} m = {len_b / straight:.3f} × the straight line')
    p_m = planner_for(mid, VoxelWindow.of(mid, 50.0, 1.0))
    _, plan_m, _ = bench_planner(p_m, centres - np.array([800.0, 800.0, 0.0]), (200.0, 200.0, 8.0),
                                 (340.0, 340.0, 8.0), 5)
    print(f'  400 m world, goal 198 m away, no pillars            {statistics.median(plan_m):8.2f}')
    print(f'  ratio 2 km / box_trap (plan)         {statistics.median(plan_b) / statistics.median(plan_s):8.2f}   '
          f'per voxel {statistics.median(plan_b) / statistics.median(plan_s) * per_voxel:.2f}'
          f';  2 km (1 km route) / 400 m (198 m route) {statistics.median(plan_b) / statistics.median(plan_m):.2f}')
    n_s, n_b = int(np.prod(small.shape)), win.nx * win.ny * big.nz
    print('memory [MB] (bytes per voxel)')
    print(f'  mapper  box_trap {vm_s.memory_bytes / 1e6:7.1f} ({vm_s.memory_bytes / n_s:.1f})   '
          f'2 km window {vm_b.memory_bytes / 1e6:7.1f} ({vm_b.memory_bytes / n_b:.1f})')
    print(f'  planner box_trap {planner_bytes(p_s) / 1e6:7.1f} ({planner_bytes(p_s) / n_s:.1f})   '
          f'2 km window {planner_bytes(p_b) / 1e6:7.1f} ({planner_bytes(p_b) / n_b:.1f}), coarse tiles '
          f'{p_b.coarse.memory_bytes / 1e6:.2f} MB')
    deep = VoxelSpec.from_bounds(0.0, 0.0, 2000.0, 2000.0, 100.0, RES)
    vm_d = LogOddsVoxelMap(deep, MapperConfig(), VoxelWindow.of(deep, 50.0, 1.0))
    print(f'  mapper, 2 km × 2 km × 100 m world (window 200×200×400 = 16 M voxels): {vm_d.memory_bytes / 1e6:.0f} MB')


if __name__ == '__main__':
    main()
