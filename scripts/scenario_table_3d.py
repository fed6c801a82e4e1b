"""The README's 3-D scene table: every scene of ``config/scenes/3d`` run in one process with the 3-D
parameter files (``config/3d``): reached, time, path length, 3-D clearance, altitude, depths, replans.
``enclosed_goal`` is meant not to be reached (its goal is walled in at every depth).
"""

import os
import sys
import time
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_sim.tools.runner import run_scenario  # noqa: E402


def fmt(v: float | None, digits: int = 2) -> str:
    """A number, or a dash for None."""
    return '—' if v is None else f'{v:.{digits}f}'


def main() -> None:
    scenes = sorted((ROOT / 'config' / 'scenes' / '3d').glob('*.yaml'))
    if len(sys.argv) > 1:
        scenes = [s for s in scenes if s.stem in sys.argv[1:]]
    print('| scene | reached | time to goal [s] | path length [m] | min clearance [m] | min altitude [m] '
          '| min / max depth [m] | replans | sim / wall |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for scene in scenes:
        t0 = time.monotonic()
        r = run_scenario(scene, params_dir=ROOT / 'config' / '3d', timeout_s=300)
        wall = time.monotonic() - t0
        reached = 'yes' if r.reached_goal else f'no ({r.end_reason})'
        print(f'| {scene.stem} | {reached} | {fmt(r.time_to_goal_s, 1)} | {r.path_length_m:.1f} '
              f'| {r.min_clearance_m:.2f} | {fmt(r.min_altitude_m)} | {fmt(r.min_depth_m)} / {fmt(r.max_depth_m)} '
              f'| {r.replans} | {r.sim_time_s / max(wall, 1e-9):.1f}× |', flush=True)


if __name__ == '__main__':
    main()
