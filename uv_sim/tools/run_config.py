"""What a run is made of: the scene, the parameter files and the user's overrides.

``--set NODE.PARAM=VALUE`` strings, the package's ``config/`` folder, and the parameters a scene
implies for each node (bounds, depth, clock).  No rclpy here.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from uv_sim.scene import Scene, SceneError, load_scene

NODE_NAMES = ('vehicle_sim', 'mapper', 'planner', 'regulator')


class BadInput(Exception):
    """A scene, parameter file or override that cannot be used (exit code 2)."""


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``node.param=value`` strings (value in YAML) into {node: {param: value}}."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, raw = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or node not in NODE_NAMES or not param:
            raise BadInput(f'--set {item!r}: expected NODE.PARAM=VALUE with NODE one of '
                           f'{", ".join(NODE_NAMES)}')
        if (node, param) == ('vehicle_sim', 'scene_file'):
            raise BadInput(f'--set {item!r}: the scene is chosen with --scene (the run is judged on it)')
        try:
            out.setdefault(node, {})[param] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise BadInput(f'--set {item!r}: the value is not YAML') from None
    return out


def check_overrides(overrides: dict[str, dict[str, Any]], tables: dict[str, Sequence[Any]]) -> None:
    """Refuse overrides of parameters a node does not declare, and values its parameter row
    refuses (type, range, choices, empty); ``tables``: node → its ``uv_common.ros.Param`` rows.
    An integer for a float parameter is taken as that float, as the nodes do.
    """
    for node, values in overrides.items():
        rows = {p.name: p for p in tables[node]}
        for name, value in values.items():
            if name == 'use_sim_time':
                continue
            row = rows.get(name)
            if row is None:
                raise BadInput(f'--set {node}.{name}: {node} has no parameter {name!r}')
            if isinstance(row.default, float) and isinstance(value, int) and not isinstance(value, bool):
                values[name] = value = float(value)
            if isinstance(row.default, list) and isinstance(value, list):
                values[name] = value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                                        for v in value]
            reason = row.problem(value)
            if reason is not None:
                raise BadInput(f'--set {node}.{name}={_shown(value)}: {reason}')


def _shown(value: Any) -> str:
    return '' if value is None else str(value)


def default_params_dir() -> Path:
    """``config/`` of the source tree, else ``share/uv_navigation/config`` of the install."""
    here = Path(__file__).resolve().parent.parent / 'config'
    if (here / 'planner.yaml').is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('uv_navigation')) / 'config'
    except Exception:  # noqa: BLE001 - no ament index (AMENT_PREFIX_PATH unset): the install prefix
        installed = Path(sys.prefix) / 'share' / 'uv_navigation' / 'config'
        return installed if (installed / 'planner.yaml').is_file() else here


def check_params_dir(params_dir: str | Path | None, tables: dict[str, Sequence[Any]] | None = None) -> Path:
    """The folder of ``<node>.yaml`` files to use, each one that exists parsed and shaped as a
    ROS 2 parameter file (``<node>: {ros__parameters: {...}}``) and, given the nodes' parameter
    ``tables``, every value declared and acceptable to its row; :class:`BadInput` otherwise.
    """
    folder = Path(params_dir) if params_dir else default_params_dir()
    if not folder.is_dir():
        raise BadInput(f'--params-dir {folder}: no such folder')
    for name in NODE_NAMES:
        f = folder / f'{name}.yaml'
        if not f.is_file():
            continue
        try:
            data = yaml.safe_load(f.read_text(encoding='utf-8'))
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise BadInput(f'{f}: not a YAML file ({str(exc).splitlines()[0]})') from None
        params = data.get(name, {}).get('ros__parameters') if isinstance(data, dict) and \
            isinstance(data.get(name), dict) else None
        if not isinstance(params, dict):
            raise BadInput(f'{f}: expected "{name}: {{ros__parameters: {{...}}}}"')
        if tables is not None:
            try:
                check_overrides({name: dict(params)}, tables)
            except BadInput as exc:
                raise BadInput(f'{f}: {str(exc).removeprefix("--set ")}') from None
    return folder


def check_run_inputs(timeout_s: float, bag_dir: str | Path | None, plot_file: str | Path | None) -> None:
    """Refuse, before a run starts, a time limit that is not a positive number and output paths
    that cannot be written (so a run's result is never lost to a bad path afterwards).
    """
    if not (math.isfinite(timeout_s) and timeout_s > 0.0):
        raise BadInput(f'--timeout-s {timeout_s}: want a positive number of seconds')
    if plot_file is not None and bag_dir is None:
        raise BadInput('--plot needs --bag')
    if bag_dir is not None:
        bag = Path(bag_dir)
        if bag.exists():
            raise BadInput(f'--bag {bag}: already exists (rosbag2 writes a new folder)')
        _check_writable_parent(bag, '--bag')
    if plot_file is not None:
        check_output_file(Path(plot_file), '--plot')


def check_output_file(path: str | Path, option: str) -> None:
    """Refuse, before any work, an output file that is a directory or whose folder is missing or
    cannot be written (:class:`BadInput` naming ``option``, the path and the reason).
    """
    path = Path(path)
    if path.is_dir():
        raise BadInput(f'{option} {path}: is a directory; give a file name (e.g. {path / "run.png"})')
    _check_writable_parent(path, option)


def _check_writable_parent(path: Path, option: str) -> None:
    """Create and remove a probe next to ``path``: what really decides whether it can be written."""
    parent = path.resolve().parent
    if not parent.is_dir():
        raise BadInput(f'{option} {path}: folder {parent} does not exist')
    probe = parent / f'.run_scenario_probe_{os.getpid()}'
    try:
        probe.mkdir()
        probe.rmdir()
    except OSError as exc:
        raise BadInput(f'{option} {path}: cannot write in {parent} ({exc.strerror})') from None


def load_scene_input(scene_file: str | Path) -> Scene:
    """The scene of a run, or :class:`BadInput` naming what is wrong."""
    try:
        return load_scene(scene_file)
    except SceneError as exc:
        raise BadInput(str(exc)) from exc


def scenario_parameters(scene: Any, scene_file: str | Path, real_time_factor: float,
                        overrides: dict[str, dict[str, Any]] | None) -> dict[str, dict[str, Any]]:
    """Per-node parameters a scene implies (bounds, depth, clock), then the user's overrides."""
    b = scene.bounds
    params: dict[str, dict[str, Any]] = {
        'vehicle_sim': {'scene_file': str(scene_file), 'publish_clock': True,
                        'real_time_factor': float(real_time_factor)},
        'mapper': {'x_min': b.x_min, 'y_min': b.y_min, 'x_max': b.x_max, 'y_max': b.y_max,
                   'use_sim_time': True},
        'planner': {'depth_m': scene.start.depth, 'use_sim_time': True,   # bounds: goals off a rolling window
                    'x_min': b.x_min, 'y_min': b.y_min, 'x_max': b.x_max, 'y_max': b.y_max},
        'regulator': {'depth_m': scene.start.depth, 'use_sim_time': True},
    }
    if getattr(scene, 'waypoints_given', False):      # the mission: the planner's start-up parameter
        from uv_planning.mission import format_waypoints
        params['planner']['waypoints'] = format_waypoints(scene.mission)
    if getattr(scene, 'is_3d', False):
        grid3d = {'x_min': b.x_min, 'y_min': b.y_min, 'x_max': b.x_max, 'y_max': b.y_max,
                  'depth_max_m': voxel_depth_max_m(scene)}
        params['mapper']['depth_max_m'] = grid3d['depth_max_m']
        params['planner'].update(grid3d)
    for node, values in (overrides or {}).items():
        params.setdefault(node, {}).update(values)
    return params


def voxel_depth_max_m(scene: Scene) -> float:
    """Depth [m] the 3-D grid must reach: the deepest seabed within the bounds plus 1 m (so the seabed
    is in the map), and at least 5 m below the start, the goal and the waypoints.
    """
    b = scene.bounds
    depths = [w.depth_m for w in getattr(scene, 'mission', []) if w.depth_m is not None]
    deepest = max(scene.start.depth, scene.goal.depth, *depths) + 5.0
    if scene.seabed is not None:
        import numpy as np
        x, y = np.meshgrid(np.linspace(b.x_min, b.x_max, 64), np.linspace(b.y_min, b.y_max, 64))
        deepest = max(deepest, float(np.max(scene.seabed.depth_at(x, y))) + 1.0)
    return float(math.ceil(deepest))
