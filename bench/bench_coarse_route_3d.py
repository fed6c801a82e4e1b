"""The 3-D coarse route (issue 26): A* on the coarse cells in 3-D against the voxel plan in the
window it is refined by, measured side by side in one run (CPU time); printed only.

    python bench/bench_coarse_route_3d.py

seabed:  config/scenes/long/seabed_transit_3d.yaml's coarse layer as the sonar leaves it (the
         seabed's surface and the solids, 1 m cells), from (188, -1) at 10 m — where the 2.5-D route
         ended the run with NoPath — to the second waypoint (333, -8) at 16 m over hills that rise
         above it: the route's time, length, depths and its clearance by the scene's own distance.
2 km:    a 2 km × 2 km × 20 m world, a goal 1 km away diagonally, 200 pillars in the coarse layer
         (bench_voxel_window.py's): its box is merged into fewer layers (COARSE_SEARCH_CELLS).
Each against the whole plan (VoxelPlanner.plan: the coarse route and the voxel A* in the 50 m
window, an empty window that erases nothing of the coarse layer: ``coarse_replace_radius_m`` 0) on
the same planner: the route's share of a plan.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_planning import astar3d as A3  # noqa: E402
from uv_planning.dwa import DwaConfig  # noqa: E402
from uv_planning.navigator import NavigatorConfig  # noqa: E402
from uv_planning.voxel import VoxelSpec, VoxelWindow  # noqa: E402
from uv_planning.voxel_parts import Nav3DConfig, VoxelPlanner, resample_polyline, warm_kernels3d  # noqa: E402
from uv_sim.scene import parse_scene  # noqa: E402

RES = 0.25


def planner_for(world: VoxelSpec) -> VoxelPlanner:
    p = VoxelPlanner(Nav3DConfig(spec=world, window=VoxelWindow.of(world, 50.0, 1.0),
                                 astar=A3.AStar3DConfig(min_depth_m=1.0), coarse_replace_radius_m=0.0))
    p.configure(NavigatorConfig(dwa=DwaConfig(passing_distance_m=2.0), planning_margin_m=0.3))
    return p


def cpu_ms(fn, runs: int = 5) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(runs):
        t = time.process_time()
        out = fn()
        best = min(best, (time.process_time() - t) * 1e3)
    return best, out


def seabed_planner() -> tuple[VoxelPlanner, object]:
    scene = parse_scene(yaml.safe_load((ROOT / 'config/scenes/long/seabed_transit_3d.yaml').read_text()))
    b = scene.bounds
    world = VoxelSpec.from_bounds(b.x_min, b.y_min, b.x_max, b.y_max, 39.0, RES)
    p = planner_for(world)
    nx, ny, nz = int(b.x_max - b.x_min), int(b.y_max - b.y_min), 39
    xs, ys, ds = b.x_min + np.arange(nx) + 0.5, b.y_min + np.arange(ny) + 0.5, np.arange(nz) + 0.5
    seabed = scene.seabed.depth_at(*np.meshgrid(xs, ys))
    solid = ds[:, None, None] >= seabed[None] - 0.5
    occ = solid & ~np.roll(solid, 1, axis=0)
    k, r, c = np.nonzero(np.ones(occ.shape, bool))
    occ |= (scene.distance_3d(np.column_stack([xs[c], ys[r], -ds[k]]), with_seabed=False) < 0.5).reshape(occ.shape)
    p.coarse.write((0, 0, 0), occ, 'set')
    p.deepest_seabed_m = 37.0
    return p, scene


def main() -> None:
    warm_kernels3d()
    p, scene = seabed_planner()
    at, goal = (188.0, -1.0, 10.0), (333.333, -8.422, 16.0)
    p.progress(at, None)
    p.take_map(np.zeros((0, 3)))
    route_ms, route = cpu_ms(lambda: p.coarse_route(at, goal))
    plan_ms, _ = cpu_ms(lambda: p.plan(at, goal, 0, False))
    dense = resample_polyline(route, 0.25)[3:]
    clear = scene.distance_3d(np.column_stack([dense[:, :2], -dense[:, 2]])).min()
    length = np.linalg.norm(np.diff(route, axis=0), axis=1).sum()
    print('coarse route, CPU [ms] (best of 5), against the whole plan on the same planner')
    print(f'  seabed_transit_3d (188, -1) 10 m -> (333, -8) 16 m: route {route_ms:7.1f}  plan {plan_ms:7.1f}  '
          f'share {route_ms / plan_ms:.2f};  {length:.1f} m (straight {math.dist(at, goal):.1f} m), depths '
          f'{route[:, 2].min():.1f}-{route[:, 2].max():.1f} m, clearance {clear:.2f} m (scene distance)')
    big = VoxelSpec.from_bounds(0.0, 0.0, 2000.0, 2000.0, 20.0, RES)
    q = planner_for(big)
    rng = np.random.default_rng(7)
    for _ in range(200):
        cx, cy = rng.uniform(1030.0, 1700.0, 2)
        q.coarse.write((0, int(cy) - 2, int(cx) - 2), np.ones((20, 4, 4), bool), 'max')
    at, goal = (1000.0, 1000.0, 8.0), (1707.0, 1707.0, 8.0)
    q.progress(at, None)
    q.take_map(np.zeros((0, 3)))
    route_ms, route = cpu_ms(lambda: q.coarse_route(at, goal), 3)
    plan_ms, _ = cpu_ms(lambda: q.plan(at, goal, 0, False), 3)
    length = np.linalg.norm(np.diff(route[:, :2], axis=0), axis=1).sum()
    print(f'  2 km world, goal 1 km away, 200 pillars:           route {route_ms:7.1f}  plan {plan_ms:7.1f}  '
          f'share {route_ms / plan_ms:.2f};  {length:.1f} m = {length / math.dist(at[:2], goal[:2]):.3f} × '
          'the straight line')


if __name__ == '__main__':
    main()
