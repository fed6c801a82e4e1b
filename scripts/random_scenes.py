"""Seeded random scenes beyond the paper's four, each run closed loop: is the goal reached without
passing an obstacle closer than the passing distance?

    python scripts/random_scenes.py --seeds 0-19 [--current 0.25 -0.1] [--noise 3.0] [--keep DIR]

The scenes are ``uv_sim.tools.scene_gen``'s (2-D, default options): 30 m × 30 m with 4–11
obstacles of every type at random, start and goal in opposite corners; a 0.1 m grid of the true
distance field says whether a way exists that keeps 2 m from everything; scenes without one are
listed and not run.  Runs one after another in this process (``run_campaign`` runs many at once);
prints one Markdown row per scene and a summary.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_sim.tools.runner import run_scenario  # noqa: E402
from uv_sim.tools.scene_gen import PASSING_M, generate  # noqa: E402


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
        scene = generate(seed)                    # uv_sim.tools.scene_gen: the one generator
        path = folder / f'{scene.name}.yaml'
        path.write_text(scene.text())
        if not scene.solvable:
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
