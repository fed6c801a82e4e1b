"""The README's scene table: each paper scene with this package's defaults and with the paper's
own configuration (``paper`` heuristic, visited-cell marks on, no soft cost).
"""

import os
import sys
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_sim.tools.runner import run_scenario  # noqa: E402

CONFIGS = {
    'defaults': {},
    'paper': {'planner': {'heuristic': 'paper', 'soft_cost_weight': 0.0},
              'mapper': {'visit_mark_threshold': 3, 'soft_cost_distance_m': 0.0}},
}


def main() -> None:
    print('| scene | configuration | reached | time to goal [s] | path length [m] | min clearance [m] '
          '| replans | planning median / max [ms] |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- |')
    for scene in ('fig3a', 'fig3b', 'fig3c', 'fig3d'):
        for name, over in CONFIGS.items():
            r = run_scenario(ROOT / 'config' / 'scenes' / f'{scene}.yaml', overrides=over, timeout_s=300)
            t = f'{r.time_to_goal_s:.1f}' if r.time_to_goal_s is not None else '—'
            print(f'| {scene} | {name} | {"yes" if r.reached_goal else "no (" + r.end_reason + ")"} | {t} '
                  f'| {r.path_length_m:.1f} | {r.min_clearance_m:.2f} | {r.replans} '
                  f'| {r.planning_ms["median"]:.1f} / {r.planning_ms["max"]:.1f} |', flush=True)


if __name__ == '__main__':
    main()
