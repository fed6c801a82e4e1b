"""Run metrics from a trajectory (no rclpy): the numbers of ``run_scenario``'s result JSON."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uv_sim.scene import Geometry, Scene, distance
from uv_sim.solids import seabed_distance
from uv_sim.spatial import LocalGeometry, LocalSolids


@dataclass
class TrajectoryMetrics:
    """Least clearance [m] and where [index], length [m], first time at the goal [s] or None; the
    least clearance to the static obstacles and to the moving ones [m] (None when the scene has
    none of that kind, or unknown).
    """

    min_clearance_m: float
    min_clearance_index: int
    path_length_m: float
    time_to_goal_s: float | None
    min_clearance_static_m: float | None = None
    min_clearance_moving_m: float | None = None


def trajectory_metrics(traj: np.ndarray, geometry: Geometry | None, goal_xy: np.ndarray,
                       goal_tolerance_m: float, settle_speed_mps: float,
                       clearance: np.ndarray | None = None) -> TrajectoryMetrics:
    """Metrics of a trajectory (N, 4) = t [s], x [m], y [m], speed [m/s] against true geometry (or
    the clearances [m] of its points, ``clearance`` (N,), already found).
    """
    if len(traj) == 0:
        return TrajectoryMetrics(float('inf'), -1, 0.0, None)
    xy = traj[:, 1:3]
    d = distance(geometry, xy) if clearance is None else clearance
    i = int(np.argmin(d))
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    at_goal = (np.hypot(*(xy - goal_xy).T) <= goal_tolerance_m) & (traj[:, 3] < settle_speed_mps)
    t_goal = float(traj[np.argmax(at_goal), 0]) if at_goal.any() else None
    return TrajectoryMetrics(float(d[i]), i, length, t_goal)


@dataclass
class TrajectoryMetrics3D(TrajectoryMetrics):
    """:class:`TrajectoryMetrics` in 3-D, plus closest approach to the seabed [m] (None without
    one) and the least and greatest depths [m] visited.
    """

    min_altitude_m: float | None = None
    min_depth_m: float | None = None
    max_depth_m: float | None = None


def trajectory_metrics_3d(traj: np.ndarray, scene: Scene, goal_xyz: np.ndarray, goal_tolerance_m: float,
                          settle_speed_mps: float, clearance: np.ndarray | None = None) -> TrajectoryMetrics3D:
    """Metrics of a trajectory (N, 5) = t [s], x, y, z [m] (ENU, z = −depth), speed [m/s].

    ``min_clearance_m`` is the true 3-D distance from the vehicle's centre to the nearest solid or
    the seabed (interfaces.md); ``min_altitude_m`` the least distance to the seabed alone; the goal
    counts as reached within ``goal_tolerance_m`` in 3-D below ``settle_speed_mps``.  ``clearance``
    (N,) [m]: the points' clearances, when already found.
    """
    if len(traj) == 0:
        return TrajectoryMetrics3D(float('inf'), -1, 0.0, None)
    xyz = traj[:, 1:4]
    d = scene.distance_3d(xyz) if clearance is None else clearance
    i = int(np.argmin(d))
    length = float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum()) if len(xyz) > 1 else 0.0
    at_goal = (np.linalg.norm(xyz - np.asarray(goal_xyz, float), axis=1) <= goal_tolerance_m) & \
        (traj[:, 4] < settle_speed_mps)
    t_goal = float(traj[np.argmax(at_goal), 0]) if at_goal.any() else None
    alt = float(seabed_distance(scene.seabed, xyz).min()) if scene.seabed is not None else None
    depth = -xyz[:, 2]
    return TrajectoryMetrics3D(float(d[i]), i, length, t_goal, min_altitude_m=alt, min_depth_m=float(depth.min()),
                               max_depth_m=float(depth.max()))


def scene_trajectory_metrics(traj: np.ndarray, scene: Scene, goal: np.ndarray, goal_tolerance_m: float,
                             settle_speed_mps: float) -> TrajectoryMetrics:
    """Metrics of a trajectory (N, 5) = t [s], x, y, z [m] (ENU), speed [m/s] in ``scene``, 2-D or
    3-D as the scene is (``goal`` x, y or x, y, z [m]): each point's clearance to every obstacle where
    it was at that point's time, and the least of it to the static and to the moving ones.
    """
    traj = np.asarray(traj, float).reshape(-1, 5)
    pts = traj[:, 1:4] if scene.is_3d else traj[:, 1:3]
    static, moving = local_clearances(scene, traj[:, 0], pts)
    d = np.minimum(static, moving)
    if scene.is_3d:
        m = trajectory_metrics_3d(traj, scene, goal, goal_tolerance_m, settle_speed_mps, d)
    else:
        m = trajectory_metrics(traj[:, [0, 1, 2, 4]], None, goal, goal_tolerance_m, settle_speed_mps, d)
    if len(traj):
        m.min_clearance_static_m = float(static.min()) if scene.has_static else None
        m.min_clearance_moving_m = float(moving.min()) if scene.has_moving else None
    return m


def local_clearances(scene: Scene, t_s: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`uv_sim.scene.Scene.clearances`, the static part found near each point
    (:mod:`uv_sim.spatial`): a long run's metrics cost what its trajectory passes, not the whole scene
    times every point.
    """
    pts = np.atleast_2d(np.asarray(points, float))
    t = np.broadcast_to(np.asarray(t_s, float), (len(pts),))
    if scene.is_3d:
        static = LocalSolids(scene.static_solids).distance(pts)
    else:
        static = LocalGeometry(scene.static_geometry).distance(pts[:, :2])
    moving = np.full(len(pts), np.inf)
    for i in scene.moving_indices:
        moving = np.minimum(moving, scene.obstacle_clearance(i, t, pts))
    return static, moving
