"""Tracks of moving obstacles from the returns the static map does not hold (no rclpy).

:class:`Tracker` takes, per reading, its returns in ``map`` (ENU, z up) [m], whether each lies in
a confirmed static occupied cell, the sensor's position and the reading's stamp, and

1. **clusters** the returns (static and not) by distance (connected components of the pairs closer
   than ``cluster_distance_m``, :func:`cluster_points`); a cluster with fewer than
   ``min_points`` returns, larger than ``max_size_m``, or mostly static returns (more than
   ``max_static_fraction``: a wall the map already holds, with a fresh piece) is not tracked;
2. **measures** each tracked cluster's centre: a sensor sees only the side facing it, so the
   centroid of the returns lies short of the centre by an amount that changes with the view
   (read as velocity); a track most of whose clusters a circle (3-D: sphere) fits is measured
   by the fit's centre, or by the centroid moved back by the near side's depth where one does not
   fit (``near_side_correction``, off by default: measured on the moving scenes, the centroid's
   bias is steadier than the switch between fit and centroid, and velocity is what the planner
   predicts with); other tracks (flat faces, boxes) by the centroid;
3. **associates** the clusters to the tracks' predictions at the stamp (Hungarian assignment,
   :func:`scipy.optimize.linear_sum_assignment`, on distance, gated at ``gate_m`` plus what the
   track's speed uncertainty adds over the gap);
4. **filters** each track with a constant-velocity Kalman filter (state x, y, z, vx, vy, vz;
   white acceleration noise ``accel_noise_mps2``, measurement noise ``measurement_noise_m``);
   unassociated clusters start tentative tracks; a track seen ``confirm_hits`` times is confirmed;
   one unseen for ``max_coast_s`` (tentative: ``tentative_coast_s``) ends.

**Motion evidence.**  A static surface seen for the first time from a moving sensor looks like a
moving thing: its cells are not static yet, and the part in view slides along it.  What it cannot
give is a return where the map saw empty space: a thing that moved there.  So, with ``free_at``
(the map's free cells, before the reading), a track is *seen moving* (latched) once the running
share (weight :data:`EVIDENCE_SMOOTHING` per reading) of its returns whose cell, and the cell
``free_depth_m`` beyond it along the beam, the map held free (not the surface's own cells, which
range noise flips) reaches ``motion_evidence``; for a thing going away from the sensor, whose
returns come from inside where it was, the share of its returns of ``vacated_after_s`` ago that
the map now holds free (to the same depth) counts too.  Only a track seen moving can be moving;
one not seen moving keeps its returns out of the static map for ``unproven_flag_s`` from its
start and then lets them confirm static like any wall's, so that a wall's cells become static and
its clusters stop being tracked.

**Steady motion** (``motion_window_s`` > 0; the 3-D config).  The sonar's sparse beams graze round
solids' limbs and sloping seabeds, so a static surface there does return into voxels the map held
free.  Its cluster's centroid, though, jumps as beams enter and leave it, or moves with the sensor
(the footprint of the fan's edge on a seabed).  So seen moving also needs, at the same reading,
straight-line fits to the track's centroids over the last two windows to give agreeing velocities
(:func:`steady_velocity`), the latest unlike that of the track's point fixed in the sensor's frame
(:func:`sensor_frame_velocity`), for ``motion_agreeing_readings`` readings in a row.

Its output (:class:`TrackerOutput`): the confirmed moving tracks (speed above ``min_speed_mps``,
with hysteresis) as a :class:`uv_planning.tracks.TrackSet`, and per return whether it belongs to a
moving thing (a confirmed moving track, a tentative one not yet known to stand still, or a track
not seen moving in its first ``unproven_flag_s``), so that the map does not mark it as static
occupancy (no trail).  Everything is a function of the stamps
and returns given, so a replay rebuilds the same tracks.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from uv_common.config import setting
from uv_planning.tracks import Track, TrackSet

#: Mean depth behind the visible edge of the near side of a circle seen by beams spread evenly
#: across it, per unit radius (mean of √(1 − u²) over u in [−1, 1]): π/4; of a sphere (over the disc): 2/3.
NEAR_SIDE_DEPTH = {2: math.pi / 4.0, 3: 2.0 / 3.0}
#: A fitted circle is taken only when its radius is at most this times the returns' half extent (a
#: round thing seen from any side shows about half its circumference; a flat face fits a huge circle).
ROUND_RATIO = 1.25
UNGATED = 1e9                     # cost of a pair outside the gate
EVIDENCE_SMOOTHING = 0.3          # weight of a reading in a track's running motion evidence
#: What tells whether ``map`` points (k, 3) [m] lie in cells the map holds as free: (k,) bool.
FreeAt = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class TrackerConfig:
    """The tracker's parameters (distances [m], times [s], speeds [m/s])."""

    track_moving_obstacles: bool = setting(True, 'track returns the static map does not hold, publish '
                                           '/obstacles, and keep the moving ones out of the static map', read_only=True)
    cluster_distance_m: float = setting(0.5, 'returns closer than this are one cluster [m]', 0.01, 10.0)
    cluster_angle_deg: float = setting(0.0, 'and returns closer than this angle seen from the sensor (a sparse '
                                       'sensor\'s neighbouring beams far away) [deg]', 0.0, 45.0)
    min_points: int = setting(2, 'returns a cluster needs to be tracked', 1, 10000)
    max_size_m: float = setting(12.0, 'a cluster wider than this (a wall) is not tracked [m]', 0.1, 1000.0)
    max_static_fraction: float = setting(0.5, 'a cluster with more of its returns in static occupied cells '
                                         'is part of the static map, not tracked', 0.0, 1.0)
    gate_m: float = setting(1.5, 'a cluster farther than this from a track\'s prediction is not its '
                            'measurement [m]', 0.01, 100.0)
    confirm_hits: int = setting(4, 'readings that confirm a track', 1, 1000)
    max_coast_s: float = setting(2.0, 'a confirmed track unseen this long ends [s]', 0.0, 3600.0)
    tentative_coast_s: float = setting(0.5, 'a tentative track unseen this long ends [s]', 0.0, 3600.0)
    accel_noise_mps2: float = setting(0.3, 'process noise: white acceleration σ of the constant-velocity '
                                      'filter [m/s²]', 1e-4, 100.0)
    measurement_noise_m: float = setting(0.1, 'measurement noise σ of a cluster centre [m]', 1e-4, 100.0)
    initial_speed_sigma_mps: float = setting(1.0, 'σ of a new track\'s velocity [m/s]', 1e-3, 100.0)
    min_speed_mps: float = setting(0.15, 'a confirmed track faster than this (and than twice its speed σ) '
                                   'is moving; one below half of it stands still [m/s]', 0.0, 100.0)
    near_side_correction: bool = setting(False, 'measure a round cluster\'s centre by a circle (3-D: sphere) '
                                         'fit, not its centroid (which lies on the side the sensor sees)')
    fit_tolerance_m: float = setting(0.05, 'RMS residual up to which a circle (sphere) fit is the cluster\'s '
                                     'centre [m]', 0.0, 10.0)
    motion_evidence: float = setting(0.15, 'a track may be moving only once the running share of its returns '
                                     'that came into space the map held free (or of its old returns now '
                                     'vacated) reaches this; 0 = every track may', 0.0, 1.0)
    free_depth_m: float = setting(0.25, 'such a return\'s cell and the one this far beyond it along the beam '
                                  'were free (a surface\'s own cells and noise are not) [m]', 0.0, 10.0)
    vacated_after_s: float = setting(1.5, 'a track\'s returns this old count as vacated when the map now holds '
                                     'them (to free_depth_m) free [s]', 0.05, 60.0)
    unproven_flag_s: float = setting(3.0, 'a track not yet seen moving keeps its returns out of the static map '
                                     'this long from its start, then they confirm static like any wall\'s [s]',
                                     0.0, 600.0)
    motion_window_s: float = setting(0.0, 'and (3-D) once straight-line fits to its cluster centres over the last two '
                                     'windows this long give agreeing velocities (a static surface\'s centroid jumps '
                                     'and slides with the view); 0 = not asked [s]', 0.0, 10.0)
    motion_agreement: float = setting(0.5, 'the two windows\' velocities agree when they differ by less than this '
                                      'share of the faster plus motion_agreement_mps, and both exceed '
                                      'min_speed_mps', 0.0, 10.0)
    motion_agreement_mps: float = setting(0.1, 'the absolute part of that difference [m/s]', 0.0, 10.0)
    motion_agreeing_readings: int = setting(2, 'readings in a row whose windows agree', 1, 1000)
    sensor_motion_share: float = setting(0.3, 'and whose velocity differs from that of its point fixed in the '
                                         'sensor\'s frame (the footprint of the fan\'s edge on a seabed moves '
                                         'with the sensor) by more than this share of it plus motion_agreement_mps',
                                         0.0, 10.0)


def window_velocity(stamps_s: np.ndarray, centres_m: np.ndarray, t0_s: float, t1_s: float) -> np.ndarray | None:
    """The velocity [m/s] of the least-squares straight line through the centres (k, 3) [m] stamped
    (k,) [s] in [t0_s, t1_s]; None with fewer than 3 of them or spanning less than 0.6 of the window.
    """
    eps = 1e-9
    sel = (stamps_s >= t0_s - eps) & (stamps_s <= t1_s + eps)
    if np.count_nonzero(sel) < 3:
        return None
    t, c = stamps_s[sel], centres_m[sel]
    if t[-1] - t[0] < 0.6 * (t1_s - t0_s):
        return None
    dt = t - t.mean()
    return (dt @ (c - c.mean(axis=0))) / float(dt @ dt)


def steady_velocity(stamps_s: np.ndarray, centres_m: np.ndarray, t_s: float, window_s: float,
                    share: float, absolute_mps: float, min_speed_mps: float) -> np.ndarray | None:
    """The velocity [m/s] of the straight-line fit to the centres over [t − w, t] when it agrees
    with the fit over [t − 2w, t − w] (:func:`window_velocity`): they differ by less than ``share``
    of the faster plus ``absolute_mps`` [m/s], and both exceed ``min_speed_mps`` [m/s]; else None.
    A thing moving at constant velocity gives two equal fits; a static surface's centroid, jumping
    as beams enter and leave it and sliding with the view, seldom gives two.
    """
    v1 = window_velocity(stamps_s, centres_m, t_s - 2.0 * window_s, t_s - window_s)
    v2 = window_velocity(stamps_s, centres_m, t_s - window_s, t_s)
    if v1 is None or v2 is None:
        return None
    s1, s2 = float(np.linalg.norm(v1)), float(np.linalg.norm(v2))
    if min(s1, s2) > min_speed_mps and float(np.linalg.norm(v1 - v2)) < share * max(s1, s2) + absolute_mps:
        return v2
    return None


def sensor_frame_velocity(at_xyz: np.ndarray, sensor_xyz: np.ndarray, sensor_mps: np.ndarray,
                          yaw_rate_radps: float) -> np.ndarray:
    """The velocity [m/s] of the point ``at_xyz`` [m] fixed in the sensor's frame (the sensor at
    ``sensor_xyz`` [m] moving at ``sensor_mps`` [m/s], turning at ``yaw_rate_radps`` [rad/s] about
    z): where a sensor-fixed beam's return on a level seabed goes (the fan's edge there).
    """
    r = at_xyz - sensor_xyz
    return sensor_mps + yaw_rate_radps * np.array([-r[1], r[0], 0.0])


def cluster_points(points_xyz: np.ndarray, distance_m: float, ranges_m: np.ndarray | None = None,
                   angle_rad: float = 0.0) -> tuple[int, np.ndarray]:
    """Connected components of the points (n, 3) [m] whose pairs closer than ``distance_m`` [m] join
    (or, with ``ranges_m`` (n,) [m] from the sensor, than ``angle_rad`` times the nearer one's range:
    neighbouring beams of a sparse sensor far away): (count, label (n,) in 0 .. count − 1, numbered
    in order of each component's smallest index).  Compiled (:func:`_cluster_kernel`: the points
    binned in cubes of the largest joining distance, each pair judged once); points that are not
    all finite (or too many cubes to number) take the k-d tree's pairs and :func:`components`, as
    before session 10 (the same partition, ``test/test_tracker.py``).
    """
    n = len(points_xyz)
    if n == 0:
        return 0, np.zeros(0, np.int64)
    angle = angle_rad if ranges_m is not None and angle_rad > 0.0 else 0.0
    reach = distance_m if angle == 0.0 else max(distance_m, angle * float(np.max(ranges_m)))
    pts = np.asarray(points_xyz, np.float64)
    ranges = np.zeros(n) if angle == 0.0 else np.ascontiguousarray(ranges_m, np.float64)
    if pts.ndim == 2 and pts.shape[1] <= 3 and reach > 0.0 and np.isfinite(reach) and np.all(np.isfinite(pts)) \
            and np.all(np.isfinite(ranges)) and np.prod(np.ptp(pts, axis=0) / reach + 3.0) < 2.0 ** 52:
        if pts.shape[1] < 3:
            pts = np.hstack([pts, np.zeros((n, 3 - pts.shape[1]))])
        labels = _cluster_kernel(np.ascontiguousarray(pts), ranges, float(distance_m), float(angle), float(reach))
        return int(labels.max()) + 1, labels
    pairs = cKDTree(points_xyz).query_pairs(reach, output_type='ndarray')
    if reach > distance_m and len(pairs):
        d = np.linalg.norm(points_xyz[pairs[:, 0]] - points_xyz[pairs[:, 1]], axis=1)
        near = np.minimum(ranges_m[pairs[:, 0]], ranges_m[pairs[:, 1]])
        pairs = pairs[d <= np.maximum(distance_m, angle_rad * near)]
    return components(n, pairs)


@njit(cache=True)
def _find(parent: np.ndarray, i: int) -> int:
    """The root of ``i`` (path halving)."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def _cluster_kernel(pts: np.ndarray, ranges: np.ndarray, distance_m: float, angle_rad: float, reach_m: float
                    ) -> np.ndarray:
    """Labels (n,) of :func:`cluster_points`: two points join when their distance is at most
    max(``distance_m``, ``angle_rad`` × the nearer range) (``angle_rad`` 0: ``distance_m``); the
    points binned in cubes of side ``reach_m`` (the largest such distance), so each is compared with
    those of the 27 cubes around its own.
    """
    n = pts.shape[0]
    cell = np.empty((n, 3), np.int64)
    for i in range(n):
        for a in range(3):
            cell[i, a] = int(math.floor(pts[i, a] / reach_m))
    lo, span = cell[0].copy(), cell[0].copy()
    for i in range(1, n):
        for a in range(3):
            lo[a] = min(lo[a], cell[i, a])
            span[a] = max(span[a], cell[i, a])
    for a in range(3):
        span[a] = span[a] - lo[a] + 3                       # a margin cube on each side
    key = np.empty(n, np.int64)
    for i in range(n):
        key[i] = ((cell[i, 0] - lo[0] + 1) * span[1] + cell[i, 1] - lo[1] + 1) * span[2] + cell[i, 2] - lo[2] + 1
    order = np.argsort(key, kind='mergesort')
    sorted_keys = key[order]
    parent = np.arange(n)
    for i in range(n):
        for da in range(-1, 2):
            for db in range(-1, 2):
                for dc in range(-1, 2):
                    k = key[i] + (da * span[1] + db) * span[2] + dc
                    m = np.searchsorted(sorted_keys, k)
                    while m < n and sorted_keys[m] == k:
                        j = order[m]
                        m += 1
                        if j <= i:
                            continue
                        dx, dy, dz = pts[i, 0] - pts[j, 0], pts[i, 1] - pts[j, 1], pts[i, 2] - pts[j, 2]
                        d = math.sqrt(dx * dx + dy * dy + dz * dz)
                        limit = distance_m
                        if angle_rad > 0.0:
                            limit = max(distance_m, angle_rad * min(ranges[i], ranges[j]))
                        if d <= limit:
                            ri, rj = _find(parent, i), _find(parent, j)
                            if ri < rj:
                                parent[rj] = ri
                            elif rj < ri:
                                parent[ri] = rj
    labels = np.empty(n, np.int64)
    count = 0
    for i in range(n):                                  # a root is its component's smallest index
        r = _find(parent, i)
        if r == i:
            labels[i] = count
            count += 1
        else:
            labels[i] = labels[r]
    return labels


def components(n: int, pairs: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of ``n`` nodes joined by ``pairs`` (m, 2): (count, label (n,) numbered
    0 .. count − 1 in order of each component's smallest node).  Min-label hooking with pointer
    jumping, vectorised (a few passes for the clusters of a reading).
    """
    root = np.arange(n)
    i, j = pairs[:, 0], pairs[:, 1]
    while True:
        ri, rj = root[i], root[j]
        low = np.minimum(ri, rj)
        new = root.copy()
        np.minimum.at(new, ri, low)
        np.minimum.at(new, rj, low)
        while True:                                   # every node to its root
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, root):
            break
        root = new
    _, labels = np.unique(root, return_inverse=True)
    return int(labels.max()) + 1, labels.astype(np.int64)


@dataclass(frozen=True)
class Cluster:
    """One cluster of returns: their points (k, 3) [m] and indices, centroid [m], extent along x, y,
    z [m], the unit line of sight from the sensor to the centroid, and the circle (sphere) fitted
    to them (centre (3,) [m], radius [m]) or None.
    """

    points: np.ndarray
    members: np.ndarray
    centroid_m: np.ndarray
    size_m: np.ndarray
    sight: np.ndarray
    fit: tuple[np.ndarray, float] | None
    fresh: int = 0                  # returns that came into space the map held free (Tracker._free_deep)

    @property
    def centre_m(self) -> np.ndarray:
        """The best centre of the cluster alone: the fit's, else the centroid."""
        if self.fit is None:
            return self.centroid_m
        c = self.centroid_m.copy()
        c[:len(self.fit[0])] = self.fit[0]
        return c


def fit_circle(points: np.ndarray) -> tuple[np.ndarray, float, float] | None:
    """Least-squares circle (k, 2) or sphere (k, 3) through the points [m]: (centre, radius, RMS
    residual) [m], or None when the points do not fix one (collinear, too few).
    """
    k, d = points.shape
    if k < d + 2:
        return None
    shift = points.mean(axis=0)
    p = points - shift
    a = np.column_stack([2.0 * p, np.ones(k)])
    b = np.sum(p * p, axis=1)
    sol, _, rank, sv = np.linalg.lstsq(a, b, rcond=None)
    if rank < d + 1 or sv[-1] < 1e-6 * sv[0]:
        return None
    c = sol[:d]
    r2 = float(sol[d] + c @ c)
    if r2 <= 0.0:
        return None
    radius = math.sqrt(r2)
    resid = float(np.sqrt(np.mean((np.linalg.norm(p - c, axis=1) - radius) ** 2)))
    return c + shift, radius, resid


def round_fit(points_xyz: np.ndarray, sensor_xyz: np.ndarray, dims: int, max_radius_m: float,
              fit_tolerance_m: float) -> tuple[np.ndarray, float] | None:
    """The circle (``dims`` 2) or sphere (3) that fits one cluster's returns (k, 3) seen from
    ``sensor_xyz`` (3,) [m]: (centre (dims,), radius) [m] when it fits them (RMS residual within
    ``fit_tolerance_m``, radius at most ``max_radius_m`` and :data:`ROUND_RATIO` times the returns'
    half extent, centre beyond them as seen from the sensor), else None (a flat face, a corner).
    """
    fit = fit_circle(points_xyz[:, :dims])
    if fit is None:
        return None
    c, radius, resid = fit
    centroid = points_xyz[:, :dims].mean(axis=0)
    half_extent = 0.5 * float(np.max(np.ptp(points_xyz[:, :dims], axis=0)))
    if resid <= fit_tolerance_m and radius <= min(max_radius_m, ROUND_RATIO * half_extent) and \
            float(np.dot(c - centroid, centroid - sensor_xyz[:dims])) > 0:
        return c, radius
    return None


@dataclass
class _TrackState:
    """One track's filter and bookkeeping."""

    id: int
    x: np.ndarray                   # (6,) x, y, z [m], vx, vy, vz [m/s]
    p: np.ndarray                   # (6, 6) covariance
    stamp_s: float
    first_s: float
    last_seen_s: float
    hits: int = 1
    radius_m: float = 0.0
    size_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    moving: bool = False            # latched with hysteresis (TrackerConfig.min_speed_mps)
    was_moving: bool = False        # published as moving at least once
    history: deque = field(default_factory=deque)    # (stamp [s], its cluster's points) back to vacated_after_s
    evidence: float = 0.0           # running share of returns in free space or vacated (motion evidence)
    proven: bool = False            # seen moving (latched): seen_free and, with motion_window_s, moving steadily
    seen_free: bool = False         # the evidence reached motion_evidence once (latched)
    centres: deque = field(default_factory=deque)    # (stamp [s], cluster centroid (3,) [m]) back to 2 motion_window_s
    agreeing: int = 0               # readings in a row whose windows' velocities agreed (motion_window_s)
    roundness: float = 0.0          # running share of its clusters a circle (sphere) fitted
    round_radius_m: float = 0.0     # the fitted radius, running mean [m]


@dataclass(frozen=True)
class TrackerOutput:
    """One step's result: the confirmed moving tracks at the reading's stamp, and per return
    whether it is a moving thing's (not to be marked as static occupancy).
    """

    tracks: TrackSet
    moving: np.ndarray


_POSITION, _VELOCITY = np.arange(3), np.arange(3, 6)      # the state's halves (x, v)

class Tracker:
    """Clusters, associates and filters returns into tracks (module docstring)."""

    def __init__(self, config: TrackerConfig, dims: int = 2) -> None:
        self.config = config
        self.dims = dims
        self.tracks: list[_TrackState] = []
        self.next_id = 1
        self.last_s = -math.inf
        self.moving_started = 0         # tracks published as moving, since the start (a statistic)
        self._axes = np.diag([1.0, 1.0, 1.0 if dims == 3 else 0.0])
        self._sensor: deque = deque()   # (stamp [s], sensor position (3,) [m], yaw [rad] or None) of the last readings

    def configure(self, config: TrackerConfig) -> None:
        """New parameters (the tracks are kept)."""
        self.config = config

    # ---- the filter ----------------------------------------------------------------------------

    def _predict(self, tr: _TrackState, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The track's state and covariance predicted to ``t_s`` [s] (constant velocity)."""
        dt = max(t_s - tr.stamp_s, 0.0)
        f = np.eye(6)
        f[_POSITION, _VELOCITY] = dt
        g = np.array([[dt ** 4 / 4.0, dt ** 3 / 2.0], [dt ** 3 / 2.0, dt ** 2]]) * self.config.accel_noise_mps2 ** 2
        # white acceleration on each axis (not z in 2-D): the Kronecker product g ⊗ axes, written out
        qm = np.multiply.outer(g, self._axes).transpose(0, 2, 1, 3).reshape(6, 6)
        return f @ tr.x, f @ tr.p @ f.T + qm

    def _measure(self, tr: _TrackState, c: Cluster) -> tuple[np.ndarray, float]:
        """The track's measurement of the cluster: centre [m] and radius [m] about it.

        A round track (most of its clusters fitted a circle or sphere) is measured by the fit, or
        where this cluster fits none by its centroid moved away from the sensor by the near side's
        mean depth (:data:`NEAR_SIDE_DEPTH`) of the track's radius; another by the centroid.
        """
        a = 0.3
        tr.roundness = (1 - a) * tr.roundness + a * (c.fit is not None)
        if c.fit is not None:
            tr.round_radius_m = c.fit[1] if tr.round_radius_m == 0.0 else (1 - a) * tr.round_radius_m + a * c.fit[1]
        centre = c.centroid_m.copy()
        if self.config.near_side_correction and tr.roundness > 0.5:
            if c.fit is not None:
                centre[:self.dims] = c.fit[0]
            else:
                centre += NEAR_SIDE_DEPTH[self.dims] * tr.round_radius_m * c.sight
        d = c.points - centre
        return centre, float(np.max(np.linalg.norm(d[:, :self.dims], axis=1)))

    def _update(self, tr: _TrackState, t_s: float, c: Cluster) -> None:
        """Predict to ``t_s`` and correct with the cluster's measurement."""
        x, p = self._predict(tr, t_s)
        centre, radius = self._measure(tr, c)
        r = self.config.measurement_noise_m ** 2
        s = p[:3, :3] + r * np.eye(3)
        k = p[:, :3] @ np.linalg.inv(s)
        x = x + k @ (centre - x[:3])
        p = (np.eye(6) - k[:, :3] @ np.eye(3, 6)) @ p
        tr.x, tr.p = x, 0.5 * (p + p.T)
        if self.dims == 2:
            tr.x[2], tr.x[5] = centre[2], 0.0
        tr.stamp_s = tr.last_seen_s = t_s
        tr.hits += 1
        a = 0.3                                     # radius and size: smoothed (their view changes)
        tr.radius_m = (1 - a) * tr.radius_m + a * radius if tr.hits > 2 else max(tr.radius_m, radius)
        tr.size_m = (1 - a) * tr.size_m + a * c.size_m

    def _new_track(self, t_s: float, c: Cluster) -> _TrackState:
        cfg = self.config
        p = np.diag([cfg.measurement_noise_m ** 2] * 3 + [cfg.initial_speed_sigma_mps ** 2] * 3)
        if self.dims == 2:
            p[5, 5] = 0.0
        tr = _TrackState(self.next_id, np.zeros(6), p, t_s, t_s, t_s, size_m=c.size_m.copy(),
                         roundness=1.0 if c.fit is not None else 0.0)
        tr.x[:3], tr.radius_m = self._measure(tr, c)
        self.next_id += 1
        return tr

    def _speed_state(self, tr: _TrackState) -> bool:
        """Whether a confirmed track is moving now (speed above the threshold and twice its σ; once
        moving, until its speed drops below half the threshold).
        """
        cfg = self.config
        speed = float(np.linalg.norm(tr.x[3:]))
        if tr.hits < cfg.confirm_hits or not tr.proven:
            return False
        if tr.moving:
            return speed >= 0.5 * cfg.min_speed_mps
        sigma = math.sqrt(max(float(np.trace(tr.p[3:, 3:])), 0.0))
        return speed > cfg.min_speed_mps and speed > 2.0 * sigma

    # ---- one reading ---------------------------------------------------------------------------

    def clusters(self, points_xyz: np.ndarray, static: np.ndarray, sensor_xyz: np.ndarray,
                 fresh: np.ndarray | None = None) -> list[Cluster]:
        """The trackable clusters of a reading's returns (module docstring, steps 1 and 2);
        ``fresh`` (n,): whether each return came into space the map held free (None: all did).
        """
        cfg = self.config
        ranges = np.linalg.norm(points_xyz - sensor_xyz, axis=1)
        count, labels = cluster_points(points_xyz, cfg.cluster_distance_m, ranges, math.radians(cfg.cluster_angle_deg))
        out = []
        if count == 0:
            return out
        order = np.argsort(labels, kind='stable')
        bounds = np.searchsorted(labels[order], np.arange(count + 1))
        for k in range(count):
            idx = order[bounds[k]:bounds[k + 1]]
            free = idx[~static[idx]]
            if len(free) < cfg.min_points or len(free) < (1.0 - cfg.max_static_fraction) * len(idx):
                continue
            pts = points_xyz[idx]
            size = np.ptp(pts, axis=0)
            if float(np.max(size)) > cfg.max_size_m:
                continue
            centroid = pts.mean(axis=0)
            sight = centroid - sensor_xyz
            if self.dims == 2:
                sight[2] = 0.0
            sight /= max(float(np.linalg.norm(sight)), 1e-9)
            fit = round_fit(pts, sensor_xyz, self.dims, 0.5 * cfg.max_size_m, cfg.fit_tolerance_m) \
                if cfg.near_side_correction else None
            n_fresh = len(idx) if fresh is None else int(np.count_nonzero(fresh[idx]))
            out.append(Cluster(pts, free, centroid, size, sight, fit, n_fresh))
        return out

    def _sensor_motion(self) -> tuple[np.ndarray, float]:
        """The sensor's velocity [m/s] and yaw rate [rad/s] over its last ``motion_window_s``."""
        if len(self._sensor) < 2 or self._sensor[-1][0] <= self._sensor[0][0]:
            return np.zeros(3), 0.0
        (t0, p0, y0), (t1, p1, y1) = self._sensor[0], self._sensor[-1]
        dt = t1 - t0
        turn = 0.0 if y0 is None or y1 is None else math.remainder(y1 - y0, math.tau)
        return (p1 - p0) / dt, turn / dt

    def step(self, points_xyz: np.ndarray, static: np.ndarray, sensor_xyz: np.ndarray,
             t_s: float, free_at: FreeAt | None = None, sensor_yaw_rad: float | None = None) -> TrackerOutput:
        """One reading: returns (n, 3) [m] in ``map``, ``static`` (n,) whether each is in a confirmed
        static occupied cell, the sensor's position (3,) [m], the stamp [s]; ``free_at``: whether
        ``map`` points lie in cells the map holds as free, before this reading (the motion evidence;
        None: every track counts as seen moving); ``sensor_yaw_rad``: the sensor's yaw [rad] (its
        turn rate, for ``motion_window_s``; None: not turning).  A reading older than the last one only reads the
        tracks (no filter runs backwards).
        """
        cfg = self.config
        pts = np.asarray(points_xyz, float).reshape(-1, 3)
        static = np.asarray(static, bool).reshape(-1)
        moving = np.zeros(len(pts), bool)
        if t_s < self.last_s:
            return TrackerOutput(self.track_set(self.last_s), moving)
        self.last_s = t_s
        sensor = np.asarray(sensor_xyz, float).reshape(3)
        self._sensor.append((t_s, sensor, sensor_yaw_rad))
        while len(self._sensor) > 2 and t_s - self._sensor[1][0] >= cfg.motion_window_s:
            self._sensor.popleft()
        fresh = None if free_at is None else self._free_deep(pts, sensor, free_at)
        found = self.clusters(pts, static, sensor, fresh)
        # association: Hungarian on distance to each track's prediction, gated
        assigned: dict[int, int] = {}
        if self.tracks and found:
            cost = np.full((len(self.tracks), len(found)), UNGATED)
            centres = np.array([c.centre_m for c in found])
            for i, tr in enumerate(self.tracks):
                x, p = self._predict(tr, t_s)
                d = centres - x[:3]
                if self.dims == 2:
                    d[:, 2] = 0.0
                dist = np.linalg.norm(d, axis=1)
                gate = cfg.gate_m + 2.0 * math.sqrt(max(float(np.trace(p[:3, :3])), 0.0)) + tr.radius_m
                cost[i] = np.where(dist <= gate, dist, UNGATED)
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols):
                if cost[r, c] < UNGATED:
                    assigned[int(c)] = int(r)
        for j, c in enumerate(found):
            i = assigned.get(j)
            if i is None:
                self.tracks.append(self._new_track(t_s, c))
                tr = self.tracks[-1]
            else:
                tr = self.tracks[i]
                self._update(tr, t_s, c)
            self._evidence(tr, c, t_s, sensor, free_at)
            tr.moving = self._speed_state(tr)
            if tr.moving and not tr.was_moving:
                tr.was_moving = True
                self.moving_started += 1
            if tr.moving or tr.hits < cfg.confirm_hits or (not tr.proven and t_s - tr.first_s < cfg.unproven_flag_s):
                moving[c.members] = True
        self.tracks = [tr for tr in self.tracks if t_s - tr.last_seen_s <=
                       (cfg.max_coast_s if tr.hits >= cfg.confirm_hits else cfg.tentative_coast_s)]
        return TrackerOutput(self.track_set(t_s), moving)

    def _free_deep(self, points_xyz: np.ndarray, sensor_xyz: np.ndarray, free_at: FreeAt) -> np.ndarray:
        """Whether each point (k, 3) [m] and the point ``free_depth_m`` beyond it along the line from
        the sensor lie in cells the map holds as free (module docstring, "Motion evidence").
        """
        u = points_xyz - sensor_xyz
        if self.dims == 2:
            u[:, 2] = 0.0
        u /= np.maximum(np.linalg.norm(u, axis=1), 1e-9)[:, None]
        deep = points_xyz + self.config.free_depth_m * u
        return np.asarray(free_at(points_xyz), bool) & np.asarray(free_at(deep), bool)

    def _evidence(self, tr: _TrackState, c: Cluster, t_s: float, sensor_xyz: np.ndarray,
                  free_at: FreeAt | None) -> None:
        """Update the track's motion evidence with its cluster of this reading (module docstring)."""
        cfg = self.config
        tr.history.append((t_s, c.points))
        while len(tr.history) > 1 and t_s - tr.history[1][0] >= cfg.vacated_after_s:
            tr.history.popleft()
        if free_at is None or cfg.motion_evidence <= 0.0:
            tr.proven = True
            return
        share = c.fresh / max(len(c.points), 1)
        then_s, then = tr.history[0]
        if t_s - then_s >= cfg.vacated_after_s:
            share = max(share, float(np.mean(self._free_deep(then, sensor_xyz, free_at))))
        tr.evidence = (1.0 - EVIDENCE_SMOOTHING) * tr.evidence + EVIDENCE_SMOOTHING * share
        tr.seen_free = tr.seen_free or tr.evidence >= cfg.motion_evidence
        steady = self._moves_steadily(tr, c, t_s, sensor_xyz)
        tr.proven = tr.proven or (tr.seen_free and steady)

    def _moves_steadily(self, tr: _TrackState, c: Cluster, t_s: float, sensor_xyz: np.ndarray) -> bool:
        """Whether the track's centres of the last two ``motion_window_s`` windows gave agreeing
        velocities (:func:`steady_velocity`) unlike the sensor frame's there
        (:func:`sensor_frame_velocity`) for ``motion_agreeing_readings`` readings in a row (always,
        with ``motion_window_s`` 0).
        """
        cfg = self.config
        if cfg.motion_window_s <= 0.0:
            return True
        tr.centres.append((t_s, c.centroid_m))
        while t_s - tr.centres[0][0] > 2.0 * cfg.motion_window_s + 1e-9:
            tr.centres.popleft()
        stamps = np.array([s for s, _ in tr.centres])
        centres = np.array([p for _, p in tr.centres])
        v = steady_velocity(stamps, centres, t_s, cfg.motion_window_s, cfg.motion_agreement,
                            cfg.motion_agreement_mps, cfg.min_speed_mps)
        agree = False
        if v is not None:
            frame = sensor_frame_velocity(c.centroid_m, sensor_xyz, *self._sensor_motion())
            agree = float(np.linalg.norm(v - frame)) > (cfg.sensor_motion_share * float(np.linalg.norm(frame))
                                                       + cfg.motion_agreement_mps)
        tr.agreeing = tr.agreeing + 1 if agree else 0
        return tr.agreeing >= cfg.motion_agreeing_readings

    def track_set(self, t_s: float) -> TrackSet:
        """The confirmed moving tracks predicted to ``t_s`` [s]."""
        out = []
        for tr in self.tracks:
            if not tr.moving:
                continue
            x, p = self._predict(tr, t_s)
            out.append(Track(id=tr.id, stamp_s=t_s, position_m=tuple(map(float, x[:3])),
                             velocity_mps=tuple(map(float, x[3:])), radius_m=float(tr.radius_m),
                             size_m=tuple(map(float, tr.size_m)),
                             position_cov=tuple(map(float, p[:3, :3].ravel())),
                             velocity_cov=tuple(map(float, p[3:, 3:].ravel())), hits=tr.hits))
        return TrackSet.of(t_s, out)
