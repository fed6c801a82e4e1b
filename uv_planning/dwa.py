"""The dynamic-window stage (Fox, Burgard, Thrun 1997) that reshapes the A* path (no rclpy).

Each control period:

1. the window: surge speeds v and yaw rates ω reachable from the current body velocity within one
   control period at the given accelerations, cut to the limits (:func:`dynamic_window`);
2. every (v, ω) sample is rolled out over ``predict_time_s`` with a unicycle model, all samples at
   once with numpy (:func:`rollout`);
3. the rollouts, with what the critics need, form a typed :class:`RolloutContext` (DWB's
   ``prepare``); admissibility checks (:class:`Admissibility`) and weighted critics
   (:class:`Critic`, DWB's ``TrajectoryCritic``) are separate objects that read it, held by
   :class:`Critics` for one costmap.  :class:`BrakingClearance` rejects every rollout that
   passes a sensed obstacle closer than the passing distance (from a distance field computed once
   per costmap) unless the vehicle can still brake before; the critics, each a cost in [0, 1]
   with its weight (0 skips it): :class:`ClearanceCritic` prefers room, :class:`PathDistanceCritic`
   and :class:`HeadingCritic` keep to the A* path and its lookahead point, :class:`SpeedCritic`
   prefers ``max_speed_mps``, :class:`ProgressCritic` rewards arc length gained along the path.
   A new critic (e.g. 3-D clearance) is one more object in ``Critics.parts``.
4. the admissible rollout of least weighted cost is the local plan; none admissible → the
   critics' :class:`Fallback` when they have one (e.g. the safest rollout against moving
   obstacles, ``moving``), else :class:`NoAdmissibleRollout`.

When the vehicle is already inside the passing distance (it drifted there), rollouts that do not
bring it closer are admissible, so it can back out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar, Protocol

import numpy as np
from scipy.spatial import cKDTree

from uv_common.config import setting
from uv_planning.dwa_kernels import PathBlocks, sample_bordered, sample_bordered_numpy, unicycle_arcs
from uv_planning.grid import GridSpec, passing_distance_setting


class NoAdmissibleRollout(Exception):
    """Every sampled rollout violates the clearance constraint."""


@dataclass
class DwaConfig:
    """Limits [m/s, rad/s], accelerations [m/s², rad/s²], sampling and critic weights (the
    ``weights`` are the planner's ``weight_<name>`` parameters; ``control_period_s`` is its control
    rate's).
    """

    max_speed_mps: float = setting(1.0, 'the vehicle\'s speed limit [m/s]: the dynamic window\'s, and sent to '
                                   'the regulator on /speed_limit', 0.01, 10.0)
    min_speed_mps: float = 0.0
    max_yaw_rate_radps: float = setting(0.8, 'DWA yaw-rate limit [rad/s]', 0.01, 10.0)
    accel_mps2: float = setting(0.5, 'DWA surge acceleration [m/s²]', 0.01, 10.0)
    yaw_accel_radps2: float = setting(2.0, 'DWA yaw acceleration [rad/s²]', 0.01, 100.0)
    control_period_s: float = 0.1
    predict_time_s: float = setting(3.0, 'DWA rollout horizon [s]', 0.1, 30.0)
    rollout_dt_s: float = setting(0.1, 'DWA rollout step [s]', 0.01, 1.0)
    v_samples: int = setting(21, 'DWA speed samples', 1, 200)
    w_samples: int = setting(41, 'DWA yaw-rate samples', 1, 400)
    passing_distance_m: float = passing_distance_setting()
    clearance_margin_m: float = setting(0.15, 'added to the passing distance for rollouts [m]', 0.0, 10.0)
    lookahead_m: float = setting(2.0, 'DWA lookahead along the A* path [m]', 0.1, 50.0)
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
    fallback: bool = False          # chosen by the critics' fallback: no rollout was admissible


def dynamic_window(v0: float, w0: float, cfg: DwaConfig, max_speed_mps: float | None = None
                   ) -> tuple[float, float, float, float]:
    """(v_lo, v_hi, w_lo, w_hi): velocities reachable within one control period, within limits
    (the top speed ``max_speed_mps`` [m/s] when given, else the configured one).
    """
    top = cfg.max_speed_mps if max_speed_mps is None else max_speed_mps
    dv, dw = cfg.accel_mps2 * cfg.control_period_s, cfg.yaw_accel_radps2 * cfg.control_period_s
    v_lo = min(max(cfg.min_speed_mps, v0 - dv), top)
    v_hi = max(min(top, v0 + dv), cfg.min_speed_mps)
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
    x, y, yaw = unicycle_arcs(x0, y0, yaw0, v, w, t)      # exact arcs (dwa_kernels)
    return Rollouts(v=v, w=w, x=x, y=y, yaw=yaw)


class PathReference:
    """The A* path as the critics see it: points, a KD-tree, and cumulative arc length."""

    def __init__(self, points_xy: np.ndarray) -> None:
        self.points = np.asarray(points_xy, float)
        self.tree = cKDTree(self.points)
        seg = np.hypot(*np.diff(self.points, axis=0).T) if len(self.points) > 1 else np.zeros(0)
        self.arc = np.concatenate([[0.0], np.cumsum(seg)])
        self._blocks = PathBlocks(self.points, self.tree)

    def nearest(self, qx: np.ndarray, qy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance [m] to, and index of, the nearest path point of every query point (flat
        arrays): what ``tree.query`` answers, the same floats (:class:`uv_planning.dwa_kernels.PathBlocks`).
        """
        return self._blocks.nearest(qx, qy)

    def nearest_index(self, x: float, y: float) -> int:
        """Index of the path point nearest to (x, y) (the KD-tree's, by :meth:`nearest`)."""
        return int(self.nearest(np.array([float(x)]), np.array([float(y)]))[1][0])

    def lookahead_point(self, x: float, y: float, lookahead_m: float) -> np.ndarray:
        """The path point ``lookahead_m`` of arc length past the point nearest to (x, y)."""
        i = self.nearest_index(x, y)
        j = int(np.searchsorted(self.arc, self.arc[i] + lookahead_m))
        return self.points[min(j, len(self.points) - 1)]


class ClearanceField(Protocol):
    """What the clearance check and critic sample: distance [m] to the nearest sensed obstacle (the
    2-D :class:`DistanceField`, or a 3-D one at the rollouts' expected depths).
    """

    def sample(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance [m] at ``map`` points (any shape, or (S, K) rollout points); 0 off the map."""
        ...


class DistanceField:
    """Distance [m] to the nearest sensed obstacle, sampled at world points (0 off the grid)."""

    def __init__(self, spec: GridSpec, distance_m: np.ndarray, bordered: np.ndarray | None = None) -> None:
        """``bordered``: ``distance_m`` inside a ring of 0, (H + 2, W + 2), C-contiguous, when the
        caller holds it (:attr:`uv_planning.grid.ObstacleDistance.bordered`; else it is made here).
        """
        self.spec = spec
        self.distance_m = distance_m
        if bordered is None or bordered.shape != (distance_m.shape[0] + 2, distance_m.shape[1] + 2) \
                or not bordered.flags.c_contiguous or bordered.dtype != np.asarray(distance_m).dtype:
            bordered = np.pad(distance_m, 1)
        self._bordered = bordered.ravel()                   # a ring of 0 off the grid

    def sample(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance [m] at world points [m] (any shape), 0 off the grid."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        h, w = self.distance_m.shape
        if x.shape == y.shape and x.size and np.isfinite(x).all() and np.isfinite(y).all():
            out = sample_bordered(self._bordered, np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel(),
                                  float(self.spec.origin_x), float(self.spec.origin_y), float(self.spec.resolution),
                                  h, w)
            return out.reshape(x.shape)
        r, c = self.spec.world_to_cell(x, y)
        return sample_bordered_numpy(self._bordered, r, c, h, w)


@dataclass(frozen=True)
class RolloutContext:
    """What every critic and admissibility check sees in one control period (DWB's ``prepare``):
    the batch of S rollouts of K points and the situation they start from.

    Quantities several parts share are computed once, on first use, by the cached properties.
    """

    rollouts: Rollouts
    rollout_dt_s: float             # time between rollout points [s]
    path: PathReference             # the A* path
    target_xy: np.ndarray           # its lookahead point [m]
    arc_now_m: float                # arc length of its point nearest to the vehicle [m]
    field: ClearanceField           # distance to sensed obstacles
    here_m: float                   # distance from the vehicle to the nearest sensed obstacle [m]
    limit_m: float                  # no rollout point may be closer than this [m]

    @cached_property
    def clearance_m(self) -> np.ndarray:
        """(S, K) distance [m] to the nearest sensed obstacle at every rollout point."""
        return self.field.sample(self.rollouts.x, self.rollouts.y)

    @cached_property
    def first_violation(self) -> np.ndarray:
        """(S,) index of each rollout's first point closer than ``limit_m``; K when none is."""
        violates = self.clearance_m < self.limit_m
        return np.where(violates.any(axis=1), violates.argmax(axis=1), violates.shape[1])

    @cached_property
    def min_clearance_m(self) -> np.ndarray:
        """(S,) least clearance [m] along each rollout; 0 for a rollout that crosses the limit."""
        clear = self.clearance_m
        return np.where(self.first_violation == clear.shape[1], clear.min(axis=1), 0.0)

    @cached_property
    def path_query(self) -> tuple[np.ndarray, np.ndarray]:
        """Distance [m] to, and index of, the nearest A* path point at a third, two thirds and the
        end of every rollout, (S, 3) each: one KD-tree query per control period.
        """
        ro = self.rollouts
        k = ro.x.shape[1]
        cols = np.unique([k // 3, (2 * k) // 3, k - 1])
        xs, ys = ro.x[:, cols], ro.y[:, cols]
        d, i = self.path.nearest(xs.T.ravel(), ys.T.ravel())       # neighbours in turn: faster
        return np.ascontiguousarray(d.reshape(xs.T.shape).T), np.ascontiguousarray(i.reshape(xs.T.shape).T)


class Critic(Protocol):
    """A term of the cost (DWB's ``TrajectoryCritic``): a cost per rollout in [0, 1], lower is
    better, weighted by ``weight``; a weight of 0 is not evaluated.
    """

    name: str
    weight: float

    def score(self, ctx: RolloutContext) -> np.ndarray:
        """(S,) cost of every rollout in [0, 1]."""
        ...


@dataclass(frozen=True)
class Verdict:
    """An admissibility check's answer: which rollouts may be chosen, and how many of each one's
    points (from the start) may be executed.
    """

    admissible: np.ndarray          # (S,) bool
    kept_points: np.ndarray         # (S,) int in [0, K]


class Admissibility(Protocol):
    """A hard constraint on rollouts; a rollout is chosen only if every check admits it."""

    name: str

    def check(self, ctx: RolloutContext) -> Verdict:
        """The verdict on every rollout of ``ctx``."""
        ...

    def reason(self, ctx: RolloutContext) -> str:
        """Why no rollout is admitted (for :class:`NoAdmissibleRollout`)."""
        ...


@dataclass(frozen=True)
class BrakingClearance:
    """Fox et al.'s admissibility against sensed obstacles: a rollout is admissible when it keeps
    ``limit_m`` (the passing distance; inside it already, no closer than now) over its horizon, or
    the vehicle can still brake, at ``accel_mps2`` after one ``control_period_s``, before its first
    point inside.  The points before that one are kept.
    """

    accel_mps2: float
    control_period_s: float
    name: ClassVar[str] = 'clearance'

    def check(self, ctx: RolloutContext) -> Verdict:
        first = ctx.first_violation
        v = ctx.rollouts.v
        room_m = v * ctx.rollout_dt_s * first
        brake_m = v ** 2 / (2.0 * self.accel_mps2) + v * self.control_period_s
        return Verdict(admissible=(first == ctx.clearance_m.shape[1]) | (room_m >= brake_m),
                       kept_points=first)

    def reason(self, ctx: RolloutContext) -> str:
        return (f'all {len(ctx.rollouts.v)} rollouts pass closer than {ctx.limit_m:.2f} m to a sensed '
                f'obstacle (vehicle at {ctx.here_m:.2f} m)')


@dataclass(frozen=True)
class ClearanceCritic:
    """Prefer room beyond ``required_m`` (the passing distance and margin; inside it already, the
    clearance now), saturating ``saturation_m`` beyond it; a rollout that crosses the limit later
    in its horizon scores worst.
    """

    weight: float
    required_m: float
    saturation_m: float
    name: ClassVar[str] = 'clearance'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        room = ctx.min_clearance_m - min(self.required_m, ctx.here_m)
        return 1.0 - np.clip(room / self.saturation_m, 0.0, 1.0)


@dataclass(frozen=True)
class PathDistanceCritic:
    """Mean distance of the rollout (at a third, two thirds and its end) to the A* path, normalised
    by ``lookahead_m``.
    """

    weight: float
    lookahead_m: float
    name: ClassVar[str] = 'path_distance'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        d, _ = ctx.path_query
        return np.clip(d.mean(axis=1) / self.lookahead_m, 0.0, 1.0)


@dataclass(frozen=True)
class HeadingCritic:
    """Final heading against the bearing from the rollout's end to the lookahead point."""

    weight: float
    name: ClassVar[str] = 'heading'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        ro = ctx.rollouts
        tx, ty = ctx.target_xy
        bearing = np.arctan2(ty - ro.y[:, -1], tx - ro.x[:, -1])
        err = np.abs((bearing - ro.yaw[:, -1] + np.pi) % (2 * np.pi) - np.pi)
        return err / np.pi


@dataclass(frozen=True)
class SpeedCritic:
    """Prefer ``max_speed_mps``."""

    weight: float
    max_speed_mps: float
    name: ClassVar[str] = 'speed'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        return 1.0 - ctx.rollouts.v / max(self.max_speed_mps, 1e-6)


@dataclass(frozen=True)
class ProgressCritic:
    """Arc length gained along the A* path by the rollout's end, relative to ``reach_m`` (the most
    any rollout could gain: max speed × horizon).
    """

    weight: float
    reach_m: float
    name: ClassVar[str] = 'progress'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        _, idx = ctx.path_query
        gained = ctx.path.arc[idx[:, -1]] - ctx.arc_now_m
        return 1.0 - np.clip(gained / self.reach_m, 0.0, 1.0)


CRITIC_FACTORIES: dict[str, Callable[[DwaConfig, float], Critic]] = {
    'clearance': lambda cfg, w: ClearanceCritic(
        w, required_m=cfg.passing_distance_m + cfg.clearance_margin_m, saturation_m=cfg.lookahead_m),
    'path_distance': lambda cfg, w: PathDistanceCritic(w, lookahead_m=cfg.lookahead_m),
    'heading': lambda cfg, w: HeadingCritic(w),
    'speed': lambda cfg, w: SpeedCritic(w, max_speed_mps=cfg.max_speed_mps),
    'progress': lambda cfg, w: ProgressCritic(
        w, reach_m=max(cfg.max_speed_mps * cfg.predict_time_s, 1e-6)),
}
"""The critics :attr:`DwaConfig.weights` may name, each built from the config and its weight."""


def make_critics(cfg: DwaConfig) -> list[Critic]:
    """The critics of ``cfg.weights``, in its order (zero weights included: they are skipped)."""
    unknown = sorted(set(cfg.weights) - set(CRITIC_FACTORIES))
    if unknown:
        raise ValueError(f'unknown critics {unknown}; known: {sorted(CRITIC_FACTORIES)}')
    return [CRITIC_FACTORIES[name](cfg, float(w)) for name, w in cfg.weights.items()]


class Fallback(Protocol):
    """What the dynamic window does when no rollout passes every check (None: :class:`NoAdmissibleRollout`)."""

    def choose(self, ctx: RolloutContext, checks: Sequence[Admissibility], verdicts: Sequence[Verdict]
               ) -> int | None:
        """The rollout to execute, or None (then :class:`NoAdmissibleRollout`)."""
        ...


class Critics:
    """The parts that judge rollouts on one map: weighted critics and admissibility checks, and the
    clearance ``field`` they sample.

    By default the critics are those of ``cfg.weights`` (:func:`make_critics`, weights read
    here) and the one check is :class:`BrakingClearance`; pass ``parts`` / ``checks`` to add or
    replace some (e.g. ``[*make_critics(cfg), my_critic]``).
    """

    def __init__(self, cfg: DwaConfig, field: ClearanceField, parts: Sequence[Critic] | None = None,
                 checks: Sequence[Admissibility] | None = None, fallback: Fallback | None = None) -> None:
        self.cfg = cfg
        self.field = field
        self.fallback = fallback
        self.parts: tuple[Critic, ...] = tuple(make_critics(cfg) if parts is None else parts)
        self.checks: tuple[Admissibility, ...] = tuple(
            (BrakingClearance(cfg.accel_mps2, cfg.control_period_s),) if checks is None else checks)
        names = [c.name for c in self.parts]
        if len(set(names)) != len(names):
            raise ValueError(f'critic names must be unique: {names}')
        if not self.checks:
            raise ValueError('at least one admissibility check is needed')

    def sample_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance [m] to the nearest sensed obstacle at world points (0 off the grid)."""
        return self.field.sample(x, y)


def dwa_step(x: float, y: float, yaw: float, v0: float, w0: float, path: PathReference,
             critics: Critics, goal_xy: np.ndarray | None = None, max_speed_mps: float | None = None
             ) -> DwaResult:
    """One control period of the dynamic-window stage (see the module docstring); the window's top
    speed is ``max_speed_mps`` [m/s] when given (the critics keep the configured one).

    Raises:
        NoAdmissibleRollout: no rollout passes every admissibility check.
    """
    cfg = critics.cfg
    v_lo, v_hi, w_lo, w_hi = dynamic_window(v0, w0, cfg, max_speed_mps)
    vs = np.linspace(v_lo, v_hi, cfg.v_samples)
    ws = np.linspace(w_lo, w_hi, cfg.w_samples)
    vv, ww = (a.ravel() for a in np.meshgrid(vs, ws, indexing='ij'))
    ro = rollout(x, y, yaw, vv, ww, cfg.predict_time_s, cfg.rollout_dt_s)
    here = float(critics.sample_distance(np.array([x]), np.array([y]))[0])
    # The hard limit is the passing distance (the margin is the clearance critic's); inside it
    # already, a rollout may not bring the vehicle closer than now.
    ctx = RolloutContext(
        rollouts=ro, rollout_dt_s=cfg.rollout_dt_s, path=path,
        target_xy=path.lookahead_point(x, y, cfg.lookahead_m),
        arc_now_m=float(path.arc[path.nearest_index(x, y)]), field=critics.field, here_m=here,
        limit_m=min(cfg.passing_distance_m, here - 1e-3))
    verdicts = [check.check(ctx) for check in critics.checks]
    admissible = verdicts[0].admissible
    for verdict in verdicts[1:]:
        admissible = admissible & verdict.admissible
    scores: dict[str, np.ndarray] = {}
    fallback = False
    if not admissible.any():
        chosen = critics.fallback.choose(ctx, critics.checks, verdicts) if critics.fallback is not None else None
        if chosen is None:
            raise NoAdmissibleRollout('; '.join(
                check.reason(ctx) for check, verdict in zip(critics.checks, verdicts)
                if not verdict.admissible.any()) or 'no rollout passes every admissibility check')
        best, fallback = int(chosen), True
    else:
        total = np.zeros(len(vv))
        for critic in critics.parts:
            if critic.weight == 0.0:
                continue
            scores[critic.name] = critic.score(ctx)
            total += critic.weight * scores[critic.name]
        best = int(np.argmin(np.where(admissible, total, np.inf)))
    keep = max(min(int(verdict.kept_points[best]) for verdict in verdicts), 1)   # the part that keeps clear
    traj = np.stack([ro.x[best, :keep], ro.y[best, :keep], ro.yaw[best, :keep]], axis=1)
    traj = np.vstack([[x, y, yaw], traj])
    if goal_xy is not None:
        traj = end_on_goal(traj, np.asarray(goal_xy, float))
    return DwaResult(v_mps=float(vv[best]), w_radps=float(ww[best]), trajectory=traj,
                     scores=scores, admissible=admissible, best=best, fallback=fallback)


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


def admitted_part(points_xy: np.ndarray, rollout_points: int, field: ClearanceField, passing_distance_m: float
                  ) -> np.ndarray:
    """The local plan ``points_xy`` (N, 2) [m] (its first ``rollout_points`` the chosen rollout's,
    which the dynamic window admitted) up to the first point after them that comes closer to a
    sensed obstacle than the window's limit: the passing distance, or (the vehicle, at the plan's
    first point, inside it already) no closer than now.

    Why: the regulator follows the plan at its own speed and slows only toward the plan's end
    (eq. 9), so a plan continued along the A* path past an obstacle sensed after that path was
    planned would drive the vehicle there at full speed whatever speed the window chose.  Cut
    there, the plan ends where the window's admission ends, and the vehicle brakes before it.
    """
    pts = np.asarray(points_xy, float)
    kept = max(int(rollout_points), 1)
    if len(pts) <= kept:
        return pts
    here = float(field.sample(pts[:1, 0], pts[:1, 1])[0])
    limit = min(passing_distance_m, here - 1e-3)
    d = field.sample(pts[kept:, 0], pts[kept:, 1])
    bad = np.flatnonzero(d < limit)
    return pts if not len(bad) else pts[:kept + int(bad[0])]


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
