"""The mapping pipeline, one for 2-D and 3-D, as a plain object (no rclpy): :class:`Mapper`.

The mapper node (:mod:`uv_planning.mapper_node`) and the replay (:mod:`uv_sim.tools.replay`) feed it
odometry and sensor readings as arrays and stamps, and it returns typed outputs
(:class:`MapperOutput`), as :class:`uv_planning.navigator.Navigator` does for the planner:

1. **stamp queue**: a reading waits until odometry has caught up with its stamp (at most
   ``MAX_PENDING`` readings and ``MAX_PENDING_BYTES`` wait, the oldest dropped first; one stamped
   more than ``max_scan_lead_s`` ahead of the odometry is dropped, not waited for);
2. **pose at the stamp through the mount**: the vehicle's pose interpolated at the stamp
   (:class:`uv_common.frames.PoseHistory`; none within ``pose_tolerance_s``: dropped),
   composed with the mount of the reading's frame in ``base_link`` (:class:`MountTable`);
3. **map update**: the map integrates the reading; the cell entries of the odometry up to the
   stamp are counted first;
4. **tracks** (when ``track_moving_obstacles``): before the map update, the reading's returns in
   ``map`` and whether each is in a static occupied cell go to the :class:`uv_planning.tracker.Tracker`;
   the returns it says are a moving thing's are integrated as free space up to them, not marked;
   its confirmed moving tracks are published after every reading (``MapperOutput.tracks``);
5. **costmap layer and publish schedule**: after every reading that changes the occupancy (a new
   obstacle reaches the planner within one reading) and otherwise after the reading whose stamp is
   at least ``1 / publish_rate_hz`` after the last publication, the map's layers are published,
   stamped with that reading's stamp.

Everything is keyed to stamps, not arrival order, so replaying a bag's readings and ``/odom``
rebuilds the same maps.  The map behind the pipeline is a :class:`SensorMap`: the 2-D log-odds
grid from scans (:class:`uv_planning.mapping.OccupancyMapper`) or the 3-D log-odds voxels from
clouds (:class:`uv_planning.voxel.LogOddsVoxelMap`), chosen once, by :func:`make_mapper`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from uv_common.config import Param, from_values, param_rows, setting
from uv_common.frames import Mount, MountTable, Pose, PoseHistory
from uv_common.odometry import OdomSample
from uv_common.stamp_sync import StampGuard, StampQueue
from uv_planning.grid import GridSpec, coarse_step_problem, grid_size_problem, rolling_grid
from uv_planning.mapping import MapLayers, MapperConfig, OccupancyMapper
from uv_planning.tracker import Tracker, TrackerConfig
from uv_planning.tracks import TrackSet
from uv_planning.voxel import LogOddsVoxelMap, VoxelGridConfig

MAX_PENDING = 50              # readings waiting for odometry (5 s of 10 Hz scans)
MAX_PENDING_BYTES = 256 * 2**20   # their arrays at most this big [bytes] (50 clouds of 5 MB)
MAX_PENDING_ODOM = 10_000     # odometry samples waiting for a reading before they are counted anyway
BASE_FRAME = 'base_link'
UPDATE_MS_KEPT = 100          # update times kept for the statistics


@dataclass(frozen=True)
class PipelineConfig:
    """The pipeline's schedule and waits (times in seconds, rates in hertz)."""

    publish_rate_hz: float = setting(2.0, '/map and /costmap at least this often (of scan time), and after '
                                     'every scan that changes the occupancy [Hz]', 0.01, 100.0)
    max_scan_lead_s: float = setting(2.0, 'a scan stamped further ahead of the odometry is dropped, not '
                                     'waited for [s]', 0.0, 3600.0)
    max_odom_jump_s: float = setting(5.0, 'an /odom stamp further ahead of the last one is dropped unless '
                                     'the next confirms it; time going back resets the history [s]', 0.01, 1e6)
    pose_tolerance_s: float = setting(0.2, 'a scan without odometry this close to its stamp is dropped '
                                      '[s]', 0.0, 10.0)


class Reading(Protocol):
    """A validated sensor reading (:class:`uv_planning.mapping.Scan`, :class:`uv_planning.voxel.Cloud`)."""

    frame_id: str
    stamp: tuple[int, int]

    @property
    def beam_count(self) -> int:
        """Beams (scan) or points (cloud) of the reading: the length of per-beam flags."""


class SensorMap(Protocol):
    """The map behind the pipeline (2-D grid or 3-D voxels): what :class:`Mapper` asks of it."""

    @property
    def grid(self) -> GridSpec:
        """The grid of the published ``/map`` and ``/costmap``."""

    def configure(self, config: MapperConfig) -> None:
        """Take new parameters."""

    def sensor_mount(self, mount: Mount) -> Any:
        """What :meth:`integrate` takes of a frame's mount, or a string saying why it cannot."""

    def integrate(self, reading: Any, pose: Pose, mount: Any, t_s: float, moving: np.ndarray | None = None) -> bool:
        """Integrate a reading taken at the vehicle's ``pose`` at its stamp ``t_s`` [s] (the
        transient cells decay to it first: stamps only, never wall time); ``moving`` (bool per
        beam/point, indexed as :meth:`returns_xyz`' index; None: all False): returns the tracker
        flags as moving, whose beams clear on their way but whose ends are never static occupancy
        (they add ``log_odds_hit_moving`` and stay transient).  True when the occupancy changed.
        """

    def returns_xyz(self, reading: Any, pose: Pose, mount: Any) -> tuple[np.ndarray, np.ndarray]:
        """The reading's returns that mark (hits within range): their ``map`` points (n, 3) [m] (ENU,
        z up; z = 0 in 2-D) and the index (n,) of each into the reading's beams (2-D: the scan's beam
        index; 3-D: the cloud's point index).
        """

    def static_occupied(self, points_xyz: np.ndarray) -> np.ndarray:
        """True (n,) where a ``map`` point (n, 3) [m] lies in a cell the map holds as confirmed
        static occupied (hit, unflagged, over ``static_confirm_s``; it does not decay).
        """

    def observed_free(self, points_xyz: np.ndarray) -> np.ndarray:
        """True (n,) where a ``map`` point (n, 3) [m] lies in a cell the map holds as free (beams
        passed it): a return there is a thing that moved into space seen empty.
        """

    def update_pose(self, x_m: float, y_m: float) -> bool:
        """Count an entry of the vehicle at (x, y) [m]; True when a count changed."""

    def layers(self, pose: Pose, occupancy: bool) -> MapLayers:
        """The published layers with the vehicle at ``pose`` (the occupancy only if asked for)."""


@dataclass(frozen=True)
class Publication:
    """Layers to publish now, stamped ``stamp`` (sec, nanosec) = ``stamp_s`` [s]."""

    stamp: tuple[int, int]
    stamp_s: float
    layers: MapLayers


@dataclass(frozen=True)
class TrackPublication:
    """Tracks to publish now (``/obstacles``), of the reading stamped ``stamp`` (sec, nanosec)."""

    stamp: tuple[int, int]
    tracks: TrackSet


@dataclass
class MapperOutput:
    """What one call gave: readings integrated (their stamps (sec, nanosec) and frames), drop
    reasons (one per dropped reading), odometry problems (for a warning), publications in order.
    """

    integrated: list[tuple[tuple[int, int], str]] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    odometry: list[str] = field(default_factory=list)
    publications: list[Publication] = field(default_factory=list)
    trimmed: list[str] = field(default_factory=list)     # readings kept without their unusable points
    tracks: list[TrackPublication] = field(default_factory=list)   # one per integrated reading, tracking on

    def extend(self, other: MapperOutput) -> None:
        """Append another call's output."""
        self.integrated += other.integrated
        self.dropped += other.dropped
        self.odometry += other.odometry
        self.publications += other.publications
        self.trimmed += other.trimmed
        self.tracks += other.tracks


def reading_bytes(reading: Any) -> int:
    """The size of a reading's arrays [bytes] (what it holds while it waits)."""
    return sum(v.nbytes for v in vars(reading).values() if isinstance(v, np.ndarray))


def stamp_s(stamp: tuple[int, int]) -> float:
    """Seconds of a (sec, nanosec) stamp, as :func:`uv_common.ros.stamp_to_sec` computes them."""
    return stamp[0] + stamp[1] * 1e-9


class Mapper:
    """The mapping pipeline (module docstring) around one :class:`SensorMap`."""

    def __init__(self, sensor_map: SensorMap, config: PipelineConfig, mounts: MountTable,
                 tracker: Tracker | None = None) -> None:
        self.map = sensor_map
        self.tracker = tracker                         # None: tracking off (every return is static)
        self.config = config
        self.mounts = mounts
        self.poses = PoseHistory()
        self.odom_stamps = StampGuard(config.max_odom_jump_s)
        self.pending: StampQueue[Reading] = StampQueue(MAX_PENDING, config.max_scan_lead_s,
                                                       MAX_PENDING_BYTES, reading_bytes)
        self.pending_visits: deque[tuple[float, float, float]] = deque()   # (t, x, y) not counted yet
        self.last_publish_s = -math.inf
        self.sensor_mounts: dict[str, Any] = {}        # frame → its map's mount, or why none (cached)
        self.integrated = 0
        self.dropped = 0               # readings dropped, for any reason (the overload ones too)
        self.dropped_overload = 0      # of those: lost to load (the middleware's history overflowed)
        self.dropped_points = 0        # non-finite points taken out of readings that were kept
        self.update_ms: list[float] = []
        self.track_ms: list[float] = []                # tracker steps [ms], the last UPDATE_MS_KEPT
        self.want_occupancy = False                    # whether publications carry the occupancy

    # ---- configuration -------------------------------------------------------------------------

    def configure(self, config: PipelineConfig, map_config: MapperConfig,
                  tracker_config: TrackerConfig | None = None) -> None:
        """New parameters for the pipeline, its map and its tracker (the queue, histories and tracks
        are kept).
        """
        self.config = config
        self.pending.max_wait_s = config.max_scan_lead_s
        self.odom_stamps.max_jump_s = config.max_odom_jump_s
        self.map.configure(map_config)
        if self.tracker is not None and tracker_config is not None:
            self.tracker.configure(tracker_config)

    def add_mount(self, mount: Mount) -> bool:
        """A static transform (from ``/tf_static``); True when it changed a mount."""
        changed = self.mounts.add(mount)
        if changed:
            self.sensor_mounts.clear()
        return changed

    def sensor_mount(self, frame: str) -> Any:
        """The map's mount of readings taken in ``frame``, or why there is none (cached)."""
        got = self.sensor_mounts.get(frame)
        if got is None:
            mount = self.mounts.lookup(frame)
            got = (f'frame "{frame}" has no mount in {BASE_FRAME}: not on /tf_static and not the sensor '
                   'frame of the parameters') if mount is None else self.map.sensor_mount(mount)
            self.sensor_mounts[frame] = got
        return got

    # ---- inputs --------------------------------------------------------------------------------

    def take_odometry(self, t_s: float, pose: Pose) -> MapperOutput:
        """A validated odometry sample stamped ``t_s`` [s]: the pose history, and the readings it
        has caught up with.
        """
        out = MapperOutput()
        jump = self.odom_stamps.check(t_s)
        if jump == StampGuard.DROP:
            out.odometry.append(f'stamp {t_s:.3f} s jumps ahead of the last {self.odom_stamps.last_s:.3f} s')
            return out
        if jump == StampGuard.RESET:
            out.odometry.append(f'time moved to {t_s:.3f} s: pose history and queued readings reset')
            self.poses = PoseHistory()
            self.pending.clear()
            self.pending_visits.clear()
        self.poses.add(t_s, pose)
        self.pending_visits.append((t_s, pose.x, pose.y))
        if len(self.pending_visits) > MAX_PENDING_ODOM:          # no readings for a long time
            self.count_visits_until(self.pending_visits[-1][0] - 1.0)
        self._release(t_s, out)
        return out

    def take_reading(self, reading: Reading) -> MapperOutput:
        """A validated reading: dropped at once when its frame has no usable mount, else queued
        until odometry reaches its stamp.
        """
        out = MapperOutput()
        trimmed = getattr(reading, 'dropped_points', 0)
        if trimmed:
            self.dropped_points += trimmed
            out.trimmed.append(f'{trimmed} non-finite points left out')
        mount = self.sensor_mount(reading.frame_id)
        if isinstance(mount, str):
            self._drop(mount, out)
            return out
        for _ in self.pending.push_all(stamp_s(reading.stamp), reading):
            self._drop('no odometry up to its stamp', out)
        self._release(self.poses.latest_s, out)
        return out

    def drop(self, reason: str) -> MapperOutput:
        """Count a reading the caller could not read (it gives the reason)."""
        out = MapperOutput()
        self._drop(reason, out)
        return out

    def lost(self, count: int, reason: str) -> MapperOutput:
        """Count ``count`` readings the node never got (``reason``: where they were lost); one
        reason line for them all.
        """
        out = MapperOutput()
        if count > 0:
            self.dropped += count
            self.dropped_overload += count
            out.dropped.append(f'{count} lost: {reason}')
        return out

    # ---- the pipeline --------------------------------------------------------------------------

    def _drop(self, reason: str, out: MapperOutput) -> None:
        self.dropped += 1
        out.dropped.append(reason)

    def _release(self, latest_s: float | None, out: MapperOutput) -> None:
        """Integrate the queued readings odometry up to ``latest_s`` [s] has caught up with."""
        for t_s, reading, caught_up in self.pending.pop_ready(latest_s):
            if caught_up:
                self._integrate(reading, t_s, out)
            else:
                self._drop(f'stamped {t_s - latest_s:.3g} s after the newest odometry', out)

    def count_visits_until(self, t_s: float) -> None:
        """Count the cell entries of the odometry stamped up to ``t_s`` [s]."""
        while self.pending_visits and self.pending_visits[0][0] <= t_s:
            _, x, y = self.pending_visits.popleft()
            self.map.update_pose(x, y)

    def _integrate(self, reading: Reading, t_s: float, out: MapperOutput) -> None:
        """Integrate a reading at the pose interpolated at its stamp ``t_s`` [s]; publish if due."""
        pose = self.poses.at(t_s, self.config.pose_tolerance_s)
        if pose is None:
            self._drop('no odometry near its stamp', out)
            return
        mount = self.sensor_mount(reading.frame_id)
        if isinstance(mount, str):                         # its mount changed while it waited
            self._drop(mount, out)
            return
        moving = None
        if self.tracker is not None:
            t0 = time.perf_counter()
            points, index = self.map.returns_xyz(reading, pose, mount)
            step = self.tracker.step(points, self.map.static_occupied(points), pose.position, t_s,
                                     self.map.observed_free, pose.yaw)
            moving = np.zeros(reading.beam_count, bool)
            moving[index[step.moving]] = True
            out.tracks.append(TrackPublication(reading.stamp, step.tracks))
            self.track_ms = (self.track_ms + [(time.perf_counter() - t0) * 1e3])[-UPDATE_MS_KEPT:]
        t0 = time.perf_counter()
        self.count_visits_until(t_s)
        changed = self.map.integrate(reading, pose, mount, t_s, moving)
        self.update_ms = (self.update_ms + [(time.perf_counter() - t0) * 1e3])[-UPDATE_MS_KEPT:]
        self.integrated += 1
        out.integrated.append((reading.stamp, reading.frame_id))
        # 1 ms of slack so that a 10 Hz reading lands on a 2 Hz schedule despite stamp rounding.
        if changed or t_s - self.last_publish_s >= 1.0 / self.config.publish_rate_hz - 1e-3:
            self.last_publish_s = t_s
            out.publications.append(Publication(reading.stamp, t_s, self.map.layers(pose, self.want_occupancy)))

    # ---- statistics ----------------------------------------------------------------------------

    def update_ms_stats(self) -> tuple[float, float]:
        """(median, max) [ms] of the recent map updates (0 before the first)."""
        ms = self.update_ms
        return (float(np.median(ms)), max(ms)) if ms else (0.0, 0.0)

    @property
    def track_count(self) -> int:
        """Confirmed moving tracks now (0 with tracking off)."""
        return 0 if self.tracker is None else len(self.tracker.track_set(self.tracker.last_s))


# ---- assembly: the one place the map is chosen ---------------------------------------------------

#: The values of ``mode``: which map the pipeline holds.
MODES = ('2d', '3d')


def make_mapper(values: Mapping[str, Any], mounts: MountTable) -> Mapper:
    """The pipeline with the map ``values['mode']`` names (parameter values by name: the
    :class:`MapperConfig`, :class:`PipelineConfig` and :class:`VoxelGridConfig` fields).
    """
    geometry = from_values(VoxelGridConfig, values)
    config = from_values(MapperConfig, values)
    dims = 3 if values['mode'] == '3d' else 2
    if dims == 3:
        sensor_map: SensorMap = LogOddsVoxelMap(geometry.voxels(), config, geometry.window())
    else:
        world = geometry.grid()
        sensor_map = OccupancyMapper(world, config, rolling_grid(world, geometry.window_size_m,
                                                                 geometry.coarse_resolution_m))
    tracking = from_values(TrackerConfig, values)
    tracker = Tracker(tracking, dims) if tracking.track_moving_obstacles else None
    return Mapper(sensor_map, from_values(PipelineConfig, values), mounts, tracker)


# ---- the mapper node's parameters (rows made from the config classes, their one home) ----

PARAMS = [
    *param_rows(VoxelGridConfig, skip=('depth_max_m',)),
    *param_rows(MapperConfig),
    *param_rows(PipelineConfig),
    *param_rows(TrackerConfig),
    Param('mode', '2d', '2d: the grid from /scan; 3d: the voxel map from /sonar/points, /voxel_map, and '
             '/map and /costmap as the layer at the vehicle\'s depth', choices=MODES, read_only=True),
    *param_rows(VoxelGridConfig, skip=('resolution_m', 'x_min', 'y_min', 'x_max', 'y_max', 'window_size_m',
                                         'coarse_resolution_m')),
    Param('sonar_range_max_m', 20.0, '3-D: returns farther than this clear up to it and mark nothing [m]',
             0.1, 1000.0),
    Param('radar_frame', 'radar_link', 'the frame radar_mount_xyz/rpy place in base_link, used '
             'while /tf_static gives no mount for it', read_only=True),
    Param('radar_mount_xyz', [0.0, 0.0, 0.0], 'radar_frame in base_link without /tf_static: '
             'offsets x, y, z [m]', read_only=True),
    Param('radar_mount_rpy', [0.0, 0.0, 0.0], 'radar_frame in base_link without /tf_static: '
             'roll, pitch, yaw [rad] (Rz Ry Rx, as tf2 setRPY)', read_only=True),
]

CONSTRAINTS = [
    lambda p: None if p['x_min'] < p['x_max'] and p['y_min'] < p['y_max'] else
    f'bounds x [{p["x_min"]:g}, {p["x_max"]:g}], y [{p["y_min"]:g}, {p["y_max"]:g}] are empty',
    lambda p: None if p['log_odds_min'] < p['log_odds_max'] else
    f'log_odds_min {p["log_odds_min"]:g} must be below log_odds_max {p["log_odds_max"]:g}',
    lambda p: None if p['log_odds_min'] <= p['free_threshold'] < p['occupied_threshold'] <= p['log_odds_max']
    else 'want log_odds_min <= free_threshold < occupied_threshold <= log_odds_max',
    lambda p: grid_size_problem(*window_bounds(p), p['resolution_m']),
    lambda p: coarse_step_problem(p['resolution_m'], p['coarse_resolution_m']),
    lambda p: None if p['radar_frame'] != BASE_FRAME or not any(p['radar_mount_xyz'] + p['radar_mount_rpy'])
    else f'radar_frame {BASE_FRAME} is the vehicle itself: its mount is the identity, not '
         f'{p["radar_mount_xyz"]} / {p["radar_mount_rpy"]}',
]


def window_bounds(p: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """The bounds [m] of the grid the map holds: the scene's, or (a rolling window) a window of
    ``window_size_m`` within them (what :func:`~uv_planning.grid.grid_size_problem` must judge).
    """
    b = (p['x_min'], p['y_min'], p['x_max'], p['y_max'])
    side = p['window_size_m']
    if side <= 0.0:                       # 3-D: the voxel window (its layer is /map's and /costmap's grid)
        return b
    return b[0], b[1], min(b[2], b[0] + side), min(b[3], b[1] + side)


def odometry_pose(o: OdomSample) -> Pose:
    """The pose history's sample of a validated odometry message."""
    return Pose(o.x, o.y, o.yaw, o.z, o.quaternion)
