"""Seeded random scenes beyond the paper's four, each run closed loop: is the goal reached without
passing an obstacle closer than the passing distance?

    python scripts/random_scenes.py --seeds 0-19 [--current 0.25 -0.1] [--noise 3.0] [--keep DIR]

A scene is 30 m × 30 m with 4–11 obstacles of every type at random (circles, walls, corners, open
rectangles at any orientation), start and goal in opposite corners.  Before running, a 0.1 m grid
of the true distance field says whether a way exists that keeps 2 m from everything; scenes
without one are listed and not run.  Prints one Markdown row per scene and a summary.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml
from scipy import ndimage

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_sim.scene import distance, load_scene  # noqa: E402
from uv_sim.tools.runner import run_scenario  # noqa: E402

SIZE_M = 30.0
PASSING_M = 2.0


def random_scene(seed: int) -> dict:
    """A scene file's content for ``seed``."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(rng.integers(4, 12)):
        c = [float(v) for v in rng.uniform(3.0, SIZE_M - 3.0, 2)]
        kind = rng.random()
        if kind < 0.5:
            obstacles.append({'type': 'circle', 'center': c, 'radius': float(rng.uniform(0.3, 1.5))})
        elif kind < 0.75:
            a, length = rng.uniform(0.0, 2 * math.pi), rng.uniform(2.0, 7.0)
            end = [c[0] + length * math.cos(a), c[1] + length * math.sin(a)]
            obstacles.append({'type': 'polyline', 'points': [c, end], 'thickness': 0.4})
        elif kind < 0.9:
            obstacles.append({'type': 'half_rectangle', 'center': c, 'width': float(rng.uniform(4.0, 9.0)),
                              'depth': float(rng.uniform(3.0, 6.0)),
                              'orientation_deg': float(rng.uniform(0.0, 360.0)), 'thickness': 0.5})
        else:
            obstacles.append({'type': 'corner', 'vertex': c, 'leg_length': float(rng.uniform(3.0, 6.0)),
                              'orientation_deg': float(rng.uniform(0.0, 360.0)), 'thickness': 0.5})
    start, goal = ([1.0, 1.0], [SIZE_M - 2.0, SIZE_M - 2.0]) if seed % 2 == 0 else \
        ([1.0, SIZE_M - 2.0], [SIZE_M - 2.0, 1.0])
    yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return {'name': f'random{seed}',
            'bounds': {'x_min': -2.5, 'y_min': -2.5, 'x_max': SIZE_M + 0.5, 'y_max': SIZE_M + 0.5},
            'start': {'x': start[0], 'y': start[1], 'yaw': yaw, 'depth': 2.0},
            'goal': {'x': goal[0], 'y': goal[1]}, 'obstacles': obstacles}


def clear_way_exists(scene_file: Path, clearance_m: float = PASSING_M) -> bool:
    """True when start and goal are joined by cells at least ``clearance_m`` from every obstacle."""
    sc = load_scene(scene_file)
    res = 0.1
    xs = np.arange(sc.bounds.x_min + res / 2, sc.bounds.x_max, res)
    ys = np.arange(sc.bounds.y_min + res / 2, sc.bounds.y_max, res)
    gx, gy = np.meshgrid(xs, ys)
    d = distance(sc.geometry, np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
    labels, _ = ndimage.label(d >= clearance_m, structure=np.ones((3, 3)))

    def label_at(x: float, y: float) -> int:
        return int(labels[int(round((y - ys[0]) / res)), int(round((x - xs[0]) / res))])

    a, b = label_at(sc.start.x, sc.start.y), label_at(sc.goal.x, sc.goal.y)
    return a != 0 and a == b


def seeds_arg(text: str) -> list[int]:
    """'0-19' or '3,5,8' → seeds."""
    out: list[int] = []
    for part in text.split(','):
        lo, _, hi = part.partition('-')
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=seeds_arg, default=seeds_arg('0-19'))
    ap.add_argument('--current', type=float, nargs=2, default=(0.0, 0.0), metavar=('EAST', 'NORTH'),
                    help='ocean current [m/s]')
    ap.add_argument('--noise', type=float, default=0.0, help='force disturbance sigma [N]')
    ap.add_argument('--keep', type=Path, help='write the scene files here (default: a temporary folder)')
    args = ap.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix='uv_random_scenes_'))
    folder.mkdir(parents=True, exist_ok=True)
    over = {'vehicle_sim': {'current_x_mps': args.current[0], 'current_y_mps': args.current[1],
                            'force_noise_sigma_n': args.noise}}
    print('| seed | reached | time to goal [s] | path length [m] | min clearance [m] | replans |')
    print('| --- | --- | --- | --- | --- | --- |')
    ran, ok, skipped, least = 0, 0, [], math.inf
    for seed in args.seeds:
        path = folder / f'random{seed}.yaml'
        path.write_text(yaml.safe_dump(random_scene(seed), sort_keys=False))
        if not clear_way_exists(path):
            skipped.append(seed)
            continue
        r = run_scenario(path, overrides=over, timeout_s=400.0)
        ran += 1
        good = r.reached_goal and not r.collision and r.min_clearance_m >= PASSING_M
        ok += good
        least = min(least, r.min_clearance_m)
        t = f'{r.time_to_goal_s:.1f}' if r.time_to_goal_s is not None else '—'
        print(f'| {seed} | {"yes" if r.reached_goal else "no (" + r.end_reason + ")"} | {t} '
              f'| {r.path_length_m:.1f} | {r.min_clearance_m:.2f} | {r.replans} |', flush=True)
    print(f'\n{ok} of {ran} reached with at least {PASSING_M:g} m clearance (least {least:.2f} m); '
          f'no 2 m-clear way, not run: {skipped or "none"}; scenes in {folder}')
    sys.exit(0 if ok == ran else 1)


if __name__ == '__main__':
    main()
