"""Run metrics from a trajectory (no rclpy): the numbers of ``run_scenario``'s result JSON."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uv_sim.scene import Geometry, distance


@dataclass
class TrajectoryMetrics:
    """Least clearance [m] and where [index], length [m], first time at the goal [s] or None."""

    min_clearance_m: float
    min_clearance_index: int
    path_length_m: float
    time_to_goal_s: float | None


def trajectory_metrics(traj: np.ndarray, geometry: Geometry, goal_xy: np.ndarray,
                       goal_tolerance_m: float, settle_speed_mps: float) -> TrajectoryMetrics:
    """Metrics of a trajectory (N, 4) = t [s], x [m], y [m], speed [m/s] against true geometry."""
    if len(traj) == 0:
        return TrajectoryMetrics(float('inf'), -1, 0.0, None)
    xy = traj[:, 1:3]
    d = distance(geometry, xy)
    i = int(np.argmin(d))
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    at_goal = (np.hypot(*(xy - goal_xy).T) <= goal_tolerance_m) & (traj[:, 3] < settle_speed_mps)
    t_goal = float(traj[np.argmax(at_goal), 0]) if at_goal.any() else None
    return TrajectoryMetrics(float(d[i]), i, length, t_goal)
