"""Benchmarks of every hot path against reference implementations, measured side by side.

    make bench                                   # all; rewrites bench/README.md
    python bench/bench.py [astar] [local] [loop]  # some sections, printed only

A*: this package (octile and paper heuristics) against pyastar2d (C++), tcod (C, exact 10/14),
python-pathfinding (pure Python, 250² only) and scipy's Dijkstra as the cost oracle, on seeded
20 % random grids (a path guaranteed) and a serpentine maze, start and goal in opposite corners.
All planners run on the same 8-connected graph with corner cutting allowed (what the references
do); costs are given in the 10/14 metric of the paper against the Dijkstra optimum.
Also: the first plan in a fresh process (cold and warm numba cache), one DWA step, one mapper
scan update, and each paper scene closed loop (sim time / wall time, peak memory).
"""

from __future__ import annotations

import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from uv_planning import astar as A  # noqa: E402
from uv_planning.oracle import dijkstra_cost  # noqa: E402


def random_grid(n: int, seed: int = 0, density: float = 0.2) -> np.ndarray:
    """Free mask (True = free) with start and goal connected."""
    rng = np.random.default_rng(seed)
    while True:
        free = rng.random((n, n)) >= density
        free[0, 0] = free[-1, -1] = True
        labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
        if labels[0, 0] == labels[-1, -1]:
            return free


def maze_grid(n: int) -> np.ndarray:
    """Serpentine: a wall every 4 rows with a gap at alternating ends (worst case for A*)."""
    free = np.ones((n, n), bool)
    for k, r in enumerate(range(2, n - 1, 4)):
        free[r, :] = False
        free[r, (n - 2 if k % 2 == 0 else 0):(n if k % 2 == 0 else 2)] = True
    return free


def optimum(free: np.ndarray) -> float:
    """The Dijkstra optimum (uv_planning.oracle) on the 8-connected 10/14 graph, corner cutting allowed."""
    n = free.shape[0]
    return dijkstra_cost(np.where(free, 1.0, np.inf), (0, 0), (n - 1, n - 1), corner_cutting=True)


def cost_10_14(path: np.ndarray) -> float:
    """Cost of a cell path in the paper's metric."""
    d = np.abs(np.diff(np.asarray(path), axis=0))
    return float(np.where(d.sum(axis=1) == 2, 14.0, 10.0).sum())


def timed(fn, repeats: int) -> tuple[list[float], object]:
    out, times = None, []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t) * 1e3)
    return times, out


def astar_rows(sizes=(250, 1000, 2000), repeats=10) -> list[dict]:
    import pyastar2d
    import tcod.path
    rows = []
    for n in sizes:
        for kind, free in (('random 20 %', random_grid(n)), ('maze', maze_grid(n))):
            best = optimum(free)
            mult = np.where(free, 1.0, np.inf)
            w32 = np.where(free, 1.0, np.inf).astype(np.float32)
            cost_int = free.astype(np.int32)
            goal = (n - 1, n - 1)
            reps = repeats if n <= 1000 else max(repeats // 2, 3)
            ws_octile, ws_paper = A.AStarWorkspace(), A.AStarWorkspace()
            cands = {
                # The planner node keeps one workspace per map; "fresh" allocates it every call.
                'uv_navigation octile': lambda m=mult, g=goal, ws=ws_octile: A.astar(
                    m, (0, 0), g, 'octile', True, workspace=ws),
                'uv_navigation octile, fresh buffers': lambda m=mult, g=goal: A.astar(
                    m, (0, 0), g, 'octile', True),
                'uv_navigation paper': lambda m=mult, g=goal, ws=ws_paper: A.astar(
                    m, (0, 0), g, 'paper', True, workspace=ws),
                'pyastar2d (C++)': lambda w=w32, g=goal: pyastar2d.astar_path(w, (0, 0), g, allow_diagonal=True),
                'tcod (C, 10/14)': lambda c=cost_int, g=goal: tcod.path.path2d(
                    c, start_points=[(0, 0)], end_points=[g], cardinal=10, diagonal=14),
            }
            if n <= 250:
                cands['python-pathfinding'] = lambda f=free: pathfinding_path(f)
            outs = {name: fn() for name, fn in cands.items()}    # warm (numba compile, caches)
            times = {name: [] for name in cands}
            for rep in range(reps):                               # interleaved: same machine state
                for name, fn in cands.items():
                    if 'pathfinding' in name and rep >= 3:
                        continue
                    t = time.perf_counter()
                    fn()
                    times[name].append((time.perf_counter() - t) * 1e3)
            results = {}
            for name, out in outs.items():
                if isinstance(out, A.PlanResult):
                    path, exp = out.cells, out.expansions
                else:
                    path, exp = np.asarray(out), None
                results[name] = (times[name], cost_10_14(path), exp)
            ref = statistics.median(results['pyastar2d (C++)'][0])
            for name, (times, cost, exp) in results.items():
                med = statistics.median(times)
                rows.append({'grid': f'{n}² {kind}', 'planner': name, 'median_ms': med,
                             'spread_ms': f'{min(times):.1f}–{max(times):.1f}', 'expansions': exp,
                             'cost_vs_opt': cost / best, 'ratio_pyastar2d': med / ref})
    return rows


def pathfinding_path(free: np.ndarray):
    from pathfinding.core.diagonal_movement import DiagonalMovement
    from pathfinding.core.grid import Grid
    from pathfinding.finder.a_star import AStarFinder
    grid = Grid(matrix=free.astype(int).tolist())
    n = free.shape[0]
    path, _ = AStarFinder(diagonal_movement=DiagonalMovement.always).find_path(
        grid.node(0, 0), grid.node(n - 1, n - 1), grid)
    return np.array([(p.y, p.x) for p in path])


def first_plan_in_fresh_process() -> dict:
    """Wall time of import + first 1000² plan in a new interpreter, cold and warm numba cache."""
    code = ('import time; t = time.perf_counter(); import numpy as np; from uv_planning import astar as A; '
            'm = np.ones((1000, 1000)); A.astar(m, (0, 0), (999, 999)); print(time.perf_counter() - t)')
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        for label in ('cold', 'warm'):
            res = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                                 check=True)
            out[label] = float(res.stdout.strip()) * 1e3
    return out


def dwa_row(repeats=50) -> dict:
    from uv_planning.dwa import Critics, DistanceField, DwaConfig, PathReference, dwa_step
    from uv_planning.grid import GridSpec, obstacle_distance_m
    spec = GridSpec.from_bounds(0, 0, 25, 25, 0.1)
    occ = np.zeros(spec.shape, bool)
    occ[118:125, 148:155] = True                               # a post 2.5 m off the path
    dist = obstacle_distance_m(occ, spec)
    crit = Critics(DwaConfig(), DistanceField(spec, dist))
    xs = np.linspace(1, 24, 231)
    path = PathReference(np.stack([xs, xs], axis=1))
    times, _ = timed(lambda: dwa_step(5.0, 5.0, 0.7, 0.8, 0.1, path, crit), repeats)
    return {'what': 'DWA step, 21 × 41 samples, 3 s at 0.1 s, 250²', 'median_ms': statistics.median(times),
            'target_ms': 2.0}


def mapper_rows(repeats=30) -> list[dict]:
    from uv_planning.grid import GridSpec
    from uv_planning.mapping import MapperConfig, OccupancyMapper
    from uv_sim.radar import Radar, RadarConfig
    from uv_sim.scene import load_scene
    scene = load_scene(ROOT / 'config' / 'scenes' / 'fig3b.yaml')
    radar = Radar(RadarConfig())
    rows = []
    for n, res in ((250, 0.1), (1000, 0.025)):
        spec = GridSpec.from_bounds(-2.5, -2.5, 22.5, 22.5, res)
        m = OccupancyMapper(spec, MapperConfig())
        poses = [(2.0 + 0.3 * k, 2.0 + 0.3 * k, 0.8) for k in range(repeats)]
        scans = [radar.scan(scene.geometry, *p) for p in poses]
        times = []
        for p, r in zip(poses, scans):
            t = time.perf_counter()
            m.integrate_scan(*p, radar.body_angles_rad, r, 10.0)
            m.costmap()
            times.append((time.perf_counter() - t) * 1e3)
        rows.append({'what': f'mapper: 360-beam scan + virtual obstacles + costmap, {n}²',
                     'median_ms': statistics.median(times), 'target_ms': 5.0 if n == 250 else None})
    return rows


def sim_alone_row(wall_s: float = 5.0) -> dict:
    """vehicle_sim at real_time_factor 0 with a /clock subscriber: simulated / wall seconds."""
    import rclpy
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from uv_common.ros import make_executor
    from uv_sim.vehicle_sim_node import VehicleSimNode
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = VehicleSimNode(context=ctx, parameter_overrides=[
        Parameter('scene_file', value=str(ROOT / 'config' / 'scenes' / 'fig3d.yaml')),
        Parameter('publish_clock', value=True), Parameter('real_time_factor', value=0.0)])
    probe = rclpy.create_node('bench_probe', context=ctx)
    clock = []
    probe.create_subscription(Clock, '/clock', lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9), 50)
    ex = make_executor(ctx)
    ex.add_node(node)
    ex.add_node(probe)
    while not clock:
        ex.spin_once(timeout_sec=0.1)
    sim0, t0 = clock[-1], time.perf_counter()
    while time.perf_counter() - t0 < wall_s:
        ex.spin_once(timeout_sec=0.1)
    rate = (clock[-1] - sim0) / (time.perf_counter() - t0)
    ex.shutdown()
    probe.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return {'scene': 'vehicle_sim alone', 'reached': '—', 'sim_s': clock[-1] - sim0, 'wall_s': wall_s,
            'x_real_time': rate}


def closed_loop_rows() -> list[dict]:
    from uv_sim.tools.runner import run_scenario
    rows = []
    for scene in ('fig3a', 'fig3b', 'fig3c', 'fig3d'):
        r = run_scenario(ROOT / 'config' / 'scenes' / f'{scene}.yaml', timeout_s=300)
        rows.append({'scene': scene, 'reached': r.reached_goal, 'sim_s': r.sim_time_s,
                     'wall_s': r.wall_time_s, 'x_real_time': r.sim_time_s / r.wall_time_s})
    return rows


def astar_lines() -> list[str]:
    lines = ['## A*', '', '| grid | planner | median [ms] | spread [ms] | expansions | cost / optimum '
             '| time / pyastar2d |', '| --- | --- | --- | --- | --- | --- | --- |']
    rows = astar_rows()
    for r in rows:
        exp = '' if r['expansions'] is None else str(r['expansions'])
        lines.append(f"| {r['grid']} | {r['planner']} | {r['median_ms']:.1f} | {r['spread_ms']} | {exp} "
                     f"| {r['cost_vs_opt']:.4f} | {r['ratio_pyastar2d']:.2f} |")
        print(lines[-1], flush=True)
    med = {(r['grid'], r['planner']): r['median_ms'] for r in rows}
    ours, rand, maze = 'uv_navigation octile', '1000² random 20 %', '1000² maze'
    lines += ['', 'Targets (issue 5), from this run: 1000² random, octile / pyastar2d = '
              f"{med[rand, ours] / med[rand, 'pyastar2d (C++)']:.2f} (≤ 1.5), octile / tcod = "
              f"{med[rand, ours] / med[rand, 'tcod (C, 10/14)']:.2f} (≤ 0.5); 1000² maze "
              f'{med[maze, ours]:.1f} ms (≤ 150).']
    print(lines[-1], flush=True)
    fp = first_plan_in_fresh_process()
    return lines + ['', f"First 1000² plan in a fresh process (import included): cold cache "
                    f"{fp['cold']:.0f} ms, warm cache {fp['warm']:.0f} ms (target ≤ 1000 ms warm).", '']


def local_lines() -> list[str]:
    lines = ['## DWA and mapper', '', '| what | median [ms] | target [ms] |', '| --- | --- | --- |']
    for r in [dwa_row(), *mapper_rows()]:
        lines.append(f"| {r['what']} | {r['median_ms']:.2f} | {r['target_ms'] or '—'} |")
        print(lines[-1], flush=True)
    return lines + ['']


def loop_lines() -> list[str]:
    lines = ['## Closed loop (run_scenario, all nodes in one process)', '',
             '| scene | reached | sim [s] | wall [s] | × real time (target 50) |',
             '| --- | --- | --- | --- | --- |']
    for r in [*closed_loop_rows(), sim_alone_row()]:
        lines.append(f"| {r['scene']} | {r['reached']} | {r['sim_s']:.1f} | {r['wall_s']:.1f} "
                     f"| {r['x_real_time']:.1f} |")
        print(lines[-1], flush=True)
    return lines


SECTIONS = {'astar': astar_lines, 'local': local_lines, 'loop': loop_lines}


def main(sections: list[str]) -> None:
    """Run the sections asked for (default all); rewrite bench/README.md when all ran."""
    lines = [f'Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
             f'Python {platform.python_version()}, {time.strftime("%Y-%m-%d")}', '']
    asked = sections or list(SECTIONS)
    # The A* section allocates over a gigabyte (the 2000² oracle); the timings of the small
    # kernels after it came out ~1.7× slower, so it runs last and is printed first.
    out = {name: SECTIONS[name]() for name in sorted(asked, key=lambda n: n == 'astar')}
    for name in asked:
        lines += out[name]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    lines += ['', f'Peak memory of the benchmark process: {peak:.0f} MiB.']
    text = '\n'.join(lines)
    print(text)
    if not sections:
        Path(__file__).with_name('README.md').write_text(
            '# Benchmarks\n\nRegenerate with `make bench` (this file is rewritten).\n\n' + text + '\n')


if __name__ == '__main__':
    main(sys.argv[1:])
