"""The README's moving-obstacle table: every scene of ``config/scenes/moving/`` (2-D and 3-D), in
one process (``run_scenario``, sim time as fast as it goes) and as four processes at real time
(``run_as_processes``, rate 1.0): reached, collision, the least clearance overall, to the static and
to the moving obstacles [m], time to the goal [s], and whether it meets the done criterion (reached,
no collision, ``min_clearance_m`` ≥ the passing distance − 0.1 m).

    python scripts/scenario_table_moving.py                  # both shapes, every scene
    python scripts/scenario_table_moving.py --shapes 1       # one process only
    python scripts/scenario_table_moving.py --scenes head_on crossing_port
    python scripts/scenario_table_moving.py --truth-tracks   # /obstacles from the scene's truth (no tracker)
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_planning.dwa import DwaConfig  # noqa: E402
from uv_sim.scene import load_scene  # noqa: E402
from uv_sim.tools.runner import run_as_processes, run_scenario  # noqa: E402

SCENES = ROOT / 'config' / 'scenes' / 'moving'
TOLERANCE_M = 0.1


def fmt(v: float | None) -> str:
    return '—' if v is None else f'{v:.2f}'


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenes', nargs='*', help='scene names (default: all in config/scenes/moving)')
    ap.add_argument('--shapes', nargs='*', default=['1', '4'], choices=['1', '4'],
                    help='1: one process; 4: four processes at real time')
    ap.add_argument('--truth-tracks', action='store_true', help='/obstacles from the scene truth, not the tracker')
    ap.add_argument('--timeout-s', type=float, default=200.0)
    a = ap.parse_args()
    names = a.scenes or sorted(p.stem for p in SCENES.glob('*.yaml'))
    passing = DwaConfig().passing_distance_m
    print(f'| scene | shape | reached | collision | min clearance [m] | static [m] | moving [m] | time [s] '
          f'| ≥ {passing - TOLERANCE_M:g} m |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    failures = 0
    for name in names:
        scene = SCENES / f'{name}.yaml'
        params = ROOT / 'config' / ('3d' if load_scene(scene).is_3d else '')    # 3-D scenes: config/3d
        for shape in a.shapes:
            if shape == '1':
                r = run_scenario(scene, params_dir=params, timeout_s=a.timeout_s, truth_tracks=a.truth_tracks)
            else:
                r = run_as_processes(scene, real_time_factor=1.0, params_dir=params, timeout_s=a.timeout_s,
                                     wall_timeout_s=a.timeout_s + 120.0, truth_tracks=a.truth_tracks)
            ok = r.reached_goal and not r.collision and r.min_clearance_m >= passing - TOLERANCE_M
            failures += not ok
            reached = 'yes' if r.reached_goal else f'no ({r.end_reason})'
            t = fmt(r.time_to_goal_s) if r.reached_goal else '—'
            print(f'| {name} | {"1 process" if shape == "1" else "4 processes, real time"} | {reached} '
                  f'| {"yes" if r.collision else "no"} | {r.min_clearance_m:.2f} | {fmt(r.min_clearance_static_m)} '
                  f'| {fmt(r.min_clearance_moving_m)} | {t} | {"yes" if ok else "**no**"} |', flush=True)
    print(f'\n{failures} of {len(names) * len(a.shapes)} runs miss the criterion'
          f'{" (truth tracks)" if a.truth_tracks else ""}')


if __name__ == '__main__':
    main()
