"""``make demo-3d``: the paper's □ trap in three dimensions (``config/scenes/3d/box_trap.yaml``) end to
end, each node its own process with the 3-D parameter files (``config/3d``), the simulator owning
/clock at real time and ``bag_record`` recording every topic; then a picture of the run with its side
view, and the replay: the bag's inputs straight into a fresh plain 3-D mapper and navigator (the
clouds the live mapper integrated, by ``/mapper/integrated``), which must rebuild every /voxel_map.

Why real time: the simulator's clock runs on whether or not the other processes keep up.  At 3x real
time on a 2-core machine the 3-D planner's 10 Hz control loop fell behind (about 200 gaps of
0.3-1.2 s of sim time in /local_plan per run, the regulator's "stale plan" stops) and the run ended
stuck or unreachable; at 1x there were none.

Prints the metrics JSON, the replay's summary and where the bag, the picture and the node logs are.
"""

import os
import shutil
import sys
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
# The node processes import this tree's sources, as this script does.
os.environ['PYTHONPATH'] = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get('PYTHONPATH')])])

from uv_sim.tools.plot_run import plot_bag  # noqa: E402
from uv_sim.tools.replay import replay_planning  # noqa: E402
from uv_sim.tools.runner import run_as_processes  # noqa: E402

SCENE = ROOT / 'config' / 'scenes' / '3d' / 'box_trap.yaml'
REAL_TIME_FACTOR = 1.0      # see the module docstring


def main() -> int:
    out = ROOT / 'out' / 'demo_3d'
    bag, picture = out / 'box_trap_bag', out / 'box_trap.png'
    if bag.exists():
        shutil.rmtree(bag)
    out.mkdir(parents=True, exist_ok=True)
    print('demo-3d: box_trap (walls round the start, tops 6 m deep) as four processes, sim at '
          f'{REAL_TIME_FACTOR:g}x real time',
          file=sys.stderr)
    r = run_as_processes(SCENE, real_time_factor=REAL_TIME_FACTOR, params_dir=ROOT / 'config' / '3d', quiet=False,
                         log_dir=out, bag_dir=bag)
    print(r.to_json())
    plot_bag(bag, picture, SCENE)
    print('demo-3d: replaying the integrated /sonar/points, /odom, /goal_pose, /altitude, /tf_static into a '
          'fresh 3-D mapper and navigator', file=sys.stderr)
    replay = replay_planning(bag, scene_file=SCENE, params_dir=ROOT / 'config' / '3d')
    print(f'demo-3d: {"REACHED" if r.exit_code == 0 else "NOT REACHED"} ({r.end_reason}); min 3-D clearance '
          f'{r.min_clearance_m:.2f} m, depths {r.min_depth_m:.2f}–{r.max_depth_m:.2f} m\n'
          f'  replay:  {replay.summary()}\n'
          f'  bag:     {bag}\n  picture: {picture}\n  logs:    {out}/*.log', file=sys.stderr)
    return r.exit_code


if __name__ == '__main__':
    sys.exit(main())
