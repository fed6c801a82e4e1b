"""``run_scenario``: run a scene end to end and print its result.

All four nodes in one process under simulated time (``uv_sim.tools.runner``); exit codes: 0 reached
without collision, 1 not reached, 2 bad input.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

from uv_sim.tools.run_config import BadInput, check_run_inputs, parse_overrides
from uv_sim.tools.runner import WALL_TIMEOUT_S, run_scenario


def main(argv: list[str] | None = None) -> None:
    """``run_scenario --scene FILE [...]``: print the result JSON; exit 0/1/2."""
    ap = argparse.ArgumentParser(prog='run_scenario', description=__doc__.split('\n\n')[0])
    ap.add_argument('--scene', required=True, help='scene YAML file')
    ap.add_argument('--params-dir', help='folder with <node>.yaml parameter files '
                    '(default: the package config/)')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override one parameter (repeatable)')
    ap.add_argument('--timeout-s', type=float, default=240.0, help='simulated-time limit [s]')
    ap.add_argument('--wall-timeout-s', type=float, default=WALL_TIMEOUT_S,
                    help='wall-clock limit [s] (a long mission on a loaded machine needs more)')
    ap.add_argument('--bag', help='record every topic into this rosbag2 folder (MCAP)')
    ap.add_argument('--plot', help='write a picture of the run (needs --bag)')
    ap.add_argument('--json', action='store_true', help='print only the result JSON on stdout')
    ap.add_argument('--quiet', action='store_true', help='no progress lines on stderr')
    args = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        check_run_inputs(args.timeout_s, args.bag, args.plot)
        if not (math.isfinite(args.wall_timeout_s) and args.wall_timeout_s > 0.0):
            raise BadInput(f'--wall-timeout-s {args.wall_timeout_s}: want a positive number of seconds')
        result = run_scenario(args.scene, args.params_dir, parse_overrides(args.set),
                              args.timeout_s, quiet=args.quiet or args.json, bag_dir=args.bag,
                              wall_timeout_s=args.wall_timeout_s)
        if args.plot:
            from uv_sim.tools.plot_run import plot_bag
            plot_bag(args.bag, args.plot, args.scene)
            if not args.json:
                print(f'run_scenario: bag in {args.bag}, picture in {args.plot}', file=sys.stderr)
    except BadInput as exc:
        print(f'run_scenario: {exc}', file=sys.stderr)
        sys.exit(2)
    if not args.json:
        status = 'REACHED' if result.exit_code == 0 else 'NOT REACHED'
        print(f'{result.scene}: {status} ({result.end_reason}) in {result.sim_time_s:.1f} s sim, '
              f'{result.wall_time_s:.1f} s wall; min clearance {result.min_clearance_m:.2f} m',
              file=sys.stderr)
    print(result.to_json())
    sys.exit(result.exit_code)


if __name__ == '__main__':
    main()
