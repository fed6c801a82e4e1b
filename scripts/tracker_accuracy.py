"""The README's tracking table: the mapper's tracks against each moving scene's truth (2-D radar,
3-D sonar), open loop in one process (:func:`uv_sim.tools.track_truth.track_scene`).

    python scripts/tracker_accuracy.py                       # every scene of config/scenes/moving/
    python scripts/tracker_accuracy.py --duration-s 40 config/scenes/moving/head_on.yaml
    python scripts/tracker_accuracy.py --set near_side_correction=true   # a mapper parameter
"""

import argparse
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uv_sim.tools.track_truth import track_scene  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('scenes', nargs='*', help='scene files (default: config/scenes/moving/*.yaml)')
    ap.add_argument('--duration-s', type=float, default=60.0, help='sim time per scene [s]')
    ap.add_argument('--speed-mps', type=float, default=0.5, help="the vehicle's speed along its line [m/s]")
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE', help='a mapper parameter')
    args = ap.parse_args()
    overrides = {}
    for item in args.set:
        name, _, value = item.partition('=')
        overrides[name] = yaml.safe_load(value)
    scenes = args.scenes or sorted(str(p) for p in (ROOT / 'config' / 'scenes' / 'moving').glob('*.yaml'))
    print('| scene | position RMS [m] | velocity RMS [m/s] | velocity p95 [m/s] | id switches | '
          'first track [s] | false tracks | samples |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- |')
    for f in scenes:
        a = track_scene(f, duration_s=args.duration_s, speed_mps=args.speed_mps, overrides=overrides)
        print(f'| {a.scene} | {a.position_rms_m:.2f} | {a.velocity_rms_mps:.2f} | {a.velocity_p95_mps:.2f} | '
              f'{a.id_switches} | {a.first_track_s:.1f} | {a.false_tracks} | {a.samples} |', flush=True)


if __name__ == '__main__':
    main()
