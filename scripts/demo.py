"""The README's main job: the paper's hardest scene (fig3d) end to end, each node its own process.

The same commands as ``ros2 run uv_navigation <node> --ros-args --params-file config/<node>.yaml``,
with the simulator owning /clock at three times real time (so that on two cores every node keeps
up with its inputs) and ``bag_record`` recording every topic.  Then the bag's /scan (those the live
mapper integrated, by ``/mapper/integrated``), /odom and /goal_pose drive a fresh plain mapper and
navigator straight from the bag, which must rebuild every recorded /costmap and /plan.  Prints the
metrics JSON, the replay's report and where the bag, the picture and the node logs are.
"""

import os
import shutil
import sys
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_sim.tools.plot_run import plot_bag  # noqa: E402
from uv_sim.tools.replay import replay_planning  # noqa: E402
from uv_sim.tools.runner import run_as_processes  # noqa: E402


def main() -> int:
    out = ROOT / 'out' / 'demo'
    bag, picture = out / 'fig3d_bag', out / 'fig3d.png'
    if bag.exists():
        shutil.rmtree(bag)
    print('demo: fig3d (the U-shaped trap the paper failed) as four processes, sim at 3x real time',
          file=sys.stderr)
    r = run_as_processes(ROOT / 'config' / 'scenes' / 'fig3d.yaml', real_time_factor=3.0,
                         params_dir=ROOT / 'config', quiet=False, log_dir=out, bag_dir=bag)
    print(r.to_json())
    plot_bag(bag, picture, ROOT / 'config' / 'scenes' / 'fig3d.yaml')
    print('demo: replaying the integrated /scan, /odom, /goal_pose into a fresh mapper and navigator',
          file=sys.stderr)
    replay = replay_planning(bag)
    print(f'demo: {"REACHED" if r.exit_code == 0 else "NOT REACHED"} ({r.end_reason}); '
          f'min clearance {r.min_clearance_m:.2f} m\n  replay:  {replay.summary()}\n'
          f'  bag:     {bag}\n  picture: {picture}\n  logs:    {out}/*.log', file=sys.stderr)
    return r.exit_code


if __name__ == '__main__':
    sys.exit(main())
