"""False moving tracks in the static scenes, closed loop in one process: every track the mapper's
tracker published as moving is false there (no obstacle of these scenes moves).

    python scripts/false_tracks.py                 # 2-D fig3a-fig3d and test scenes, 3-D scenes
    python scripts/false_tracks.py fig3c box_trap  # some of them (by file stem)
    python scripts/false_tracks.py --set mapper.track_moving_obstacles=false   # an override
    python scripts/false_tracks.py --long transit_1km field_56x140   # the long missions (config/scenes/long)

One line per scene: reached, time to goal [s], path length [m], replans, least clearance [m], wall
time [s], and the tracks the tracker published as moving (``Tracker.moving_started``).
"""

import argparse
import os
import sys
from pathlib import Path

import yaml

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import uv_planning.mapper as mapper_module  # noqa: E402
from uv_planning.tracker import Tracker  # noqa: E402
from uv_sim.tools.runner import run_scenario  # noqa: E402

TRACKERS: list[Tracker] = []


class CountedTracker(Tracker):
    """The tracker, remembered so that its statistics can be read after the run."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        TRACKERS.append(self)


LONG_TIMEOUT_S = 3000.0       # simulated-time limit of a long mission [s]


def scenes(long: bool = False) -> list[tuple[Path, Path | None]]:
    """(scene file, parameter folder) of every static scene (``long``: the long missions instead)."""
    if long:
        return [(f, ROOT / 'config' / '3d' if f.stem.endswith('_3d') else None)
                for f in sorted((ROOT / 'config' / 'scenes' / 'long').glob('*.yaml'))]
    out: list[tuple[Path, Path | None]] = [(ROOT / 'config' / 'scenes' / f'fig3{c}.yaml', None) for c in 'abcd']
    out += [(f, None) for f in sorted((ROOT / 'test' / 'scenes').glob('*.yaml'))]
    out += [(f, ROOT / 'config' / '3d') for f in sorted((ROOT / 'config' / 'scenes' / '3d').glob('*.yaml'))]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('names', nargs='*', help='scene file stems (default: all)')
    ap.add_argument('--long', action='store_true', help='the long missions of config/scenes/long instead')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.NAME=VALUE', help='a parameter override')
    args = ap.parse_args()
    overrides: dict[str, dict] = {}
    for item in args.set:
        key, _, value = item.partition('=')
        node, _, name = key.partition('.')
        overrides.setdefault(node, {})[name] = yaml.safe_load(value)
    mapper_module.Tracker = CountedTracker
    print('| scene | reached | time to goal [s] | path [m] | replans | min clearance [m] | wall [s] | moving tracks |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- |')
    for f, params in scenes(args.long):
        if args.names and f.stem not in args.names:
            continue
        TRACKERS.clear()
        r = run_scenario(f, params_dir=params, overrides=overrides, timeout_s=LONG_TIMEOUT_S if args.long else 300,
                         wall_timeout_s=4.0 * LONG_TIMEOUT_S if args.long else 900.0)
        started = sum(t.moving_started for t in TRACKERS) if TRACKERS else '—'
        t = f'{r.time_to_goal_s:.1f}' if r.time_to_goal_s is not None else '—'
        print(f'| {f.stem} | {"yes" if r.reached_goal else "no (" + r.end_reason + ")"} | {t} | {r.path_length_m:.0f} '
              f'| {r.replans} | {r.min_clearance_m:.2f} | {r.wall_time_s:.0f} | {started} |', flush=True)


if __name__ == '__main__':
    main()
