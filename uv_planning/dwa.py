"""The dynamic-window stage (Fox, Burgard, Thrun 1997) that reshapes the A* path (no rclpy).

Each control period:

1. the window: surge speeds v and yaw rates ω reachable from the current body velocity within one
   control period at the given accelerations, cut to the limits (:func:`dynamic_window`);
2. every (v, ω) sample is rolled out over ``predict_time_s`` with a unicycle model, all samples at
   once with numpy (:func:`rollout`);
3. critics score the rollouts (:class:`Critics`), each a small function with a weight; a weight of 0
   skips it.  ``clearance`` rejects every rollout that passes a sensed obstacle closer than the
   passing distance (from a distance field computed once per costmap) and otherwise prefers room;
   ``path_distance`` and ``heading`` keep to the A* path and its lookahead point; ``speed`` prefers
   ``max_speed_mps``; ``progress`` rewards getting closer to the lookahead point.
4. the best admissible rollout is the local plan; none admissible → :class:`NoAdmissibleRollout`.

When the vehicle is already inside the passing distance (it drifted there), rollouts that do not
bring it closer are admissible, so it can back out.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from uv_planning.grid import GridSpec


class NoAdmissibleRollout(Exception):
    """Every sampled rollout violates the clearance constraint."""


@dataclass
class DwaConfig:
    """Limits [m/s, rad/s], accelerations [m/s², rad/s²], sampling and critic weights."""

    max_speed_mps: float = 1.0
    min_speed_mps: float = 0.0
    max_yaw_rate_radps: float = 0.8
    accel_mps2: float = 0.5
    yaw_accel_radps2: float = 2.0
    control_period_s: float = 0.1
    predict_time_s: float = 3.0
    rollout_dt_s: float = 0.1
    v_samples: int = 21
    w_samples: int = 41
    passing_distance_m: float = 2.0
    clearance_margin_m: float = 0.15
    lookahead_m: float = 2.0
    weights: dict[str, float] = field(default_factory=lambda: {
        'clearance': 0.5, 'path_distance': 3.0, 'heading': 0.6, 'speed': 0.4, 'progress': 1.0})


@dataclass
class Rollouts:
    """Sampled commands (S,), and trajectories x, y, yaw of shape (S, K) [m, rad]."""

    v: np.ndarray
    w: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray


@dataclass
class DwaResult:
    """The chosen command, its trajectory (K, 3) = x, y, yaw, and the per-critic scores."""

    v_mps: float
    w_radps: float
    trajectory: np.ndarray
    scores: dict[str, np.ndarray]
    admissible: np.ndarray
    best: int


def dynamic_window(v0: float, w0: float, cfg: DwaConfig) -> tuple[float, float, float, float]:
    """(v_lo, v_hi, w_lo, w_hi): velocities reachable within one control period, within limits."""
    dv, dw = cfg.accel_mps2 * cfg.control_period_s, cfg.yaw_accel_radps2 * cfg.control_period_s
    v_lo = min(max(cfg.min_speed_mps, v0 - dv), cfg.max_speed_mps)
    v_hi = max(min(cfg.max_speed_mps, v0 + dv), cfg.min_speed_mps)
    w_lo = min(max(-cfg.max_yaw_rate_radps, w0 - dw), cfg.max_yaw_rate_radps)
    w_hi = max(min(cfg.max_yaw_rate_radps, w0 + dw), -cfg.max_yaw_rate_radps)
    return v_lo, v_hi, w_lo, w_hi


def rollout(x0: float, y0: float, yaw0: float, v: np.ndarray, w: np.ndarray,
            predict_time_s: float, dt_s: float) -> Rollouts:
    """Constant-(v, ω) unicycle trajectories for all samples at once, K = predict_time / dt points
    after the start.
    """
    k = max(int(round(predict_time_s / dt_s)), 1)
    t = dt_s * np.arange(1, k + 1)
    # Exact arcs.  |ω| below 1e-4 rad/s is taken as 1e-4: over 3 s at 1 m/s that bends a straight
    # line by under half a millimetre, and one formula serves every sample.
    w_arc = np.where(np.abs(w) < 1e-4, np.where(w < 0, -1e-4, 1e-4), w)
    # The trigonometry depends on ω only: once per distinct ω (a window has few), then gathered.
    w_unique, which = np.unique(w_arc, return_inverse=True)
    yaw_arc = yaw0 + w_unique[:, None] * t[None, :]
    sin_arc, cos_arc = (np.sin(yaw_arc) - np.sin(yaw0))[which], (np.cos(yaw_arc) - np.cos(yaw0))[which]
    r = (v / w_arc)[:, None]
    return Rollouts(v=v, w=w, x=x0 + r * sin_arc, y=y0 - r * cos_arc, yaw=yaw0 + w[:, None] * t[None, :])


class PathReference:
    """The A* path as the critics see it: points, a KD-tree, and cumulative arc length."""

    def __init__(self, points_xy: np.ndarray) -> None:
        self.points = np.asarray(points_xy, float)
        self.tree = cKDTree(self.points)
        seg = np.hypot(*np.diff(self.points, axis=0).T) if len(self.points) > 1 else np.zeros(0)
        self.arc = np.concatenate([[0.0], np.cumsum(seg)])

    def nearest_index(self, x: float, y: float) -> int:
        """Index of the path point nearest to (x, y)."""
        return int(self.tree.query([x, y])[1])

    def lookahead_point(self, x: float, y: float, lookahead_m: float) -> np.ndarray:
        """The path point ``lookahead_m`` of arc length past the point nearest to (x, y)."""
        i = self.nearest_index(x, y)
        j = int(np.searchsorted(self.arc, self.arc[i] + lookahead_m))
        return self.points[min(j, len(self.points) - 1)]


def path_query(ro: Rollouts, ctx: dict) -> tuple[np.ndarray, np.ndarray]:
    """Distance to, and index of, the nearest A* path point at a third, two thirds and the end of
    every rollout, (S, 3) each; one KD-tree query per control period, shared by the critics.
    """
    if 'path_query' not in ctx:
        k = ro.x.shape[1]
        cols = np.unique([k // 3, (2 * k) // 3, k - 1])
        xs, ys = ro.x[:, cols], ro.y[:, cols]
        d, i = ctx['path'].tree.query(np.stack([xs.ravel(), ys.ravel()], axis=1))
        ctx['path_query'] = (d.reshape(xs.shape), i.reshape(xs.shape))
    return ctx['path_query']


class Critics:
    """Scores of rollouts; each critic returns a cost per sample in [0, 1] (lower is better)."""

    def __init__(self, cfg: DwaConfig, spec: GridSpec, obstacle_distance_m: np.ndarray) -> None:
        self.cfg = cfg
        self.spec = spec
        self.distance_m = obstacle_distance_m
        self._bordered = np.pad(obstacle_distance_m, 1).ravel()     # a ring of 0 off the grid

    def sample_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance [m] to the nearest sensed obstacle at world points (0 off the grid)."""
        r, c = self.spec.world_to_cell(x, y)
        h, w = self.distance_m.shape
        np.clip(r + 1, 0, h + 1, out=r)
        np.clip(c + 1, 0, w + 1, out=c)
        return self._bordered.take(r * (w + 2) + c)

    def clearance(self, ro: Rollouts, ctx: dict) -> np.ndarray:
        """Prefer room beyond the required clearance (saturates one lookahead beyond it); a rollout
        that would cross the passing distance later in its horizon scores worst.
        """
        room = ctx['min_clearance'] - ctx['required_clearance']
        return 1.0 - np.clip(room / self.cfg.lookahead_m, 0.0, 1.0)

    def path_distance(self, ro: Rollouts, ctx: dict) -> np.ndarray:
        """Mean distance of the rollout (at a third, two thirds and its end) to the A* path,
        normalised by the lookahead.
        """
        d, _ = path_query(ro, ctx)
        return np.clip(d.mean(axis=1) / self.cfg.lookahead_m, 0.0, 1.0)

    def heading(self, ro: Rollouts, ctx: dict) -> np.ndarray:
        """Final heading against the bearing from the rollout's end to the lookahead point."""
        tx, ty = ctx['target']
        bearing = np.arctan2(ty - ro.y[:, -1], tx - ro.x[:, -1])
        err = np.abs((bearing - ro.yaw[:, -1] + np.pi) % (2 * np.pi) - np.pi)
        return err / np.pi

    def speed(self, ro: Rollouts, ctx: dict) -> np.ndarray:
        """Prefer ``max_speed_mps``."""
        return 1.0 - ro.v / max(self.cfg.max_speed_mps, 1e-6)

    def progress(self, ro: Rollouts, ctx: dict) -> np.ndarray:
        """Arc length gained along the A* path by the rollout's end, relative to the most any
        rollout could gain (max speed × horizon).
        """
        _, idx = path_query(ro, ctx)
        gained = ctx['path'].arc[idx[:, -1]] - ctx['arc_now']
        reach = max(self.cfg.max_speed_mps * self.cfg.predict_time_s, 1e-6)
        return 1.0 - np.clip(gained / reach, 0.0, 1.0)


def dwa_step(x: float, y: float, yaw: float, v0: float, w0: float, path: PathReference,
             critics: Critics, goal_xy: np.ndarray | None = None) -> DwaResult:
    """One control period of the dynamic-window stage (see the module docstring).

    Raises:
        NoAdmissibleRollout: every rollout violates the clearance constraint.
    """
    cfg = critics.cfg
    v_lo, v_hi, w_lo, w_hi = dynamic_window(v0, w0, cfg)
    vs = np.linspace(v_lo, v_hi, cfg.v_samples)
    ws = np.linspace(w_lo, w_hi, cfg.w_samples)
    vv, ww = (a.ravel() for a in np.meshgrid(vs, ws, indexing='ij'))
    ro = rollout(x, y, yaw, vv, ww, cfg.predict_time_s, cfg.rollout_dt_s)
    target = path.lookahead_point(x, y, cfg.lookahead_m)
    here = float(critics.sample_distance(np.array([x]), np.array([y]))[0])
    required = cfg.passing_distance_m + cfg.clearance_margin_m
    # The hard limit is the passing distance (the margin is the clearance critic's); inside it
    # already, a rollout may not bring the vehicle closer than now.
    limit = min(cfg.passing_distance_m, here - 1e-3)
    clear = critics.sample_distance(ro.x, ro.y)
    violates = clear < limit
    first = np.where(violates.any(axis=1), violates.argmax(axis=1), clear.shape[1])
    # Fox et al.'s admissibility: the vehicle can still brake before the first violation.
    room_m = ro.v * cfg.rollout_dt_s * first
    brake_m = ro.v ** 2 / (2.0 * cfg.accel_mps2) + ro.v * cfg.control_period_s
    admissible = (first == clear.shape[1]) | (room_m >= brake_m)
    min_clear = np.where(first == clear.shape[1], clear.min(axis=1), 0.0)
    ctx = {'path': path, 'target': target, 'min_clearance': min_clear,
           'required_clearance': min(required, here),
           'arc_now': float(path.arc[path.nearest_index(x, y)])}
    scores: dict[str, np.ndarray] = {}
    total = np.zeros(len(vv))
    for name, weight in cfg.weights.items():
        if weight == 0.0:
            continue
        scores[name] = getattr(critics, name)(ro, ctx)
        total += weight * scores[name]
    if not admissible.any():
        raise NoAdmissibleRollout(
            f'all {len(vv)} rollouts pass closer than {limit:.2f} m to a sensed obstacle '
            f'(vehicle at {here:.2f} m)')
    best = int(np.argmin(np.where(admissible, total, np.inf)))
    keep = max(int(first[best]), 1)             # the part of the rollout that keeps clear
    traj = np.stack([ro.x[best, :keep], ro.y[best, :keep], ro.yaw[best, :keep]], axis=1)
    traj = np.vstack([[x, y, yaw], traj])
    if goal_xy is not None:
        traj = end_on_goal(traj, np.asarray(goal_xy, float))
    return DwaResult(v_mps=float(vv[best]), w_radps=float(ww[best]), trajectory=traj,
                     scores=scores, admissible=admissible, best=best)


def end_on_goal(traj: np.ndarray, goal_xy: np.ndarray) -> np.ndarray:
    """When the goal lies within the rollout's reach, cut the trajectory at its point nearest to
    the goal and end it on the goal.
    """
    d = np.hypot(traj[:, 0] - goal_xy[0], traj[:, 1] - goal_xy[1])
    length = np.hypot(*np.diff(traj[:, :2], axis=0).T).sum()
    if np.hypot(*(goal_xy - traj[0, :2])) > length:
        return traj
    i = int(np.argmin(d))
    last = traj[max(i, 0)]
    yaw = float(np.arctan2(goal_xy[1] - last[1], goal_xy[0] - last[0])) if d[i] > 1e-6 else last[2]
    return np.vstack([traj[:i + 1], [goal_xy[0], goal_xy[1], yaw]])


def stitch_to_path(traj_xy: np.ndarray, path: PathReference, goal_xy: np.ndarray,
                   extend_m: float = 4.0, spacing_m: float = 0.3) -> np.ndarray:
    """The local plan: the chosen rollout, then ``extend_m`` more of the A* path from the point
    nearest to the rollout's end (points ``spacing_m`` apart, its last point kept), so the
    regulator slows down (eq. 9) only at the goal or where the known plan ends.
    """
    if np.hypot(*(traj_xy[-1] - goal_xy)) < 1e-6:
        return traj_xy
    j = path.nearest_index(*traj_xy[-1]) + 1
    if j >= len(path.points):
        return np.vstack([traj_xy, path.points[-1:]])
    k = int(np.searchsorted(path.arc, path.arc[j] + extend_m, side='right'))
    step = max(int(round(spacing_m / max(path.arc[-1] / max(len(path.arc) - 1, 1), 1e-6))), 1)
    idx = np.arange(j, k, step)
    if idx[-1] != k - 1:
        idx = np.append(idx, k - 1)
    return np.vstack([traj_xy, path.points[idx]])
