"""``mapper``: occupancy grid and costmap from the radar.

Subscribes ``/scan`` (sensor-data QoS), ``/odom`` and ``/tf_static`` (transient local, as tf2's
static listener); publishes ``/map`` and ``/costmap`` (transient local) and ``/diagnostics``.

A scan is integrated from the pose of its sensor: the vehicle's pose from ``/odom`` composed with
the mount of the scan's frame in ``base_link``.  Mounts come from ``/tf_static`` (chains of static
transforms are followed); where it gives none, ``radar_frame`` has the mount of the parameters
``radar_mount_xyz`` / ``radar_mount_rpy``; ``base_link`` is the identity.  A scan in a frame with no
mount, or whose mount tilts the fan out of the horizontal, is dropped with a warning naming the frame.

Everything is keyed to message stamps, not to arrival order or timers, so that replaying a bag's
``/scan`` and ``/odom`` rebuilds the same grids: a scan waits until odometry has caught up with
its stamp and is integrated at the pose interpolated there; cell entries are counted from the
odometry up to that stamp; the grids are published after every scan that changes the occupancy
(a new obstacle reaches the planner within one scan) and otherwise after the scan whose stamp is
at least ``1 / publish_rate_hz`` after the last publication, stamped with that scan's stamp.
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from uv_common import ros as rc
from uv_common.frames import Mount, MountError, MountTable, PlanarMount
from uv_common.stamp_sync import StampGuard, StampQueue
from uv_planning.conversions import grid_bytes, grid_to_msg
from uv_planning.grid import GridSpec, grid_size_problem
from uv_planning.kernels import warm_kernels
from uv_planning.mapping import MapperConfig, OccupancyMapper, PoseHistory
from uv_planning.voxel_mapping_node import VoxelMapping

MAX_PENDING_SCANS = 50        # scans waiting for odometry (5 s at 10 Hz)
MAX_PENDING_ODOM = 10_000     # odometry samples waiting for a scan before they are counted anyway
MAX_RADAR_TILT_RAD = math.radians(1.0)   # a 2-D scan's fan may be this far out of level
BASE_FRAME = 'base_link'
#: /tf_static as tf2_ros's static listener asks for it: reliable, transient local, depth 100.
TF_STATIC_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)

PARAMS = [
    rc.Param('resolution_m', 0.1, 'cell size [m]', 0.01, 10.0, read_only=True),
    rc.Param('x_min', -2.5, 'scene bounds, west edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('y_min', -2.5, 'scene bounds, south edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('x_max', 22.5, 'scene bounds, east edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('y_max', 22.5, 'scene bounds, north edge [m] in map', -1e5, 1e5, read_only=True),
    rc.Param('passing_distance_m', 2.0, 'minimum passing distance: closer cells are virtual '
             'obstacles [m]', 0.0, 100.0),
    rc.Param('soft_cost_distance_m', 1.0, 'soft cost decays over this distance beyond the passing '
             'distance [m]; 0 = off', 0.0, 100.0),
    rc.Param('log_odds_hit', 0.85, 'log-odds added at a return', 0.01, 10.0),
    rc.Param('log_odds_miss', -0.4, 'log-odds added where a beam passes', -10.0, -0.01),
    rc.Param('log_odds_min', -2.0, 'log-odds clamp, low', -100.0, 0.0),
    rc.Param('log_odds_max', 3.5, 'log-odds clamp, high', 0.0, 100.0),
    rc.Param('occupied_threshold', 1.2, 'log-odds above which a cell is occupied', 0.0, 100.0),
    rc.Param('free_threshold', -0.3, 'log-odds below which a cell is free', -100.0, 0.0),
    rc.Param('visit_cell_size_m', 1.0, 'size of the cells whose entries are counted [m]', 0.05, 100.0,
             read_only=True),
    rc.Param('visit_mark_threshold', 3, 'entries that mark a cell (paper: "several"); 0 = off',
             0, 1000),
    rc.Param('publish_rate_hz', 2.0, '/map and /costmap at least this often (of scan time), and after '
             'every scan that changes the occupancy [Hz]', 0.01, 100.0),
    rc.Param('max_scan_lead_s', 2.0, 'a scan stamped further ahead of the odometry is dropped, not '
             'waited for [s]', 0.0, 3600.0),
    rc.Param('max_odom_jump_s', 5.0, 'an /odom stamp further ahead of the last one is dropped unless '
             'the next confirms it; time going back resets the history [s]', 0.01, 1e6),
    rc.Param('mode', '2d', '2d: the grid from /scan; 3d: the voxel map from /sonar/points, /voxel_map, and '
             '/map and /costmap as the layer at the vehicle\'s depth', choices=('2d', '3d'), read_only=True),
    rc.Param('depth_max_m', 20.0, '3-D: the voxel map spans depths [0, this] [m]', 0.1, 11000.0, read_only=True),
    rc.Param('sonar_range_max_m', 20.0, '3-D: returns farther than this clear up to it and mark nothing [m]',
             0.1, 1000.0),
    rc.Param('pose_tolerance_s', 0.2, 'a scan without odometry this close to its stamp is dropped '
             '[s]', 0.0, 10.0),
    rc.Param('radar_frame', 'radar_link', 'the frame radar_mount_xyz/rpy place in base_link, used '
             'while /tf_static gives no mount for it', read_only=True),
    rc.Param('radar_mount_xyz', [0.0, 0.0, 0.0], 'radar_frame in base_link without /tf_static: '
             'offsets x, y, z [m]', read_only=True),
    rc.Param('radar_mount_rpy', [0.0, 0.0, 0.0], 'radar_frame in base_link without /tf_static: '
             'roll, pitch, yaw [rad] (Rz Ry Rx, as tf2 setRPY)', read_only=True),
]


def scan_problem(msg: LaserScan) -> str | None:
    """Why a LaserScan cannot be integrated (no frame, angles, range limits), or None.  Whether its
    frame has a mount is :meth:`MapperNode.scan_mount`'s question.
    """
    if not msg.header.frame_id:
        return 'empty frame_id'
    if len(msg.ranges) == 0:
        return 'no ranges'
    if not rc.all_finite(msg.angle_min, msg.angle_increment) or msg.angle_increment == 0.0:
        return f'angle_min {msg.angle_min} / angle_increment {msg.angle_increment} not finite and non-zero'
    if not (math.isfinite(msg.range_max) and msg.range_max > 0.0) or not math.isfinite(msg.range_min) \
            or msg.range_min > msg.range_max:
        return f'range limits [{msg.range_min}, {msg.range_max}] not finite and ordered'
    return None


CONSTRAINTS = [
    lambda p: None if p['x_min'] < p['x_max'] and p['y_min'] < p['y_max'] else
    f'bounds x [{p["x_min"]:g}, {p["x_max"]:g}], y [{p["y_min"]:g}, {p["y_max"]:g}] are empty',
    lambda p: None if p['log_odds_min'] < p['log_odds_max'] else
    f'log_odds_min {p["log_odds_min"]:g} must be below log_odds_max {p["log_odds_max"]:g}',
    lambda p: None if p['log_odds_min'] <= p['free_threshold'] < p['occupied_threshold'] <= p['log_odds_max']
    else 'want log_odds_min <= free_threshold < occupied_threshold <= log_odds_max',
    lambda p: grid_size_problem(p['x_min'], p['y_min'], p['x_max'], p['y_max'], p['resolution_m']),
    lambda p: None if p['radar_frame'] != BASE_FRAME or not any(p['radar_mount_xyz'] + p['radar_mount_rpy'])
    else f'radar_frame {BASE_FRAME} is the vehicle itself: its mount is the identity, not '
         f'{p["radar_mount_xyz"]} / {p["radar_mount_rpy"]}',
]


class MapperNode(rc.GuardedNode):
    """Feeds scans and poses to :class:`OccupancyMapper` and publishes its grids."""

    def __init__(self, **kwargs) -> None:
        super().__init__('mapper', **kwargs)
        rc.declare_parameters(self, PARAMS, CONSTRAINTS)
        p = rc.parameter_values(self, PARAMS)
        warm_kernels(p['mode'] == '3d')         # compiled (or loaded) now, not at the first scan
        self.spec = GridSpec.from_bounds(p['x_min'], p['y_min'], p['x_max'], p['y_max'],
                                         p['resolution_m'])
        self.mapper = OccupancyMapper(self.spec, self.mapper_config(p))
        self.p = p
        self.poses = PoseHistory()
        self.scans = 0
        self.dropped = 0
        self.pending_scans: StampQueue[LaserScan] = StampQueue(MAX_PENDING_SCANS, p['max_scan_lead_s'])
        self.odom_stamps = StampGuard(p['max_odom_jump_s'])
        self.pending_visits: deque[tuple[float, float, float]] = deque()  # (t, x, y) not counted yet
        self.last_publish_s = -math.inf
        self.mounts = MountTable(BASE_FRAME, [Mount.from_xyz_rpy(BASE_FRAME, p['radar_frame'], p['radar_mount_xyz'],
                                                                 p['radar_mount_rpy'])])
        self.planar_mounts: dict[str, PlanarMount | str] = {}     # frame → its scan mount or why not
        self.update_ms: list[float] = []
        self.map_pub = self.create_publisher(OccupancyGrid, '/map', rc.LATCHED)
        self.cost_pub = self.create_publisher(OccupancyGrid, '/costmap', rc.LATCHED)
        self.diag_pub = self.create_publisher(rc.DiagnosticArray, '/diagnostics', rc.RELIABLE_10)
        self.voxels = VoxelMapping(self, p, self.mapper_config(p)) if p['mode'] == '3d' else None
        # In 3-D the radar is not mapped, but /scan is still subscribed (a simulator waiting for its
        # subscribers counts the mapper).
        if self.voxels is None:
            self.create_subscription(LaserScan, '/scan', self.on_scan, rc.SENSOR)
        else:
            self.create_polled_input(LaserScan, '/scan', rc.SENSOR, raw=True, depth=1)   # counted, never read
        # /odom is read when a scan (or cloud) comes and at each diagnostic, not on each message.
        self.odom_in = self.create_polled_input(Odometry, '/odom', rc.RELIABLE_10, raw=True)
        self.create_subscription(TFMessage, '/tf_static', self.on_tf_static, TF_STATIC_QOS)
        self.timer = self.create_timer(1.0, self.publish_diagnostics)
        self.add_post_set_parameters_callback(self.on_parameters)
        self.get_logger().info(
            f'grid {self.spec.width}×{self.spec.height} cells of {self.spec.resolution:g} m over '
            f'x [{p["x_min"]:g}, {p["x_max"]:g}], y [{p["y_min"]:g}, {p["y_max"]:g}]; passing '
            f'distance {p["passing_distance_m"]:g} m')

    @staticmethod
    def mapper_config(p: dict) -> MapperConfig:
        """The pure module's configuration from parameter values."""
        return MapperConfig(**{k: p[k] for k in MapperConfig.__dataclass_fields__})

    def on_parameters(self, params) -> None:
        """Apply changed tunables (ranges were checked by rclpy)."""
        self.p = rc.parameter_values(self, PARAMS)
        cfg = self.mapper_config(self.p)
        distances_changed = (cfg.passing_distance_m, cfg.soft_cost_distance_m) != (
            self.mapper.config.passing_distance_m, self.mapper.config.soft_cost_distance_m)
        self.mapper.config = cfg
        if distances_changed:
            self.mapper.max_distance_m = cfg.passing_distance_m + cfg.soft_cost_distance_m
            self.mapper.distance_m[:] = self.mapper.max_distance_m
            self.mapper._update_distance(0, self.spec.height, 0, self.spec.width)

    def on_tf_static(self, msg: TFMessage) -> None:
        """Store the static transforms (sensor mounts); a malformed one is skipped with a warning."""
        for t in msg.transforms:
            tr, q = t.transform.translation, t.transform.rotation
            try:
                m = Mount.from_transform(t.header.frame_id, t.child_frame_id, (tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w))
            except ValueError as exc:
                self.get_logger().warning(f'/tf_static: skipping {t.header.frame_id!r} → {t.child_frame_id!r}: {exc}',
                                          throttle_duration_sec=5.0)
                continue
            if self.mounts.add(m):
                self.planar_mounts.clear()
                fallback = self.mounts.fallbacks.get(m.child_frame)
                note = '' if fallback is None or fallback == self.mounts.lookup(m.child_frame) else \
                    ' (replaces the radar_mount_xyz/rpy parameters)'
                self.get_logger().info(
                    f'mount {m.parent_frame} → {m.child_frame} from /tf_static: xyz ({m.x:g}, {m.y:g}, {m.z:g}) m, '
                    f'rpy ({m.roll + 0.0:g}, {m.pitch + 0.0:g}, {m.yaw + 0.0:g}) rad{note}')

    def scan_mount(self, frame: str) -> PlanarMount | str:
        """The horizontal mount of a scan taken in ``frame``, or why there is none (cached)."""
        got = self.planar_mounts.get(frame)
        if got is None:
            mount = self.mounts.lookup(frame)
            if mount is None:
                got = (f'frame "{frame}" has no mount in {BASE_FRAME}: not on /tf_static and not radar_frame '
                       f'"{self.p["radar_frame"]}"')
            else:
                try:
                    got = mount.planar(MAX_RADAR_TILT_RAD)
                except MountError as exc:
                    got = f'frame "{frame}" is not a horizontal scan: {exc}'
            self.planar_mounts[frame] = got
        return got

    def take_odom(self) -> None:
        """The /odom messages that arrived since the last look, in order."""
        for msg in self.odom_in.take_all(self.polled_until_ns()):
            self.on_odom(msg)

    def on_odom(self, msg: Odometry | bytes) -> None:
        """Keep the pose history; integrate the scans it has caught up with."""
        o = rc.read_odometry(self, msg)
        if o is None:
            return
        jump = self.odom_stamps.check(o.t_s)
        if jump == StampGuard.DROP:
            self.get_logger().warning(f'dropping /odom: stamp {o.t_s:.3f} s jumps ahead of the last '
                                      f'{self.odom_stamps.last_s:.3f} s', throttle_duration_sec=5.0)
            return
        if jump == StampGuard.RESET:
            self.get_logger().warning(f'/odom time moved to {o.t_s:.3f} s: pose history and queued '
                                      'scans reset', throttle_duration_sec=5.0)
            self.poses = PoseHistory()
            self.pending_scans.clear()
            self.pending_visits.clear()
            if self.voxels is not None:
                self.voxels.reset()
        if self.voxels is not None:
            self.voxels.on_odom(o)
            return
        self.poses.add(o.t_s, o.x, o.y, o.yaw)
        self.pending_visits.append((o.t_s, o.x, o.y))
        if len(self.pending_visits) > MAX_PENDING_ODOM:          # no scans for a long time
            self.count_visits_until(self.pending_visits[-1][0] - 1.0)
        for stamp_s, scan, caught_up in self.pending_scans.pop_ready(o.t_s):
            if caught_up:
                self.integrate(scan, stamp_s)
            else:
                self.drop_scan(f'stamped {stamp_s - o.t_s:.3g} s after the newest odometry')

    def count_visits_until(self, t_s: float) -> None:
        """Count the cell entries of the odometry stamped up to ``t_s``."""
        while self.pending_visits and self.pending_visits[0][0] <= t_s:
            _, x, y = self.pending_visits.popleft()
            self.mapper.update_pose(x, y)

    def on_scan(self, msg: LaserScan) -> None:
        """Queue a scan until odometry reaches its stamp; beam i is at ``angle_min + i ·
        angle_increment`` for every i < len(ranges), as laser_geometry reads it.
        """
        self.take_odom()
        problem = scan_problem(msg)
        if problem is None:
            mount = self.scan_mount(msg.header.frame_id)
            problem = mount if isinstance(mount, str) else None
        if problem is not None:
            self.drop_scan(problem)
            return
        if self.pending_scans.push(rc.stamp_to_sec(msg.header.stamp), msg) is not None:
            self.drop_scan('no odometry up to its stamp')
        for stamp_s, scan, caught_up in self.pending_scans.pop_ready(self.poses.latest_s):
            if caught_up:
                self.integrate(scan, stamp_s)
            else:
                self.drop_scan(f'stamped {stamp_s - self.poses.latest_s:.3g} s after the newest odometry')

    def drop_scan(self, reason: str) -> None:
        """Count a dropped scan and say why (throttled)."""
        self.dropped += 1
        self.get_logger().warning(f'dropping /scan: {reason}', throttle_duration_sec=5.0)

    def integrate(self, msg: LaserScan, stamp_s: float) -> None:
        """Integrate a validated scan at the pose interpolated at its stamp; publish if due."""
        n = len(msg.ranges)
        pose = self.poses.at(stamp_s, self.p['pose_tolerance_s'])
        if pose is None:
            self.dropped += 1
            self.get_logger().warning('dropping /scan: no odometry near its stamp',
                                      throttle_duration_sec=5.0)
            return
        mount = self.scan_mount(msg.header.frame_id)
        if isinstance(mount, str):                         # its mount changed while it waited
            self.drop_scan(mount)
            return
        t0 = time.perf_counter()
        self.count_visits_until(stamp_s)
        angles = mount.beam_angles(msg.angle_min + msg.angle_increment * np.arange(n))
        changed = self.mapper.integrate_scan(*mount.sensor_pose(*pose), angles, np.asarray(msg.ranges, float),
                                             msg.range_max, msg.range_min)
        self.update_ms.append((time.perf_counter() - t0) * 1e3)
        self.update_ms = self.update_ms[-100:]
        self.scans += 1
        # 1 ms of slack so that a 10 Hz scan lands on a 2 Hz schedule despite stamp rounding.
        if changed or stamp_s - self.last_publish_s >= 1.0 / self.p['publish_rate_hz'] - 1e-3:
            self.last_publish_s = stamp_s
            if self.map_pub.get_subscription_count():      # /map is for people: built only when watched
                self.map_pub.publish(grid_to_msg(self.mapper.occupancy(), self.spec, 'map', msg.header.stamp))
            self.cost_pub.publish(grid_bytes(self.mapper.costmap(), self.spec, 'map', msg.header.stamp))

    def publish_diagnostics(self) -> None:
        """Scans integrated and dropped, update time."""
        self.take_odom()
        ms = self.update_ms
        level = rc.WARN if self.dropped and not self.scans else rc.OK
        self.diag_pub.publish(rc.diagnostic_array(self, [rc.status(
            self, level, 'mapping', scans=self.scans, dropped_scans=self.dropped,
            callback_errors=self.callback_errors,
            update_ms_median=float(np.median(ms)) if ms else 0.0,
            update_ms_max=max(ms) if ms else 0.0, **(self.voxels.diagnostics() if self.voxels else {}))]))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation mapper``."""
    rc.exit_with(rc.spin_main(lambda: MapperNode(), args, fatal=(ValueError,), name='mapper'))
