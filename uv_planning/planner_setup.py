"""The planner assembled from its parameter values (no rclpy): the configurations, and the
navigator's parts chosen once from the ``mode`` parameter.

The planner node declares the parameters (``planner_node.PARAMS``, made from the config classes)
and calls :func:`build_navigator` with their values; a replay or a test can build the same
navigator from the same values without ROS.
"""

from __future__ import annotations

from typing import Any

from uv_common.config import from_values
from uv_planning import astar as A
from uv_planning import astar3d as A3
from uv_planning.dwa import DwaConfig
from uv_planning.grid_parts import FlatClearance, GridPlanner
from uv_planning.navigator import Navigator, NavigatorConfig
from uv_planning.voxel import VoxelSpec
from uv_planning.voxel_parts import DepthClearance, Nav3DConfig, VoxelPlanner

WEIGHTS = tuple(DwaConfig().weights)          # the critics, each weighted by a weight_<name> parameter


def navigator_config(p: dict[str, Any]) -> NavigatorConfig:
    """The navigator's configuration from parameter values."""
    dwa = from_values(DwaConfig, p, control_period_s=1.0 / p['control_rate_hz'],
                      weights={k: p[f'weight_{k}'] for k in WEIGHTS})
    return from_values(NavigatorConfig, p, dwa=dwa)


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
    return from_values(Nav3DConfig, p, spec=spec, astar=from_values(A3.AStar3DConfig, p))


def part_configs(p: dict[str, Any]) -> tuple[Any, Any]:
    """(global planner's, clearance part's) own configurations for the ``mode`` parameter."""
    if p['mode'] == '3d':
        cfg3d = nav3d_config(p)
        return cfg3d, cfg3d
    return astar_config(p), None


def build_navigator(p: dict[str, Any]) -> Navigator:
    """The navigator for the ``mode`` parameter: its parts chosen here, once (2-D: A* on the
    ``/costmap`` grid and its distance field; 3-D: A* on the voxels of ``/voxel_map`` and the
    depth-aware field).
    """
    planner_cfg, clearance_cfg = part_configs(p)
    if p['mode'] == '3d':
        return Navigator(navigator_config(p), VoxelPlanner(planner_cfg), DepthClearance(clearance_cfg))
    return Navigator(navigator_config(p), GridPlanner(planner_cfg), FlatClearance())


def check_parameters(p: dict[str, Any]) -> None:
    """Build every configuration once, so that a refused value is refused with its reason.

    Raises:
        ValueError: a value a configuration refuses.
    """
    navigator_config(p)
    part_configs(p)
