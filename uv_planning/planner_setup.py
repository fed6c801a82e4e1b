"""The planner assembled from its parameter values (no rclpy): the parameter rows (:data:`PARAMS`,
made from the config classes, their one home), the configurations, and the navigator's parts
chosen once from the ``mode`` parameter.

The planner node declares :data:`PARAMS` and calls :func:`build_navigator` with their values; a
replay or a test builds the same navigator from the same values without ROS.
"""

from __future__ import annotations

import math
from typing import Any

from uv_common.config import Param, from_values, param_rows, settings
from uv_planning import astar as A
from uv_planning import astar3d as A3
from uv_planning.actions import ActionConfig
from uv_planning.dwa import DwaConfig
from uv_planning.grid_parts import FlatClearance, GridPlanner
from uv_planning.moving import MovingConfig
from uv_planning.navigator import Navigator, NavigatorConfig
from uv_planning.voxel import VoxelGridConfig, VoxelSpec
from uv_planning.voxel_parts import DepthClearance, Nav3DConfig, VoxelPlanner

WEIGHTS = tuple(DwaConfig().weights)          # the critics, each weighted by a weight_<name> parameter


def navigator_config(p: dict[str, Any]) -> NavigatorConfig:
    """The navigator's configuration from parameter values."""
    dwa = from_values(DwaConfig, p, control_period_s=1.0 / p['control_rate_hz'],
                      weights={k: p[f'weight_{k}'] for k in WEIGHTS})
    return from_values(NavigatorConfig, p, dwa=dwa, moving=from_values(MovingConfig, p))


def astar_config(p: dict[str, Any]) -> A.AStarConfig:
    """The 2-D A* configuration from parameter values.

    Raises:
        ValueError: an unknown heuristic.
    """
    return from_values(A.AStarConfig, p)


def nav3d_config(p: dict[str, Any]) -> Nav3DConfig:
    """The 3-D parts' configuration from parameter values (the A* ones shared with 2-D).

    Raises:
        ValueError: an unknown heuristic.
    """
    spec = VoxelSpec.from_bounds(p['x_min'], p['y_min'], p['x_max'], p['y_max'], p['depth_max_m'],
                                 p['resolution_m'])
    return from_values(Nav3DConfig, p, spec=spec, astar=from_values(A3.AStar3DConfig, p),
                       window=from_values(VoxelGridConfig, p).window())


def part_configs(p: dict[str, Any]) -> tuple[Any, Any]:
    """(global planner's, clearance part's) own configurations for the ``mode`` parameter."""
    if p['mode'] == '3d':
        cfg3d = nav3d_config(p)
        return cfg3d, cfg3d
    return astar_config(p), None


def build_navigator(p: dict[str, Any]) -> Navigator:
    """The navigator for the ``mode`` parameter: its parts chosen here, once (2-D: A* on the
    ``/costmap`` grid (a window moving with the vehicle on long missions: goals within the scene's
    bounds off it reached by the coarse route) and its distance field; 3-D: A* on the voxels of ``/voxel_map`` and the
    depth-aware field, tracks predicted in 3-D).
    """
    planner_cfg, clearance_cfg = part_configs(p)
    if p['mode'] == '3d':
        return Navigator(navigator_config(p), VoxelPlanner(planner_cfg), DepthClearance(clearance_cfg),
                         vertical=True)
    return Navigator(navigator_config(p), GridPlanner(planner_cfg, rolling_world(p), p['coarse_resolution_m']),
                     FlatClearance())


def rolling_world(p: dict[str, Any]) -> tuple[float, float, float, float] | None:
    """The scene's bounds (x_min, y_min, x_max, y_max) [m] when they are larger than ``window_size_m``
    (the mapper's costmap is then a window round the vehicle, and goals off it within them are
    taken); None when the costmap covers them (goals off it are refused, as always).
    """
    b = (p['x_min'], p['y_min'], p['x_max'], p['y_max'])
    side = p['window_size_m']
    return b if side > 0.0 and (b[2] - b[0] > side or b[3] - b[1] > side) else None


def check_parameters(p: dict[str, Any]) -> None:
    """Build every configuration once, so that a refused value is refused with its reason.

    Raises:
        ValueError: a value a configuration refuses.
    """
    navigator_config(p)
    part_configs(p)


# The node's own parameters; the rest are the config classes' (their one home: default, unit, range).
NODE_PARAMS = [
    Param('goal_x', math.nan, 'goal at start-up, east [m] in map (NaN = wait for /goal_pose)',
             read_only=True),
    Param('goal_y', math.nan, 'goal at start-up, north [m] in map (NaN = wait for /goal_pose)',
             read_only=True),
    Param('waypoints', '', 'mission at start-up, visited in order before goal_x, goal_y: "x y [depth '
             '[tolerance_m]]; ..." [m] in map, nan = a default (empty = none)', read_only=True, allow_empty=True),
    Param('depth_m', 2.0, 'depth of the published paths [m], positive down', 0.0, 11000.0),
    Param('pose_wait_s', 1.0, 'a costmap stamped at most this far ahead of the odometry waits '
             'for it [s]', 0.0, 10.0),
    Param('control_rate_hz', 10.0, '/local_plan rate [Hz]', 0.1, 100.0),
    Param('mode', '2d', '2d: A* on /costmap; 3d: A* on the voxels of /voxel_map, /plan with z = -depth',
             choices=('2d', '3d'), read_only=True),
]
PARAMS = [
    *param_rows(A.AStarConfig),
    *param_rows(NavigatorConfig),
    *param_rows(DwaConfig),
    *param_rows(MovingConfig),
    *param_rows(ActionConfig),
    *[Param(f'weight_{k}', w, 'DWA critic weight (0 = off)', 0.0, 100.0) for k, w in DwaConfig().weights.items()],
    *param_rows(A3.AStar3DConfig, skip=[n for n, _, _ in settings(A.AStarConfig)]),
    *param_rows(Nav3DConfig),
    *param_rows(VoxelGridConfig, resolution_m=0.25),    # 3-D: the mapper's voxel grid, one home
    *NODE_PARAMS,
]
