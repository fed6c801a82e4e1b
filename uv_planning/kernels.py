"""Compile (or load from numba's cache) the planning package's kernels on tiny inputs.

The mapper and planner call :func:`warm_kernels` when they start, so that a cold cache costs
seconds at start-up rather than a stall at the first scan or plan while the vehicle moves;
``uv_sim.tools.warmup`` calls it before simulated time starts.
"""

from __future__ import annotations

import math

import numpy as np


def warm_kernels(three_d: bool = False) -> None:
    """Run every 2-D planning kernel once (A*, mapper, distance field, DWA); the 3-D ones too with
    ``three_d``.
    """
    from uv_planning.astar import AStarConfig, astar, step_multipliers
    from uv_planning.dwa import DistanceField, PathReference, rollout
    from uv_planning.grid import GridSpec, ObstacleDistance
    from uv_planning.mapping import MapperConfig, OccupancyMapper
    from uv_planning.tracker import cluster_points
    grid = np.ones((4, 4))
    for heuristic in ('octile', 'paper'):
        astar(grid, (0, 0), (3, 3), heuristic=heuristic)
    for dtype in (np.float64, np.float32):                # float32: the sparse coarse search's
        step_multipliers(np.zeros((2, 2), np.int8), AStarConfig(), dtype=dtype)
    spec = GridSpec(0.0, 0.0, 0.5, 8, 8)
    mapper = OccupancyMapper(spec, MapperConfig())
    mapper.integrate_scan(2.0, 2.0, 0.0, np.array([0.0, math.pi / 2]), np.array([1.0, math.inf]), 2.0)
    mapper.costmap()
    occupied = np.zeros((8, 8), bool)
    occupied[3, 3] = True
    ObstacleDistance(spec).distances(occupied)
    capped = ObstacleDistance(spec, 1.0)                  # the capped field's kernels (planner, mapper)
    capped.distances(occupied)
    occupied[3, 4] = True
    capped.update_box(occupied, 3, 4, 4, 5)
    capped.shift(1, 1)
    codes = np.zeros((8, 8), np.int8)
    codes[2, 2] = 100
    capped.take_codes(codes, 100)
    from uv_planning.grid_parts import changed_box
    changed_box(codes, np.zeros((8, 8), np.int8))
    rollout(0.0, 0.0, 0.0, np.ones(2), np.array([0.0, 0.5]), 0.2, 0.1)
    PathReference(np.array([[0.0, 0.0], [1.0, 0.0]])).nearest(np.zeros(2), np.ones(2))
    DistanceField(GridSpec(0.0, 0.0, 0.5, 4, 4), np.ones((4, 4))).sample(np.ones((2, 2)), np.ones((2, 2)))
    cluster_points(np.zeros((2, 3)), 0.5, np.ones(2), 0.1)
    warm_coarse_route()
    from uv_planning.moving import _predicted_clearance  # the moving obstacles' critic (no wrapper)
    _predicted_clearance(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), False, np.zeros(1),
                         np.zeros((1, 3)), np.zeros((1, 3)), np.ones(1))
    if three_d:
        from uv_planning.voxel_parts import warm_kernels3d
        warm_kernels3d()


def warm_coarse_route() -> None:
    """The rolling window's coarse layer and route (blocks, margin stamps, the sparse search, the
    shortcut) on a 6 × 6 m layer with a wall, so a goal beyond the window does not stall the first plan.
    """
    from uv_planning.astar import AStarConfig
    from uv_planning.coarse import CoarseLayer, coarse_route
    from uv_planning.grid import GridSpec
    layer = CoarseLayer(1.0, 0.0, 0.0)
    spec = GridSpec(0.0, 0.0, 0.5, 12, 12)
    codes = np.zeros((12, 12), np.int8)
    codes[6, 2:8] = 100                                   # a wall: the margin's stamps run
    layer.write(codes, spec)
    coarse_route(layer, (0.5, 0.5), (5.5, 5.5), 1.0, AStarConfig(), (0.0, 0.0, 6.0, 6.0))
