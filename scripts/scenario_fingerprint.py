"""Every metric of the README's 2-D scene table (or, with ``--3d``, of the 3-D scenes) at full
precision, one JSON line per run: the check that a change meant to be only faster changed nothing.

    python scripts/scenario_fingerprint.py > before.jsonl    # on the old tree
    python scripts/scenario_fingerprint.py > after.jsonl     # on the new one; then diff the two

``bench/fingerprint_2d.jsonl`` is the record of the current tree (re-recorded by issue 27, whose
one-process wiring moved every 2-D result by millimetres: the simulator sets the nodes' clocks
instead of their taking ``/clock``, so callbacks run in another order; every scene still reached
with ≥ 2.13 m clearance).  The 2-D runs in one process are repeatable to the last bit; the 3-D
ones are not (they move with the machine's timing), so for them compare what is reached, not the
digits.
"""

import json
import os
import sys
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from scenario_table import CONFIGS  # noqa: E402

from uv_sim.tools.runner import run_scenario  # noqa: E402

FIELDS = ('reached_goal', 'collision', 'min_clearance_m', 'time_to_goal_s', 'path_length_m', 'sim_time_s',
          'replans', 'end_reason')


def line(result, scene: str, config: str) -> str:
    """One run's metrics as a JSON line."""
    return json.dumps({'scene': scene, 'config': config} | {k: getattr(result, k) for k in FIELDS})


def main() -> None:
    if '--3d' in sys.argv[1:]:
        for f in sorted((ROOT / 'config' / 'scenes' / '3d').glob('*.yaml')):
            print(line(run_scenario(f, params_dir=ROOT / 'config' / '3d', timeout_s=300), f.stem, '3d'), flush=True)
        return
    for scene in ('fig3a', 'fig3b', 'fig3c', 'fig3d'):
        for name, over in CONFIGS.items():
            r = run_scenario(ROOT / 'config' / 'scenes' / f'{scene}.yaml', overrides=over, timeout_s=300)
            print(line(r, scene, name), flush=True)


if __name__ == '__main__':
    main()
