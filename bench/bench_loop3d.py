"""Bench row: the 3-D closed loop in one process (all four nodes under sim time, ``config/3d``) on
shipped 3-D scenes; prints sim time / wall time (target ≥ 4× real time).

    python bench/bench_loop3d.py [scene ...]
"""

import os
import sys
import time
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_sim.tools.runner import run_scenario  # noqa: E402


def main() -> None:
    scenes = sys.argv[1:] or ['wall_over', 'box_trap']
    print('| scene | reached | sim [s] | wall [s] | sim / wall | target |')
    print('| --- | --- | --- | --- | --- | --- |')
    for name in scenes:
        t0 = time.monotonic()
        r = run_scenario(ROOT / 'config' / 'scenes' / '3d' / f'{name}.yaml', params_dir=ROOT / 'config' / '3d',
                         timeout_s=300)
        wall = time.monotonic() - t0
        ratio = r.sim_time_s / wall
        print(f'| {name} | {r.reached_goal} | {r.sim_time_s:.1f} | {wall:.1f} | {ratio:.1f}× '
              f'| {"ok" if ratio >= 4.0 else "below"} ≥ 4× |', flush=True)


if __name__ == '__main__':
    main()
