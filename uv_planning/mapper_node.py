"""``mapper``: occupancy grid and costmap from the radar (2-D) or the voxel map from the sonar (3-D).

The behaviour is :class:`uv_planning.mapper.Mapper`'s (one pipeline: stamp queue, pose at the stamp
through the mount, map update, costmap layer, publish schedule); this node turns messages and
parameters into its calls and its outputs into messages.  ``mode`` chooses the map, here only
(:data:`SENSORS`, :func:`uv_planning.mapper.make_mapper`):

* ``2d``: subscribes ``/scan`` (sensor-data QoS); the log-odds grid.
* ``3d``: subscribes ``/sonar/points`` (sensor-data QoS); the log-odds voxel map, published as
  ``/voxel_map`` (PointCloud2 in ``map``, centres of the occupied voxels, float32 x, y, z; reliable,
  transient local, depth 1), and ``/map`` and ``/costmap`` as the layer at the vehicle's depth.
  ``/scan`` is still subscribed (a simulator waiting for its subscribers counts the mapper), never read.

Both subscribe ``/odom`` and ``/tf_static`` (transient local, as tf2's static listener) and publish
``/map`` (only built while someone listens) and ``/costmap`` (transient local), ``/diagnostics``
(:class:`uv_common.status.MapperStatus`) and ``/mapper/integrated``: one ``std_msgs/Header`` per
integrated reading, its stamp and frame (reliable, transient local, depth 100), so that a replay
of a bag integrates exactly the readings this run did.  With ``track_moving_obstacles`` (default)
the tracker's confirmed moving tracks (:mod:`uv_planning.tracker`) go out after every integrated
reading, also when there are none: ``/obstacles`` (``nav2_dynamic_msgs/msg/ObstacleArray``, frame
``map``, reliable, depth 10) and, while someone listens, ``/obstacles/markers``
(``visualization_msgs/MarkerArray``, :mod:`uv_planning.track_markers`).

A reading is integrated from the pose of its sensor: the vehicle's pose from ``/odom`` composed with
the mount of the reading's frame in ``base_link``.  Mounts come from ``/tf_static`` (chains of static
transforms are followed); where it gives none, ``radar_frame`` has the mount of the parameters
``radar_mount_xyz`` / ``radar_mount_rpy``; ``base_link`` is the identity.  A reading in a frame with no
mount, or (2-D) whose mount tilts the fan out of the horizontal, is dropped with a warning naming the frame.

Under load every queue is bounded and what is lost is counted (``MapperStatus.dropped_overload``,
``dropped_odom``) with a throttled warning: the sensor's middleware history is the sensor-data QoS
depth (5 messages); each reading's callback first takes what waited behind it (so the history
empties before it overflows) and reads the publisher's sequence numbers, which count what the
history overwrote (:class:`uv_common.stamp_sync.SequenceCount`); readings waiting for odometry are
bounded in number and bytes (:mod:`uv_planning.mapper`); ``/odom`` is a bounded polled input
(:class:`uv_common.ros.PolledInput`).  So integrated + dropped + pending is what was sent.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from nav2_dynamic_msgs.msg import ObstacleArray
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from uv_common import rclpy_take
from uv_common import ros as rc
from uv_common.config import from_values
from uv_common.frames import Mount, MountTable
from uv_common.stamp_sync import SequenceCount
from uv_common.status import Level, MapperStatus
from uv_planning.conversions import grid_bytes, grid_to_msg, read_cloud, read_scan, scan_problem, xyz_cloud
from uv_planning.kernels import warm_kernels
from uv_planning.mapper import (
    BASE_FRAME,
    CONSTRAINTS,
    PARAMS,
    MapperOutput,
    PipelineConfig,
    make_mapper,
    odometry_pose,
)
from uv_planning.mapping import MapperConfig
from uv_planning.track_markers import tracks_to_markers
from uv_planning.track_messages import tracks_to_msg
from uv_planning.tracker import TrackerConfig

__all__ = ['MapperNode', 'PARAMS', 'SENSORS', 'scan_problem', 'main']

#: /tf_static as tf2_ros's static listener asks for it: reliable, transient local, depth 100.
TF_STATIC_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
#: /mapper/integrated: every integrated reading's stamp reaches a recorder that joins late too.
INTEGRATED_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
INTEGRATED_TOPIC = '/mapper/integrated'
OBSTACLES_TOPIC, MARKERS_TOPIC = '/obstacles', '/obstacles/markers'
#: A sensor publisher's first number seen counts the messages before it as lost (a publisher that
#: started with the mapper) when they are at most this many; more: it ran before the mapper joined.
FIRST_GAP = 100

@dataclass(frozen=True)
class SensorInput:
    """The sensor a map is made from: its topic and message type, its reader (message and
    parameter values → the map's reading, or why the message is unusable), the
    :class:`~uv_common.status.MapperStatus` fields of its counts, and where the map's points go.
    """

    topic: str
    msg_type: type
    read: Callable[[Any, dict[str, Any]], Any]
    status_keys: tuple[str, str, str, str, str]     # integrated, dropped, median ms, max ms, occupied
    points_topic: str | None = None


#: The sensor of each ``mode`` (the map is :func:`uv_planning.mapper.make_mapper`'s).
SENSORS = {
    '2d': SensorInput('/scan', LaserScan, lambda msg, p: read_scan(msg),
                      ('scans', 'dropped_scans', 'update_ms_median', 'update_ms_max', 'occupied_cells')),
    '3d': SensorInput('/sonar/points', PointCloud2, lambda msg, p: read_cloud(msg, p['sonar_range_max_m']),
                      ('clouds', 'dropped_clouds', 'cloud_ms_median', 'cloud_ms_max', 'occupied_voxels'),
                      points_topic='/voxel_map'),
}


class MapperNode(rc.GuardedNode):
    """Feeds readings and poses to :class:`~uv_planning.mapper.Mapper` and publishes its outputs."""

    def __init__(self, **kwargs) -> None:
        super().__init__('mapper', **kwargs)
        rc.declare_parameters(self, PARAMS, CONSTRAINTS)
        p = rc.parameter_values(self, PARAMS)
        warm_kernels(p['mode'] == '3d')         # compiled (or loaded) now, not at the first reading
        self.p = p
        self.sensor = SENSORS[p['mode']]
        self.mapping = make_mapper(p, MountTable(BASE_FRAME, [Mount.from_xyz_rpy(
            BASE_FRAME, p['radar_frame'], p['radar_mount_xyz'], p['radar_mount_rpy'])]))
        self.map_pub = self.create_publisher(OccupancyGrid, '/map', rc.LATCHED)
        self.cost_pub = self.create_publisher(OccupancyGrid, '/costmap', rc.LATCHED)
        self.points_pub = None if self.sensor.points_topic is None else \
            self.create_publisher(PointCloud2, self.sensor.points_topic, rc.LATCHED)
        self.integrated_pub = self.create_publisher(Header, INTEGRATED_TOPIC, INTEGRATED_QOS)
        self.diag_pub = self.create_publisher(rc.DiagnosticArray, '/diagnostics', rc.RELIABLE_10)
        if self.mapping.tracker is not None:
            self.obstacles_pub = self.create_publisher(ObstacleArray, OBSTACLES_TOPIC, rc.RELIABLE_10)
            self.markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, rc.RELIABLE_10)
        self.sensor_seq = SequenceCount(max_first_gap=FIRST_GAP)
        self.sensor_sub = self.create_subscription(self.sensor.msg_type, self.sensor.topic, self.on_reading,
                                                   rc.SENSOR)
        if self.sensor.topic != '/scan':         # counted by a simulator waiting for subscribers, never read
            self.create_polled_input(LaserScan, '/scan', rc.SENSOR, raw=True, depth=1)
        # /odom is read when a reading comes and at each diagnostic, not on each message.
        self.odom_in = self.create_polled_input(Odometry, '/odom', rc.RELIABLE_10, raw=True)
        self.odom_taken = 0                      # /odom messages taken from odom_in
        self.odom_unusable = 0                   # of those: refused by read_odometry
        self.odom_lost_told = 0                  # odom_in.lost when it was last warned of
        self.overload_told = 0                   # dropped_overload at the last diagnostic
        self.create_subscription(TFMessage, '/tf_static', self.on_tf_static, TF_STATIC_QOS)
        self.timer = self.create_timer(1.0, self.publish_diagnostics)
        self.add_post_set_parameters_callback(self.on_parameters)
        grid = self.mapping.map.grid
        self.get_logger().info(
            f'{p["mode"]} map from {self.sensor.topic}: grid {grid.width}×{grid.height} cells of '
            f'{grid.resolution:g} m over x [{p["x_min"]:g}, {p["x_max"]:g}], y [{p["y_min"]:g}, '
            f'{p["y_max"]:g}]; passing distance {p["passing_distance_m"]:g} m')

    # ---- inputs ----------------------------------------------------------------------------------

    def on_parameters(self, params) -> None:
        """Apply changed tunables (ranges were checked by rclpy)."""
        self.p = rc.parameter_values(self, PARAMS)
        self.mapping.configure(from_values(PipelineConfig, self.p), from_values(MapperConfig, self.p),
                               from_values(TrackerConfig, self.p))

    def on_tf_static(self, msg: TFMessage) -> None:
        """Store the static transforms (sensor mounts); a malformed one is skipped with a warning."""
        mounts = self.mapping.mounts
        for t in msg.transforms:
            tr, q = t.transform.translation, t.transform.rotation
            try:
                m = Mount.from_transform(t.header.frame_id, t.child_frame_id, (tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w))
            except ValueError as exc:
                self.get_logger().warning(f'/tf_static: skipping {t.header.frame_id!r} → {t.child_frame_id!r}: {exc}',
                                          throttle_duration_sec=5.0)
                continue
            if self.mapping.add_mount(m):
                fallback = mounts.fallbacks.get(m.child_frame)
                note = '' if fallback is None or fallback == mounts.lookup(m.child_frame) else \
                    ' (replaces the radar_mount_xyz/rpy parameters)'
                self.get_logger().info(
                    f'mount {m.parent_frame} → {m.child_frame} from /tf_static: xyz ({m.x:g}, {m.y:g}, {m.z:g}) m, '
                    f'rpy ({m.roll + 0.0:g}, {m.pitch + 0.0:g}, {m.yaw + 0.0:g}) rad{note}')

    def take_odom(self) -> None:
        """The /odom messages that arrived since the last look, in order."""
        for msg in self.odom_in.take_all(self.polled_until_ns()):
            self.on_odom(msg)
        if self.odom_in.lost > self.odom_lost_told:
            self.get_logger().warning(
                f'dropping /odom: {self.odom_in.lost - self.odom_lost_told} messages lost to load (the '
                f'history of {self.odom_in.depth} messages overflowed before the mapper took them; '
                f'{self.odom_in.lost} so far)', throttle_duration_sec=5.0)
            self.odom_lost_told = self.odom_in.lost

    def on_odom(self, msg: Odometry | bytes) -> None:
        """Keep the pose history; integrate the readings it has caught up with."""
        self.odom_taken += 1
        o = rc.read_odometry(self, msg)
        if o is None:
            self.odom_unusable += 1
        else:
            self.emit(self.mapping.take_odometry(o.t_s, odometry_pose(o)))

    def on_reading(self, msg: Any) -> None:
        """Queue a reading until odometry reaches its stamp (an unusable one is dropped)."""
        # /map is for people: built only when watched
        self.mapping.want_occupancy = self.map_pub.get_subscription_count() > 0
        self.take_odom()
        self.sensor_seq.delivered()
        batch = [msg]
        waiting = rclpy_take.drain(self.sensor_sub)     # what the history holds behind it, numbered
        if waiting:
            if self.count_publishers(self.sensor.topic) > 1:
                self.sensor_seq.reset()                 # several publishers: their numbers interleave
            lost = 0
            for m, seq in waiting:
                lost += self.sensor_seq.seen(seq)
                batch.append(m)
            self.emit(self.mapping.lost(lost, f'the middleware\'s queue of {rc.SENSOR.depth} messages '
                                              'overflowed before the mapper took them (overload)'))
        for m in batch:
            got = self.sensor.read(m, self.p)
            self.emit(self.mapping.drop(got) if isinstance(got, str) else self.mapping.take_reading(got))

    on_scan = on_reading

    # ---- outputs ---------------------------------------------------------------------------------

    def emit(self, out: MapperOutput) -> None:
        """Warn of the drops; publish the integrated stamps and the maps due."""
        log = self.get_logger()
        for reason in out.dropped:
            log.warning(f'dropping {self.sensor.topic}: {reason}', throttle_duration_sec=5.0)
        for text in out.trimmed:
            log.warning(f'{self.sensor.topic}: {text}', throttle_duration_sec=5.0)
        for text in out.odometry:
            log.warning(('/odom ' if text.startswith('time moved') else 'dropping /odom: ') + text,
                        throttle_duration_sec=5.0)
        for (sec, nanosec), frame in out.integrated:
            h = Header(frame_id=frame)
            h.stamp.sec, h.stamp.nanosec = sec, nanosec
            self.integrated_pub.publish(h)
        for tp in out.tracks:
            stamp = Header().stamp
            stamp.sec, stamp.nanosec = tp.stamp
            self.obstacles_pub.publish(tracks_to_msg(tp.tracks, 'map', stamp))
            if self.markers_pub.get_subscription_count() > 0:
                self.markers_pub.publish(tracks_to_markers(tp.tracks, stamp, 'map', self.p['mode'] == '3d'))
        for pub in out.publications:
            stamp = Header().stamp
            stamp.sec, stamp.nanosec = pub.stamp
            layers = pub.layers
            grid = layers.grid if layers.grid is not None else self.mapping.map.grid   # a window moves
            if self.points_pub is not None and layers.points is not None:
                self.points_pub.publish(xyz_cloud(layers.points, stamp, 'map'))
            if layers.occupancy is not None:
                self.map_pub.publish(grid_to_msg(layers.occupancy, grid, 'map', stamp))
            self.cost_pub.publish(grid_bytes(layers.costmap, grid, 'map', stamp))

    def publish_diagnostics(self) -> None:
        """Readings integrated and dropped, update time."""
        self.take_odom()
        m = self.mapping
        median, top = m.update_ms_stats()
        keys = self.sensor.status_keys
        overloaded = m.dropped_overload > self.overload_told
        self.overload_told = m.dropped_overload
        st = MapperStatus(level=Level.WARN if (m.dropped and not m.integrated) or overloaded else Level.OK,
                          message='mapping; overloaded: readings lost' if overloaded else 'mapping',
                          callback_errors=self.callback_errors, dropped_overload=m.dropped_overload,
                          dropped_odom=self.odom_in.lost + self.odom_unusable, dropped_points=m.dropped_points,
                          pending=len(m.pending), tracks=m.track_count,
                          **dict(zip(keys, (m.integrated, m.dropped, median, top, int(m.map.occupied.sum())))))
        self.diag_pub.publish(rc.diagnostic_array(self, [rc.typed_status(self, st)]))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation mapper``."""
    rc.exit_with(rc.spin_main(lambda: MapperNode(), args, fatal=(ValueError,), name='mapper'))
