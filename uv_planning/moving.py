"""Avoiding what moves (no rclpy): the tracks' predictions in the dynamic window and in A*.

The planner holds one :class:`MovingObstacles` (the tracks last received, minus the stale ones) and
gives the dynamic window three parts reading it:

* :class:`PredictedClearance` (an :class:`uv_planning.dwa.Admissibility`): every rollout point k,
  reached at ``now + (k + 1)·dt``, is compared with every track's position *at that same instant*
  (constant velocity from the track's stamp, :meth:`uv_planning.tracks.TrackSet.predict`); its
  clearance is the distance to the track's centre less the track's radius and ``track_margin_m``
  (2-D: horizontal; 3-D: with the rollout point's expected depth, as the 3-D clearance field
  gives it).  A rollout closer than the passing distance to a predicted track is inadmissible
  (inside it already: one that does not bring it closer than now is admitted);
* :class:`PredictedClearanceCritic`: prefers rollouts with more predicted clearance over
  ``predict_horizon_s`` (each rollout continued straight on beyond its own horizon: a crossing that
  comes after the rollout's few seconds is seen in time);
* :class:`SafestRollout` (the dynamic window's fallback): when no rollout keeps the passing distance
  from a predicted track — something faster than the vehicle comes at it — the rollout of the
  largest least predicted clearance (over ``predict_horizon_s``) among those the static checks
  admit (turn away, slow down or stop; in 3-D the depth follows the path, which the band moves),
  never one that drives into it; :attr:`MovingObstacles.avoiding`
  says which track and how close, for ``/diagnostics``.

Optionally (``colregs``), :class:`ColregsCritic` prefers altering to starboard (turning right) in a
head-on or a crossing-from-starboard encounter, so that vessels pass port to port.

For A*, :func:`band_mask` marks the cells (voxels in 3-D) within the passing distance of a track's
present disc and its swept band ``band_s`` seconds along its velocity: the global planners add them
as a soft cost (never walls: a corridor a track crosses stays open), and the navigator replans when
a band first crosses the path it holds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import ClassVar, Protocol

import numpy as np
from numba import njit

from uv_common.config import setting
from uv_planning.dwa import Admissibility, RolloutContext, Verdict
from uv_planning.grid import GridSpec
from uv_planning.tracks import TrackSet
from uv_planning.voxel import VoxelSpec


@dataclass(frozen=True)
class MovingConfig:
    """Tracks in the planner: staleness [s], margins [m], the A* band [s], critic weights."""

    track_timeout_s: float = setting(1.5, 'tracks whose stamp is older than this are ignored (stale) [s]',
                                     0.05, 60.0)
    track_margin_m: float = setting(0.3, 'added to each track\'s radius in the predicted clearance [m]',
                                    0.0, 10.0)
    band_s: float = setting(6.0, 'A*: a track\'s soft-cost band reaches this far ahead along its velocity '
                            '[s]; 0 = its present disc only', 0.0, 120.0)
    band_cost: int = setting(80, 'A*: the band\'s soft cost (1-97, as /costmap values; never a wall)', 1, 97)
    predict_horizon_s: float = setting(8.0, 'the predicted-clearance critic and the safe action look this far '
                                       'ahead, each rollout continued straight at its speed beyond its own '
                                       'horizon [s]', 0.0, 60.0)
    weight_predicted: float = setting(2.0, 'DWA critic weight of the predicted clearance to tracks (0 = off)',
                                      0.0, 100.0)
    predicted_saturation_m: float = setting(4.0, 'the predicted-clearance critic stops rewarding beyond the '
                                            'passing distance plus this [m]', 0.1, 100.0)
    colregs: bool = setting(True, 'prefer altering to starboard in head-on and crossing-from-starboard '
                            'encounters (pass port to port)')
    weight_colregs: float = setting(0.5, 'DWA critic weight of the COLREGs preference (with colregs)',
                                    0.0, 100.0)
    avoid_depth_m: float = setting(3.0, '3-D: to pass a track the vehicle may climb or dive up to this far from '
                                   'the path\'s depth (walls, seabed and avoid_min_depth_m allowing) [m]; '
                                   '0 = it only turns or stops', 0.0, 100.0)
    avoid_min_depth_m: float = setting(1.0, '3-D: a depth change to pass a track goes no shallower than this [m]',
                                       0.0, 11000.0)
    avoid_horizon_s: float = setting(12.0, '3-D: the depth change is judged over this look-ahead, the vehicle '
                                     'going on along its heading [s]', 0.5, 120.0)


@dataclass(frozen=True)
class Avoiding:
    """What the safe action was for: the track's id and the least predicted clearance [m] of the
    rollout chosen.
    """

    track_id: int
    predicted_clearance_m: float


class RolloutDepths(Protocol):
    """What gives the 3-D rollouts' expected depths (:class:`uv_planning.voxel_parts.DepthProfileField`)."""

    def rollout_depths(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(S, K) expected depth [m] of rollout points."""
        ...


class DepthField(Protocol):
    """The 3-D static clearance and depth rate the depth change is judged with
    (:class:`uv_planning.voxel_parts.DepthProfileField`).
    """

    rate_mps: float

    def at(self, x: np.ndarray, y: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
        """Distance [m] to the nearest sensed obstacle at ``map`` points (depth positive down); 0 off the grid."""
        ...


#: Depth changes tried, as fractions of ``avoid_depth_m`` (climb negative, dive positive).
DEPTH_STEPS = (0.0, -0.5, 0.5, -1.0, 1.0)
HOLD_MARGIN_M = 0.5       # the path's depth is kept while it passes the tracks this far beyond the passing distance [m]
RETURN_MARGIN_M = 1.0     # back to the path's depth from a change once that passes this far beyond [m]
TIE_M = 0.25              # a change held is kept over another that is at most this much clearer [m]
DEPTH_HOLD_S = 5.0        # a change is held at least this long (while possible), through a track's gaps [s]
SIDE_MEMORY_S = 10.0      # a new change goes the way (climb or dive) of the last one held this recently [s]
AVOID_DT_S = 0.25         # time step of the depth change's look-ahead [s]


def depth_change_clearance(tracks: TrackSet, t_s: np.ndarray, x: np.ndarray, y: np.ndarray, depth_now_m: float,
                           target_m: np.ndarray, rate_mps: float, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """For the vehicle at horizontal points (K,) [m] at sim times ``t_s`` (K,) [s] (from the tracks'
    stamp) heading from ``depth_now_m`` [m] toward each target depth (M,) [m] at most ``rate_mps``
    [m/s] (from the first point's time): its depths (M, K) [m] and its least predicted 3-D clearance
    (M,) [m] to the tracks (less their radii and ``margin_m``).
    """
    reach = rate_mps * (t_s - t_s[0] + AVOID_DT_S)
    depth = np.clip(np.asarray(target_m, float)[:, None], depth_now_m - reach[None, :], depth_now_m + reach[None, :])
    if not len(tracks):
        return depth, np.full(len(target_m), np.inf)
    pred = tracks.predict(t_s)                                       # (n, K, 3)
    dxy2 = (x[None, :] - pred[:, :, 0]) ** 2 + (y[None, :] - pred[:, :, 1]) ** 2    # (n, K)
    dz = -depth[None, :, :] - pred[:, None, :, 2]                    # (n, M, K)
    d = np.sqrt(dxy2[:, None, :] + dz ** 2) - (tracks.radii_m + margin_m)[:, None, None]
    return depth, d.min(axis=(0, 2))


@njit(cache=True)
def _predicted_clearance(x: np.ndarray, y: np.ndarray, z: np.ndarray, use_z: bool, t: np.ndarray,
                         pos: np.ndarray, vel: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(S, K) least clearance [m] from rollout point (s, k) at time t[k] (from the tracks' stamp) to
    every track's predicted disc (sphere), and the index of the track it is to.
    """
    s_n, k_n = x.shape
    n = pos.shape[0]
    out = np.full((s_n, k_n), np.inf)
    which = np.full((s_n, k_n), -1, np.int64)
    for j in range(n):
        for k in range(k_n):
            px = pos[j, 0] + vel[j, 0] * t[k]
            py = pos[j, 1] + vel[j, 1] * t[k]
            pz = pos[j, 2] + vel[j, 2] * t[k]
            for s in range(s_n):
                dx, dy = x[s, k] - px, y[s, k] - py
                d2 = dx * dx + dy * dy
                if use_z:
                    dz = z[s, k] - pz
                    d2 += dz * dz
                d = math.sqrt(d2) - radius[j]
                if d < out[s, k]:
                    out[s, k] = d
                    which[s, k] = j
    return out, which


def predicted_clearance_numpy(x: np.ndarray, y: np.ndarray, z: np.ndarray | None, t_s: np.ndarray,
                              tracks: TrackSet, margin_m: float) -> np.ndarray:
    """:func:`_predicted_clearance`'s clearance in numpy (``t_s`` sim times [s]; z None: horizontal)."""
    pred = tracks.predict(t_s)                                     # (n, K, 3)
    d2 = (x[None] - pred[:, None, :, 0]) ** 2 + (y[None] - pred[:, None, :, 1]) ** 2
    if z is not None:
        d2 = d2 + (z[None] - pred[:, None, :, 2]) ** 2
    d = np.sqrt(d2) - (tracks.radii_m + margin_m)[:, None, None]
    return d.min(axis=0) if len(tracks) else np.full(x.shape, np.inf)


class MovingObstacles:
    """The tracks the planner knows (the stale ones dropped), the time of the control period, and
    the predicted clearance of its rollouts (see the module docstring).
    """

    def __init__(self, cfg: MovingConfig, passing_distance_m: float, vertical: bool) -> None:
        self.cfg = cfg
        self.passing_m = passing_distance_m
        self.vertical = vertical
        self.tracks = TrackSet(0.0)
        self.now_s = 0.0
        self.depths: RolloutDepths | None = None
        self.avoiding: Avoiding | None = None
        self.stale_tracks = 0                  # track sets ignored as stale since the start
        self._cache: tuple[int, np.ndarray, np.ndarray] | None = None
        self._long: tuple[int, np.ndarray] | None = None
        self.here_clearance_m = math.inf       # the vehicle's predicted clearance now [m]
        self.depth_shift_m = 0.0               # 3-D: the depth change held to pass a track [m] (+ deeper)
        self.depth_target_m: float | None = None   # 3-D: the depth the vehicle heads for [m] (None: unknown)
        self.depth_rate_mps = 0.0              # 3-D: how fast its depth changes [m/s]
        self._shift_since_s = -math.inf        # when the change held was chosen [s]
        self._side, self._side_s = 0.0, -math.inf   # the last change's sign (−1 climb, +1 dive), when held [s]

    def configure(self, cfg: MovingConfig, passing_distance_m: float) -> None:
        """New parameters."""
        self.cfg, self.passing_m = cfg, passing_distance_m

    def take(self, tracks: TrackSet, now_s: float) -> bool:
        """A new set of tracks at ``now_s`` [s]; False (and ignored) when older than ``track_timeout_s``."""
        if now_s - tracks.stamp_s > self.cfg.track_timeout_s:
            self.stale_tracks += 1
            return False
        self.tracks = tracks
        return True

    def current(self, now_s: float) -> TrackSet:
        """The tracks still fresh at ``now_s`` (an empty set when they went stale)."""
        if len(self.tracks) and now_s - self.tracks.stamp_s <= self.cfg.track_timeout_s:
            return self.tracks
        return TrackSet(self.tracks.stamp_s)

    def begin(self, now_s: float, at: tuple[float, float, float], depths: RolloutDepths | None) -> None:
        """A control period at ``now_s`` [s] with the vehicle ``at`` (x, y, depth) [m]; ``depths``: what
        gives the 3-D rollouts' depths (unused in 2-D).
        """
        self.now_s = now_s
        self.depths = depths if self.vertical else None
        self.avoiding = None
        self._cache = None
        self._long = None
        self.here_clearance_m = self.here_m(*at)

    def active(self) -> bool:
        """Fresh tracks to avoid in this period."""
        return len(self.current(self.now_s)) > 0

    def clearance(self, ctx: RolloutContext) -> tuple[np.ndarray, np.ndarray]:
        """(S, K) least predicted clearance [m] of every rollout point to the fresh tracks, and the
        index of the track (−1: none); computed once per control period.
        """
        if self._cache is not None and self._cache[0] == id(ctx):
            return self._cache[1], self._cache[2]
        ro = ctx.rollouts
        tracks = self.current(self.now_s)
        if not len(tracks):
            out, which = np.full(ro.x.shape, np.inf), np.full(ro.x.shape, -1, np.int64)
        else:
            k = ro.x.shape[1]
            t = self.now_s - tracks.stamp_s + ctx.rollout_dt_s * np.arange(1, k + 1)
            if self.depths is not None:
                z, use_z = -np.ascontiguousarray(self.depths.rollout_depths(ro.x, ro.y), float), True
            else:
                z, use_z = np.zeros((1, 1)), False
            out, which = _predicted_clearance(np.ascontiguousarray(ro.x), np.ascontiguousarray(ro.y), z, use_z, t,
                                              tracks.positions_m, tracks.velocities_mps,
                                              tracks.radii_m + self.cfg.track_margin_m)
        self._cache = (id(ctx), out, which)
        return out, which

    def long_least(self, ctx: RolloutContext) -> np.ndarray:
        """(S,) least predicted clearance [m] of every rollout over ``predict_horizon_s``: its points,
        then (past its horizon) straight on at its speed from its last point and heading, at its
        last depth, every 0.25 s; computed once per control period.
        """
        if self._long is not None and self._long[0] == id(ctx):
            return self._long[1]
        clear, _ = self.clearance(ctx)
        least = clear.min(axis=1)
        ro = ctx.rollouts
        tracks = self.current(self.now_s)
        k = ro.x.shape[1]
        horizon = ctx.rollout_dt_s * k
        extra = np.arange(0.25, self.cfg.predict_horizon_s - horizon + 1e-9, 0.25)
        if len(tracks) and len(extra):
            step = ro.v[:, None] * extra[None, :]
            x = np.ascontiguousarray(ro.x[:, -1:] + step * np.cos(ro.yaw[:, -1:]))
            y = np.ascontiguousarray(ro.y[:, -1:] + step * np.sin(ro.yaw[:, -1:]))
            if self.depths is not None:
                d_last = np.broadcast_to(self.depths.rollout_depths(ro.x, ro.y)[:, -1:], x.shape)
                if self.depth_target_m is not None:            # the depth goes on toward its target
                    reach = self.depth_rate_mps * extra[None, :]
                    d_last = np.clip(self.depth_target_m, d_last - reach, d_last + reach)
                z, use_z = -np.ascontiguousarray(d_last, float), True
            else:
                z, use_z = np.zeros((1, 1)), False
            t = self.now_s - tracks.stamp_s + horizon + extra
            far, _ = _predicted_clearance(x, y, z, use_z, t, tracks.positions_m, tracks.velocities_mps,
                                          tracks.radii_m + self.cfg.track_margin_m)
            least = np.minimum(least, far.min(axis=1))
        self._long = (id(ctx), least)
        return least

    def close_call(self, best: int) -> bool:
        """The rollout ``best`` of this period passes a predicted track within the passing distance
        plus ``predicted_saturation_m`` over ``predict_horizon_s`` (its speed matters: the local plan
        is then the rollout alone, so the regulator slows at its end).
        """
        if self._long is None:
            return False
        return bool(self._long[1][best] < self.passing_m + self.cfg.predicted_saturation_m)

    def here_m(self, x: float, y: float, depth_m: float) -> float:
        """The vehicle's predicted clearance [m] to the fresh tracks now."""
        tracks = self.current(self.now_s)
        if not len(tracks):
            return math.inf
        p = tracks.predict(np.array([self.now_s]))[:, 0, :]
        d = p - np.array([x, y, -depth_m])
        if not self.vertical:
            d[:, 2] = 0.0
        return float((np.linalg.norm(d, axis=1) - tracks.radii_m - self.cfg.track_margin_m).min())

    def choose_depth_shift(self, now_s: float, x: float, y: float, yaw: float, speed_mps: float,
                           depth_now_m: float, path_depth_m: float, field: DepthField) -> float:
        """3-D: the depth change [m] (positive deeper) from the path's depth ``path_depth_m`` [m] to
        hold in this period, so as to pass the fresh tracks by depth as well as by turning.

        The vehicle is taken on along its heading ``yaw`` at ``speed_mps`` for ``avoid_horizon_s``,
        its depth moving from ``depth_now_m`` toward the path's plus each change of
        :data:`DEPTH_STEPS` × ``avoid_depth_m`` at ``field.rate_mps``; a change is possible when no
        shallower than ``avoid_min_depth_m`` and the static clearance (``field.at``) along it keeps
        the passing distance.  A change is held at least :data:`DEPTH_HOLD_S` while possible (the
        tracks lost for a moment too).  Then the path's depth is taken while it passes the tracks
        :data:`HOLD_MARGIN_M` beyond the passing distance (:data:`RETURN_MARGIN_M` to come back to it
        from a change, and only with every track farther than the passing distance plus
        ``predicted_saturation_m`` now), else the possible change of the largest least predicted clearance (ties: the
        smaller one) on the side (climb or dive) of the last change held within
        :data:`SIDE_MEMORY_S`, if one there is possible; the change held is kept against one at most
        :data:`TIE_M` clearer.
        """
        cfg = self.cfg
        tracks = self.current(now_s)
        self.depth_rate_mps = field.rate_mps
        held_for = now_s - self._shift_since_s
        if not self.vertical or cfg.avoid_depth_m <= 0.0:
            return self._set_shift(now_s, 0.0, path_depth_m)
        if not len(tracks):                             # the track lost for a moment: the change stays a while
            return self._set_shift(now_s, self.depth_shift_m if held_for < DEPTH_HOLD_S else 0.0, path_depth_m)
        t = np.arange(1, int(math.ceil(cfg.avoid_horizon_s / AVOID_DT_S)) + 1) * AVOID_DT_S
        px = x + max(speed_mps, 0.0) * t * math.cos(yaw)
        py = y + max(speed_mps, 0.0) * t * math.sin(yaw)
        shifts = np.unique(np.append(np.asarray(DEPTH_STEPS) * cfg.avoid_depth_m, self.depth_shift_m))
        shifts = shifts[np.argsort(np.abs(shifts), kind='stable')]
        depth, least = depth_change_clearance(tracks, now_s + t, px, py, depth_now_m,
                                              path_depth_m + shifts, field.rate_mps, cfg.track_margin_m)
        static = np.asarray(field.at(np.broadcast_to(px, depth.shape), np.broadcast_to(py, depth.shape), depth))
        possible = (depth.min(axis=1) >= cfg.avoid_min_depth_m - 1e-9) & (static.min(axis=1) >= self.passing_m)
        possible[shifts == 0.0] = True                                # the path's own depth: A* chose it
        zero = int(np.flatnonzero(shifts == 0.0)[0])
        held = int(np.flatnonzero(shifts == self.depth_shift_m)[0])
        if held != zero and possible[held] and held_for < DEPTH_HOLD_S:
            return self._set_shift(now_s, float(shifts[held]), path_depth_m)
        back = self.passing_m + (RETURN_MARGIN_M if held != zero else HOLD_MARGIN_M)
        near = tracks.predict(np.array([now_s]))[:, 0, :] - np.array([x, y, -depth_now_m])
        now_m = float((np.linalg.norm(near, axis=1) - tracks.radii_m - cfg.track_margin_m).min())
        if least[zero] >= back and (held == zero or now_m >= self.passing_m + cfg.predicted_saturation_m):
            return self._set_shift(now_s, 0.0, path_depth_m)       # back only once the track is well away
        # Never from a climb to a dive (or back) while the other is possible, nor soon after coming back.
        side = self._side if now_s - self._side_s < SIDE_MEMORY_S else 0.0
        same = possible & (np.sign(shifts) == side) if side else np.zeros(len(shifts), bool)
        score = np.where(same if same.any() else possible, least, -np.inf)
        choice = int(np.argmax(score))                                # first of the largest: the smaller change
        if held != zero and possible[held] and least[held] >= least[choice] - TIE_M:
            choice = held
        return self._set_shift(now_s, float(shifts[choice]), path_depth_m)

    def _set_shift(self, now_s: float, shift_m: float, path_depth_m: float) -> float:
        """Hold the depth change ``shift_m`` [m] from ``now_s`` [s] (its start and side remembered)."""
        if shift_m != self.depth_shift_m:
            self._shift_since_s = now_s
        if shift_m != 0.0:
            self._side, self._side_s = math.copysign(1.0, shift_m), now_s
        self.depth_shift_m = shift_m
        self.depth_target_m = path_depth_m + shift_m
        return shift_m

    def track_id(self, index: int) -> int:
        """The id of the fresh track of this index."""
        return int(self.current(self.now_s).tracks[index].id)


@dataclass(frozen=True)
class PredictedClearance:
    """Rollouts that keep the passing distance from every track's predicted position at their own
    times (inside it already: that come no closer than the vehicle's place is now).
    """

    moving: MovingObstacles
    name: ClassVar[str] = 'predicted_clearance'

    def limit_m(self) -> float:
        """The clearance [m] no rollout point may go below."""
        return min(self.moving.passing_m, self.moving.here_clearance_m - 1e-3)

    def check(self, ctx: RolloutContext) -> Verdict:
        k = ctx.rollouts.x.shape[1]
        if not self.moving.active():
            s = ctx.rollouts.x.shape[0]
            return Verdict(np.ones(s, bool), np.full(s, k))
        clear, _ = self.moving.clearance(ctx)
        ok = clear.min(axis=1) >= self.limit_m()
        return Verdict(ok, np.full(len(ok), k))

    def reason(self, ctx: RolloutContext) -> str:
        clear, which = self.moving.clearance(ctx)
        least = clear.min(axis=1)
        best = int(np.argmax(least))
        j = int(which[best, int(np.argmin(clear[best]))])
        return (f'every rollout comes within {self.moving.passing_m:g} m of track {self.moving.track_id(j)} '
                f'(best {least[best]:.2f} m)')


@dataclass(frozen=True)
class PredictedClearanceCritic:
    """Less predicted clearance to the tracks costs more: 1 at the passing distance, 0 from
    ``saturation_m`` beyond it.
    """

    weight: float
    moving: MovingObstacles
    saturation_m: float
    name: ClassVar[str] = 'predicted'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        if not self.moving.active():
            return np.zeros(ctx.rollouts.x.shape[0])
        least = self.moving.long_least(ctx)
        return 1.0 - np.clip((least - self.moving.passing_m) / self.saturation_m, 0.0, 1.0)


def encounter_needs_starboard(rel_xy: np.ndarray, rel_v: np.ndarray, heading_rad: float, reach_m: float) -> bool:
    """A head-on or crossing-from-starboard encounter with a track at ``rel_xy`` [m] from the vehicle,
    closing at relative velocity ``rel_v`` [m/s] (track less vehicle): the track is ahead or on the
    starboard side (bearing −112.5° … +10° from the heading), closing, and its closest approach comes
    within ``reach_m`` [m] in the next 30 s.
    """
    bearing = math.atan2(rel_xy[1], rel_xy[0]) - heading_rad
    bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
    closing = float(rel_xy @ rel_v) < 0.0
    if not closing or not (-math.radians(112.5) <= bearing <= math.radians(10.0)):
        return False
    vv = float(rel_v @ rel_v)
    t_cpa = min(max(-float(rel_xy @ rel_v) / vv, 0.0), 30.0) if vv > 1e-9 else 0.0
    return float(np.linalg.norm(rel_xy + t_cpa * rel_v)) < reach_m


@dataclass(frozen=True)
class ColregsCritic:
    """COLREGs-like: in a head-on or crossing-from-starboard encounter (:func:`encounter_needs_starboard`
    within twice the passing distance plus the saturation), turning to port costs 1 and to starboard 0.
    """

    weight: float
    moving: MovingObstacles
    max_yaw_rate_radps: float
    reach_m: float
    name: ClassVar[str] = 'colregs'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        ro = ctx.rollouts
        zero = np.zeros(ro.x.shape[0])
        tracks = self.moving.current(self.moving.now_s)
        if not len(tracks):
            return zero
        x0, y0 = float(ro.x[0, 0]), float(ro.y[0, 0])
        yaw = float(ro.yaw[0, 0] - ro.w[0] * ctx.rollout_dt_s)
        v_own = np.array([math.cos(yaw), math.sin(yaw)]) * max(float(ro.v.max()), 0.0)
        now = tracks.predict(np.array([self.moving.now_s]))[:, 0, :2]
        for p, v in zip(now, tracks.velocities_mps[:, :2]):
            if encounter_needs_starboard(p - np.array([x0, y0]), v - v_own, yaw, self.reach_m):
                return np.clip(0.5 + 0.5 * ro.w / max(self.max_yaw_rate_radps, 1e-6), 0.0, 1.0)
        return zero


@dataclass(frozen=True)
class SafestRollout:
    """The fallback when no rollout keeps the passing distance from a predicted track: among the
    rollouts every *other* check admits (all, when they admit none), the one of the largest least of
    the predicted clearance and the sensed (static) clearance: away from the track without running
    at a wall; ties to the slowest.
    :attr:`MovingObstacles.avoiding` records it.
    """

    moving: MovingObstacles

    def choose(self, ctx: RolloutContext, checks: Sequence[Admissibility], verdicts: Sequence[Verdict]
               ) -> int | None:
        """The rollout's index, or None when no track is the reason (the stuck path then)."""
        if not self.moving.active():
            return None
        others_admit = np.ones(ctx.rollouts.x.shape[0], bool)
        for c, v in zip(checks, verdicts):
            if not isinstance(c, PredictedClearance):
                others_admit &= v.admissible
        clear, which = self.moving.clearance(ctx)
        least = np.minimum(self.moving.long_least(ctx), ctx.clearance_m.min(axis=1))   # tracks and walls
        score = np.where(others_admit, least, -np.inf) if others_admit.any() else least
        score = score - 1e-6 * ctx.rollouts.v          # ties to the slowest
        best = int(np.argmax(score))
        j = int(which[best, int(np.argmin(clear[best]))])
        self.moving.avoiding = Avoiding(self.moving.track_id(j) if j >= 0 else -1, float(clear[best].min()))
        return best


# --------------------------------------------------------------------------------------------
# A*: the soft band


def band_mask(centres: np.ndarray, tracks: TrackSet, band_s: float, reach_m: float, vertical: bool) -> np.ndarray:
    """Which of ``centres`` (N, 3) [m] (cell or voxel centres, z = −depth) lie within ``reach_m`` [m]
    plus each track's radius of the segment its centre sweeps from now to ``band_s`` [s] ahead
    (2-D: horizontal distance).
    """
    out = np.zeros(len(centres), bool)
    for p, v, r in zip(tracks.positions_m, tracks.velocities_mps, tracks.radii_m):
        q = centres - p
        seg = v * band_s
        if not vertical:
            q, seg = q[:, :2], seg[:2]
        L2 = float(seg @ seg)
        u = np.clip(q @ seg / L2, 0.0, 1.0) if L2 > 1e-12 else np.zeros(len(q))
        d = np.linalg.norm(q - u[:, None] * seg[None, :], axis=1)
        out |= d <= reach_m + r
    return out


def tracks_now(tracks: TrackSet, now_s: float) -> TrackSet:
    """The tracks moved to ``now_s`` [s] (their predicted positions then, stamped ``now_s``)."""
    if not len(tracks):
        return TrackSet(now_s)
    p = tracks.predict(np.array([now_s]))[:, 0, :]
    return TrackSet.of(now_s, [replace(t, stamp_s=now_s, position_m=tuple(map(float, q)))
                               for t, q in zip(tracks.tracks, p)])


def _box(lo: np.ndarray, hi: np.ndarray, n: int) -> np.ndarray:
    """Integer indices lo..hi clipped into 0..n−1 (empty when outside)."""
    a, b = max(int(lo), 0), min(int(hi), n - 1)
    return np.arange(a, b + 1) if a <= b else np.zeros(0, np.int64)


def band_cells(spec: GridSpec, tracks: TrackSet, band_s: float, reach_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the grid's cells in the tracks' bands (:func:`band_mask`, horizontal), each
    looked for only in its band's bounding box.
    """
    rows, cols = [], []
    for t in tracks.tracks:
        p, v = np.asarray(t.position_m), np.asarray(t.velocity_mps)
        ends = np.stack([p, p + v * band_s])[:, :2]
        grow = reach_m + t.radius_m + spec.resolution
        (r0, c0), (r1, c1) = (spec.world_to_cell(*(ends.min(axis=0) - grow)),
                              spec.world_to_cell(*(ends.max(axis=0) + grow)))
        rr, cc = np.meshgrid(_box(r0, r1, spec.height), _box(c0, c1, spec.width), indexing='ij')
        rr, cc = rr.ravel(), cc.ravel()
        if not len(rr):
            continue
        x, y = spec.cell_to_world(rr, cc)
        ok = band_mask(np.stack([x, y, np.zeros(len(x))], axis=1), TrackSet.of(tracks.stamp_s, [t]),
                       band_s, reach_m, vertical=False)
        rows.append(rr[ok])
        cols.append(cc[ok])
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(rows), np.concatenate(cols)


def band_voxels(spec: VoxelSpec, tracks: TrackSet, band_s: float, reach_m: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k, rows, cols) of the voxels in the tracks' bands (:func:`band_mask`, in 3-D), each looked
    for only in its band's bounding box, by one compiled loop (:func:`_band_box`).
    """
    ks, rows, cols = [], [], []
    for t in tracks.tracks:
        p, v = np.asarray(t.position_m, float), np.asarray(t.velocity_mps, float)
        ends = np.stack([p, p + v * band_s])
        grow = reach_m + t.radius_m + spec.resolution
        lo, hi = ends.min(axis=0) - grow, ends.max(axis=0) + grow
        k_a, r0, c0 = spec.world_to_voxel(lo[0], lo[1], hi[2])      # z up: the top is the shallowest layer
        k_b, r1, c1 = spec.world_to_voxel(hi[0], hi[1], lo[2])
        k0, k1 = max(int(min(k_a, k_b)), 0), min(int(max(k_a, k_b)), spec.nz - 1)
        r0, r1 = max(int(r0), 0), min(int(r1), spec.ny - 1)
        c0, c1 = max(int(c0), 0), min(int(c1), spec.nx - 1)
        if k0 > k1 or r0 > r1 or c0 > c1:
            continue
        found = _band_box(k0, k1, r0, r1, c0, c1, spec.origin_x, spec.origin_y, spec.depth_min, spec.resolution,
                          p, v * band_s, reach_m + t.radius_m)
        ks.append(found[0])
        rows.append(found[1])
        cols.append(found[2])
    if not ks:
        z = np.zeros(0, np.int64)
        return z, z, z
    return np.concatenate(ks), np.concatenate(rows), np.concatenate(cols)


@njit(cache=True)
def _band_box(k0: int, k1: int, r0: int, r1: int, c0: int, c1: int, origin_x: float, origin_y: float,
              depth_min: float, res: float, p: np.ndarray, seg: np.ndarray, within_m: float) -> tuple:
    """(k, rows, cols) of the voxels of the inclusive box whose centre lies within ``within_m`` [m]
    of the segment ``p`` → ``p + seg`` (:func:`band_mask`'s test for one track, voxel by voxel).
    """
    n = (k1 - k0 + 1) * (r1 - r0 + 1) * (c1 - c0 + 1)
    ok_k, ok_r, ok_c = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    L2 = seg[0] * seg[0] + seg[1] * seg[1] + seg[2] * seg[2]
    m = 0
    for k in range(k0, k1 + 1):
        qz = -(depth_min + (k + 0.5) * res) - p[2]
        for r in range(r0, r1 + 1):
            qy = origin_y + (r + 0.5) * res - p[1]
            for c in range(c0, c1 + 1):
                qx = origin_x + (c + 0.5) * res - p[0]
                u = 0.0
                if L2 > 1e-12:
                    u = min(max((qx * seg[0] + qy * seg[1] + qz * seg[2]) / L2, 0.0), 1.0)
                ex, ey, ez = qx - u * seg[0], qy - u * seg[1], qz - u * seg[2]
                if math.sqrt(ex * ex + ey * ey + ez * ez) <= within_m:
                    ok_k[m], ok_r[m], ok_c[m] = k, r, c
                    m += 1
    return ok_k[:m], ok_r[:m], ok_c[:m]


def with_band(costmap: np.ndarray, index: tuple[np.ndarray, ...], band_cost: int) -> np.ndarray:
    """A copy of ``costmap`` (int8 /costmap codes) with the band's free, unknown or cheaper soft cells
    at ``band_cost`` (1–97: a soft cost, never a wall); the costmap itself when the band is empty.
    """
    if not len(index[0]):
        return costmap
    out = costmap.copy()
    v = out[index]
    out[index] = np.where(v < band_cost, np.int8(band_cost), v)
    return out
