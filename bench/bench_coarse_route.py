"""Issue 26 in 2-D, measured side by side in one run; printed only (no timed asserts).

    python bench/bench_coarse_route.py [route] [mapper] [loop] [--runs N]

route:  a 1 km route over a 2 km × 2 km area with 200 obstacles (discs of 2–8 m radius, seeded),
        every one of them already in the coarse layer (1 m cells), the vehicle's 60 m window at
        0.1 m round the start: GridPlanner.take_map (the window into the coarse layer) and
        GridPlanner.plan (the coarse route, then the fine A* in the window to the join), against
        the exact optimum on a fine grid: octile A* (uv_planning.astar, the same planning margin:
        cells nearer than radius + passing distance + planning margin to a disc's centre are
        blocked) at 0.5 m over the route's box (start and goal with 100 m round them; 0.1 m over
        that box is 22 M cells, not affordable here), its path's length raw and string-pulled on
        the same grid (its any-angle length, the nearer one to the true optimum).  Ratios of the
        lengths and of the times.
mapper: the mapper's update per scan (OccupancyMapper.integrate_scan + update_pose, 360 beams,
        10 m range, the same scans and poses) on fig3d's 25 m × 25 m world (one fixed grid) and
        on fixed 60 m and 100 m worlds (the scans inside them, away from their edges) and on a
        2 km × 2 km world at 0.1 m (a 60 m rolling window; the fixed grid would be 400 M cells):
        median per scan, the ratios, and each map's array bytes.
loop:   the closed loop in one process (``run_scenario``) on fig3d and on
        test/scenes/long_corridor_2d.yaml (160 m × 40 m, the 60 m window rolling, the trap half
        way), alternated over two rounds (the machine's load moves each run by 2x): reached,
        clearance, sim time, wall time, and the real-time factors over the rounds with their ratio.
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

from uv_planning import astar as A  # noqa: E402
from uv_planning.coarse import CoarseLayer, _shortcut  # noqa: E402
from uv_planning.grid import LETHAL, GridSpec, layer_costmap, obstacle_distance_m, rolling_grid  # noqa: E402
from uv_planning.grid_parts import GridMap, GridPlanner  # noqa: E402
from uv_planning.mapping import MapperConfig, OccupancyMapper  # noqa: E402
from uv_planning.navigator import NavigatorConfig  # noqa: E402
from uv_sim.radar import Radar, RadarConfig  # noqa: E402
from uv_sim.scene import load_scene  # noqa: E402

HALF_M = 1000.0
START, GOAL = (-500.0, -30.0), (500.0, 30.0)
MARGIN_M = 2.0 + 0.3                       # passing distance + planning margin (the defaults)


def obstacles(seed: int = 26, n: int = 200) -> np.ndarray:
    """(n, 3) discs (x, y, radius) [m] over the area, none within 15 m of start or goal; a quarter of
    them on the line between the two, so that the route has to go round some.
    """
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        if len(out) < n // 4:
            t = rng.uniform(0.05, 0.95)
            x, y = START[0] + t * (GOAL[0] - START[0]), START[1] + t * (GOAL[1] - START[1]) + rng.normal(0, 15)
        else:
            x, y = rng.uniform(-HALF_M + 10, HALF_M - 10, 2)
        r = rng.uniform(2.0, 8.0)
        if min(math.hypot(x - p[0], y - p[1]) for p in (START, GOAL)) > 15.0 + r:
            out.append((x, y, r))
    return np.array(out)


def discs_mask(spec: GridSpec, discs: np.ndarray, grow_m: float = 0.0) -> np.ndarray:
    """Cells of ``spec`` whose centre is within a disc (radius + ``grow_m``)."""
    mask = np.zeros(spec.shape, bool)
    for x, y, r in discs:
        rr = r + grow_m
        r0, c0 = spec.world_to_cell(x - rr, y - rr)
        r1, c1 = spec.world_to_cell(x + rr, y + rr)
        r0, c0, r1, c1 = max(int(r0), 0), max(int(c0), 0), min(int(r1) + 1, spec.height), min(int(c1) + 1, spec.width)
        if r0 >= r1 or c0 >= c1:
            continue
        cx, cy = spec.cell_to_world(np.arange(r0, r1)[:, None], np.arange(c0, c1)[None, :])
        mask[r0:r1, c0:c1] |= np.hypot(cx - x, cy - y) <= rr
    return mask


def timed(fn, runs: int) -> tuple[float, object]:
    """(median wall time [ms], last result) of ``runs`` calls."""
    out, ms = None, []
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        ms.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(ms), out


def bench_route(runs: int) -> None:
    discs = obstacles()
    world = (-HALF_M, -HALF_M, HALF_M, HALF_M)
    # the coarse layer, as if every obstacle had been seen: its 1 m cells holding a disc's cell
    coarse_spec = GridSpec.from_bounds(*world, 1.0)
    coarse_codes = np.where(discs_mask(coarse_spec, discs), LETHAL, -1).astype(np.int8)   # the rest unseen
    # the window at 0.1 m round the start, as the mapper gives it (its corner on whole 1 m cells)
    win = GridSpec(math.floor(START[0]) - 30.0, math.floor(START[1]) - 30.0, 0.1, 600, 600)
    occ = discs_mask(win, discs)
    values = layer_costmap(obstacle_distance_m(occ, win), occ, 2.0, 1.0)

    def fresh() -> GridPlanner:
        gp = GridPlanner(A.AStarConfig(), world, 1.0)
        gp.configure(NavigatorConfig())
        gp.coarse = CoarseLayer(1.0, win.origin_x, win.origin_y)
        lo = gp.coarse.cell(-HALF_M + 0.5, -HALF_M + 0.5)
        gp.coarse.tiles.write(lo, coarse_codes)
        return gp

    gp = fresh()
    gp.take_map(GridMap(values, win))
    gp.plan(START, GOAL, 0, False)                                # compile, warm
    take_ms, _ = timed(lambda: gp.take_map(GridMap(values, win)), runs)
    plan_ms, cand = timed(lambda: gp.plan(START, GOAL, 0, False), runs)
    length = A.path_length_m(cand.points)
    # the exact optimum on a 0.5 m grid over the route's box
    res = 0.5
    box = GridSpec.from_bounds(min(START[0], GOAL[0]) - 100, min(START[1], GOAL[1]) - 100,
                               max(START[0], GOAL[0]) + 100, max(START[1], GOAL[1]) + 100, res)
    t0 = time.perf_counter()
    blocked = discs_mask(box, discs, MARGIN_M)
    mult = np.where(blocked, np.inf, 1.0)
    build_ms = (time.perf_counter() - t0) * 1e3
    s, g = (tuple(int(v) for v in box.world_to_cell(*p)) for p in (START, GOAL))
    A.astar(mult, s, g, 'octile')
    fine_ms, best = timed(lambda: A.astar(mult, s, g, 'octile', max_expansions=50_000_000), max(runs // 3, 1))
    x, y = box.cell_to_world(best.cells[:, 0], best.cells[:, 1])
    fine_len = A.path_length_m(np.stack([x, y], axis=1))
    keep = _shortcut(blocked, best.cells.astype(np.int64))
    xs, ys = box.cell_to_world(best.cells[keep, 0], best.cells[keep, 1])
    pulled_len = A.path_length_m(np.stack([xs, ys], axis=1))
    straight = math.hypot(GOAL[0] - START[0], GOAL[1] - START[1])
    pts = cand.points
    gap = np.hypot(pts[:, None, 0] - discs[None, :, 0], pts[:, None, 1] - discs[None, :, 1]) - discs[None, :, 2]
    d = gap.min(axis=1)
    print(f'route: 1 km ({straight:.0f} m straight), 2 km × 2 km, {len(discs)} discs, {runs} runs, medians')
    print(f'  coarse layer: {len(gp.coarse.tiles)} tiles, {gp.coarse.memory_bytes / 1e3:.0f} kB '
          f'(dense 2 km × 2 km at 1 m: {4e6 / 1e3:.0f} kB)')
    print(f'  take_map (window into the coarse layer, distance field): {take_ms:8.1f} ms')
    print(f'  plan (coarse route + fine A* to the join):              {plan_ms:8.1f} ms   ({cand.summary})')
    print(f'  exact A* on the 0.5 m grid ({box.width}×{box.height}):           {fine_ms:8.1f} ms   '
          f'(+ {build_ms:.0f} ms to build it; {best.expansions} expansions)')
    print(f'  time ratio exact / plan: {fine_ms / plan_ms:.1f}x')
    print(f'  length: route {length:.1f} m, exact 0.5 m grid {fine_len:.1f} m (string-pulled {pulled_len:.1f} m), '
          f'straight {straight:.1f} m')
    print(f'  ratio route / exact grid path {length / fine_len:.4f}, route / string-pulled {length / pulled_len:.4f}; '
          f'closest approach of the route to a disc {d.min():.2f} m (margin {MARGIN_M} m)')


def scans(scene_file: Path, n: int) -> list[tuple[float, float, float, np.ndarray]]:
    """``n`` (x, y, yaw, ranges) along fig3d's diagonal, the radar of the defaults."""
    scene = load_scene(scene_file)
    radar = Radar(RadarConfig())
    out = []
    for k in range(n):
        t = k / max(n - 1, 1)
        x, y = 0.2 + 11.0 * t, 0.2 + 11.0 * t + 0.3 * math.sin(7 * t)
        out.append((x, y, 0.785, radar.scan(scene.geometry, x, y, 0.785)))
    return out, radar


def bench_mapper(runs: int) -> None:
    fig3d = ROOT / 'config' / 'scenes' / 'fig3d.yaml'
    readings, radar = scans(fig3d, 120)
    small = GridSpec.from_bounds(-2.5, -2.5, 22.5, 22.5, 0.1)
    sixty = GridSpec.from_bounds(-25.0, -25.0, 35.0, 35.0, 0.1)
    hundred = GridSpec.from_bounds(-50.0, -50.0, 50.0, 50.0, 0.1)
    big = GridSpec.from_bounds(-1000.0, -1000.0, 1000.0, 1000.0, 0.1)
    makers = (('fig3d 25 m world, fixed grid', lambda: OccupancyMapper(small, MapperConfig())),
              ('60 m world, fixed grid', lambda: OccupancyMapper(sixty, MapperConfig())),
              ('100 m world, fixed grid', lambda: OccupancyMapper(hundred, MapperConfig())),
              ('2 km world, 60 m rolling window', lambda: OccupancyMapper(big, MapperConfig(),
                                                                          rolling_grid(big, 60.0, 1.0))))
    per: dict[str, list[float]] = {name: [] for name, _ in makers}
    last = {}
    for _ in range(runs):                       # interleaved, so that a busy spell hits them alike
        for name, make in makers:
            m = make()
            for x, y, yaw, r in readings[:3]:                   # warm (compile) outside the timing
                m.integrate_scan(x, y, yaw, radar.body_angles_rad, r, radar.config.range_max_m)
            m = make()
            ms = []
            for k, (x, y, yaw, r) in enumerate(readings):
                t0 = time.perf_counter()
                m.update_pose(x, y)
                m.integrate_scan(x, y, yaw, radar.body_angles_rad, r, radar.config.range_max_m, t_s=0.1 * k)
                ms.append((time.perf_counter() - t0) * 1e3)
            per[name].append(statistics.median(ms))
            last[name] = m
    rows = []
    for name, _ in makers:
        m = last[name]
        nbytes = sum(a.nbytes for a in (m.log_odds, m.occupied, m.distance_m, m.evidence))
        rows.append((name, min(per[name]), nbytes, m.shifts, m.spec.shape))
    print(f'mapper: {len(readings)} scans of {radar.config.beams} beams along fig3d\'s diagonal, {runs} runs '
          f'interleaved, the least of their medians')
    for name, ms, nbytes, shifts, shape in rows:
        print(f'  {name:34s} {ms:7.3f} ms per scan  grid {shape[0]}×{shape[1]}, '
              f'{nbytes / 1e6:6.1f} MB of arrays, window moved {shifts} times')
    print(f'  ratios per scan: 2 km rolling / fig3d {rows[3][1] / rows[0][1]:.2f}x, / 60 m fixed '
          f'{rows[3][1] / rows[1][1]:.2f}x, / 100 m fixed {rows[3][1] / rows[2][1]:.2f}x (fig3d\'s grid '
          f'clips the scans\' 20 m box near its edges; the others hold all of it)')


def bench_loop(rounds: int = 2) -> None:
    import os
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from uv_sim.tools.runner import run_scenario
    scenes = (ROOT / 'config' / 'scenes' / 'fig3d.yaml', ROOT / 'test' / 'scenes' / 'long_corridor_2d.yaml')
    sums = {s.stem: [0.0, 0.0] for s in scenes}
    print(f'loop: one process, real nodes, sim time as fast as it goes; {rounds} rounds, alternated')
    for _ in range(rounds):
        for scene in scenes:
            r = run_scenario(scene, timeout_s=600.0)
            sums[scene.stem][0] += r.sim_time_s
            sums[scene.stem][1] += r.wall_time_s
            print(f'  {scene.stem:18s} reached {r.reached_goal}, clearance {r.min_clearance_m:.2f} m, '
                  f'path {r.path_length_m:.1f} m, sim {r.sim_time_s:.1f} s, wall {r.wall_time_s:.1f} s: '
                  f'{r.sim_time_s / max(r.wall_time_s, 1e-9):.2f}x real time, planning median / max '
                  f'{r.planning_ms["median"]:.1f} / {r.planning_ms["max"]:.1f} ms', flush=True)
    rtf = {k: v[0] / max(v[1], 1e-9) for k, v in sums.items()}
    print(f'  real-time factor over the rounds: fig3d {rtf["fig3d"]:.2f}x, long_corridor_2d '
          f'{rtf["long_corridor_2d"]:.2f}x; long / fig3d {rtf["long_corridor_2d"] / rtf["fig3d"]:.2f}')


def main() -> None:
    args = sys.argv[1:]
    runs = int(args[args.index('--runs') + 1]) if '--runs' in args else 7
    parts = [a for a in args if a in ('route', 'mapper', 'loop')] or ['route', 'mapper', 'loop']
    if 'route' in parts:
        bench_route(runs)
    if 'mapper' in parts:
        bench_mapper(runs)
    if 'loop' in parts:
        bench_loop()


if __name__ == '__main__':
    main()
