"""``vehicle_sim``: the simulated vehicle, its radar and (on request) the simulation clock.

Subscribes ``/thrusters/rpm``; publishes ``/odom``, ``/tf`` (``map → base_link`` with each
``/odom``, its stamp and pose: the simulator's ground truth), ``/tf_static`` (the sensor mounts
``base_link → radar_link`` and ``base_link → sonar_link``, once), ``/scan`` (in ``radar_link``),
``/scene/markers``, ``/diagnostics`` and, with ``publish_clock``, ``/clock``; with ``sonar_enabled``
also ``/sonar/points`` (PointCloud2 in ``sonar_link``) and with ``altimeter_enabled`` ``/altitude``
(Range, ``base_link``).

The behaviour (the physics tick, the command timeout, the collision check, the sensors' schedule)
is :class:`uv_sim.simulator.Simulator`; this node feeds it the commands, steps it on its timer and
publishes what each step says.  Each sensor is simulated where its mount puts it: rays start at
the mount's origin and point along its axes.  The radar's fan is held level against the vehicle's
own roll and pitch (as the 2-D mapper assumes), so only the vehicle's yaw and the mount's own
angles turn it; the sonar turns with the whole vehicle.  The default mounts are the identity,
which leaves every 2-D result as it was.

Every parameter is read once at start-up, so every one is declared read-only: a runtime
``ros2 param set`` is refused with a reason instead of being accepted and ignored.  In a 3-D scene
the collision check uses the 3-D distance (solids and seabed) and ``/scan`` is the horizontal fan
cast against the 3-D solids at the vehicle's depth.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import Point, TransformStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan, PointCloud2, PointField, Range
from std_msgs.msg import Float64MultiArray
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from uv_common import cdr
from uv_common import ros as rc
from uv_common.frames import Mount
from uv_common.odometry import OdometryBytes
from uv_common.vehicle import ThrusterConfig
from uv_sim.dynamics import VehicleModel, VehicleParams
from uv_sim.radar import Radar, RadarConfig
from uv_sim.scene import Scene, SceneError, check_start_clearance, load_scene
from uv_sim.simulator import Output, SimConfig, Simulator
from uv_sim.sonar import Sonar, SonarConfig

#: /tf as tf2_ros's TransformBroadcaster offers it: reliable, volatile, depth 100.
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                    history=HistoryPolicy.KEEP_LAST)
#: /tf_static as tf2_ros's StaticTransformBroadcaster offers it: reliable, transient local, depth 1.
TF_STATIC_QOS = rc.LATCHED
RADAR_FRAME, SONAR_FRAME = 'radar_link', 'sonar_link'
MARKERS_PERIOD_S = 0.2          # /scene/markers again while obstacles move: 5 Hz of sim time

# Defaults that the algorithm's config classes own (the thrusters': ThrusterConfig); angles there are
# in rad, here in deg, and the parameters' noise defaults are the node's own.
V, R, S = VehicleParams, RadarConfig, SonarConfig

_PARAMS = [
    rc.Param('scene_file', '', 'scene YAML file (interfaces.md); required'),
    rc.Param('dt_s', 0.01, 'RK4 step [s]', 1e-4, 0.1),
    rc.Param('odom_rate_hz', 50.0, '/odom rate [Hz]; also the physics tick', 1.0, 1000.0),
    rc.Param('publish_clock', False, 'own time: publish /clock and step at real_time_factor'),
    rc.Param('real_time_factor', 1.0, 'sim seconds per wall second; 0 = as fast as it can',
             0.0, 1000.0),
    rc.Param('wait_for_subscribers', 0, 'owning time: hold it at 0 until /odom and /scan each have '
             'this many subscribers (a recorder that must see the first message)', 0, 1000),
    rc.Param('command_timeout_s', 0.5, 'an RPM command older than this decays to zero [s]',
             0.0, 60.0),
    rc.Param('vehicle_radius_m', 0.3, 'collision radius of the hull [m]', 0.0, 5.0),
    rc.Param('collision_behavior', 'stop', 'on collision: "stop" the vehicle there or "continue"',
             choices=('stop', 'continue')),
    rc.Param('publish_tf', True, 'publish map → base_link on /tf with each /odom (off where a '
             'localisation node owns that transform)'),
    rc.Param('radar_mount_xyz', [0.0, 0.0, 0.0], 'radar_link in base_link: offsets x, y, z [m]'),
    rc.Param('radar_mount_rpy', [0.0, 0.0, 0.0], 'radar_link in base_link: roll, pitch, yaw [rad] '
             '(Rz Ry Rx, as tf2 setRPY)'),
    rc.Param('radar_beams', R.beams, 'beams per sweep', 1, 10000),
    rc.Param('radar_fov_deg', 360.0, 'field of view [deg]', 1.0, 360.0),
    rc.Param('radar_range_min_m', R.range_min_m, 'minimum range [m]', 0.0, 100.0),
    rc.Param('radar_range_max_m', R.range_max_m, 'maximum range [m]', 0.1, 1000.0),
    rc.Param('radar_rate_hz', 10.0, 'sweeps per second [Hz]', 0.1, 100.0),
    rc.Param('radar_noise_sigma_m', 0.01, 'range noise σ [m]', 0.0, 10.0),
    rc.Param('radar_seed', R.seed, 'seed of the range noise', 0, 2**31 - 1),
    rc.Param('current_x_mps', 0.0, 'ocean current, east [m/s] in map', -5.0, 5.0),
    rc.Param('current_y_mps', 0.0, 'ocean current, north [m/s] in map', -5.0, 5.0),
    rc.Param('force_noise_sigma_n', 0.0, 'random force disturbance σ per axis [N]', 0.0, 100.0),
    rc.Param('noise_seed', 0, 'seed of the force disturbance', 0, 2**31 - 1),
    rc.Param('mass_kg', V.mass_kg, 'mass [kg]', 0.1, 10000.0),
    rc.Param('buoyancy_n', V.buoyancy_n, 'buoyancy [N]', 0.0, 1e6),
    *rc.param_rows(ThrusterConfig),
    rc.Param('thruster_time_constant_s', V.thruster_time_constant_s, 'first-order thruster lag (eq. 3) [s]',
             1e-3, 10.0),
    rc.Param('sonar_enabled', False, '3-D imaging sonar on /sonar/points (PointCloud2, sonar_link)'),
    rc.Param('sonar_mount_xyz', [0.0, 0.0, 0.0], 'sonar_link in base_link: offsets x, y, z [m]'),
    rc.Param('sonar_mount_rpy', [0.0, 0.0, 0.0], 'sonar_link in base_link: roll, pitch, yaw [rad] '
             '(Rz Ry Rx, as tf2 setRPY)'),
    rc.Param('sonar_h_fov_deg', 120.0, 'sonar horizontal field of view [deg]', 1.0, 360.0),
    rc.Param('sonar_v_fov_deg', 60.0, 'sonar vertical field of view [deg]', 0.0, 180.0),
    rc.Param('sonar_h_beams', S.h_beams, 'sonar beams across the horizontal field of view', 1, 1024),
    rc.Param('sonar_v_beams', S.v_beams, 'sonar beams across the vertical field of view', 1, 256),
    rc.Param('sonar_tilt_deg', 0.0, 'elevation of the sonar fan centre, positive up [deg]', -90.0, 90.0),
    rc.Param('sonar_range_min_m', S.range_min_m, 'sonar minimum range [m]', 0.0, 100.0),
    rc.Param('sonar_range_max_m', S.range_max_m, 'sonar maximum range [m]', 0.1, 1000.0),
    rc.Param('sonar_rate_hz', 5.0, 'sonar pings per second [Hz]', 0.1, 100.0),
    rc.Param('sonar_noise_sigma_m', 0.02, 'sonar range noise σ [m]', 0.0, 10.0),
    rc.Param('sonar_seed', S.seed, 'seed of the sonar range noise', 0, 2**31 - 1),
    rc.Param('altimeter_enabled', False, 'altimeter on /altitude (Range, straight down to the seabed)'),
    rc.Param('altimeter_range_min_m', 0.1, 'altimeter minimum range [m]', 0.0, 100.0),
    rc.Param('altimeter_range_max_m', 50.0, 'altimeter maximum range [m]', 0.1, 1000.0),
    rc.Param('altimeter_rate_hz', 10.0, 'altimeter readings per second [Hz]', 0.1, 100.0),
]
# Read once at start-up: read-only, so that a runtime change is refused rather than ignored.
PARAMS = [dataclasses.replace(p, read_only=True) for p in _PARAMS]


class VehicleSimNode(rc.GuardedNode):
    """Steps the vehicle model and publishes what its sensors see."""

    def __init__(self, **kwargs) -> None:
        super().__init__('vehicle_sim', **kwargs)
        rc.declare_parameters(self, PARAMS)
        p = rc.parameter_values(self, PARAMS)
        self.p = p
        self.scene: Scene = load_scene(p['scene_file'])
        check_start_clearance(self.scene, p['vehicle_radius_m'])
        self.scene_moves = self.scene.has_moving     # asked every tick: a scan of every obstacle's motion
        for pre in ('sonar', 'altimeter'):
            if p[f'{pre}_range_min_m'] >= p[f'{pre}_range_max_m']:
                raise SceneError(f'{pre}_range_min_m ({p[f"{pre}_range_min_m"]:g}) must be below '
                                 f'{pre}_range_max_m ({p[f"{pre}_range_max_m"]:g})')
        vp = VehicleParams(mass_kg=p['mass_kg'], buoyancy_n=p['buoyancy_n'],
                           thrust_coeff_n_per_rpm2=p['thrust_coeff_n_per_rpm2'],
                           max_rpm=p['max_rpm'], thruster_time_constant_s=p['thruster_time_constant_s'],
                           arm_m=p['thruster_arm_m'])
        # The current is given in ENU (map); the model wants NED.
        model = VehicleModel(vp, (p['current_y_mps'], p['current_x_mps'], 0.0),
                             p['force_noise_sigma_n'], p['noise_seed'])
        s = self.scene.start
        model.set_pose_enu(s.x, s.y, -s.depth, s.yaw)
        self.radar_mount = Mount.from_xyz_rpy('base_link', RADAR_FRAME, p['radar_mount_xyz'], p['radar_mount_rpy'])
        self.sonar_mount = Mount.from_xyz_rpy('base_link', SONAR_FRAME, p['sonar_mount_xyz'], p['sonar_mount_rpy'])
        radar = Radar(RadarConfig(beams=p['radar_beams'], fov_rad=math.radians(p['radar_fov_deg']),
                                  range_min_m=p['radar_range_min_m'], range_max_m=p['radar_range_max_m'],
                                  noise_sigma_m=p['radar_noise_sigma_m'], seed=p['radar_seed']))
        sonar = Sonar(SonarConfig(
            h_fov_rad=math.radians(p['sonar_h_fov_deg']), v_fov_rad=math.radians(p['sonar_v_fov_deg']),
            h_beams=p['sonar_h_beams'], v_beams=p['sonar_v_beams'], tilt_rad=math.radians(p['sonar_tilt_deg']),
            range_min_m=p['sonar_range_min_m'], range_max_m=p['sonar_range_max_m'],
            noise_sigma_m=p['sonar_noise_sigma_m'], seed=p['sonar_seed'])) if p['sonar_enabled'] else None
        tick_s = 1.0 / p['odom_rate_hz']
        cfg = SimConfig(tick_s=tick_s, substeps=max(int(round(tick_s / p['dt_s'])), 1),
                        command_timeout_s=p['command_timeout_s'], vehicle_radius_m=p['vehicle_radius_m'],
                        collision_behavior=p['collision_behavior'], radar_rate_hz=p['radar_rate_hz'],
                        sonar_rate_hz=p['sonar_rate_hz'] if sonar is not None else None,
                        altimeter_rate_hz=p['altimeter_rate_hz'] if p['altimeter_enabled'] else None,
                        altimeter_range_max_m=p['altimeter_range_max_m'], owns_time=p['publish_clock'])
        self.sim = Simulator(self.scene, model, radar, cfg, self.radar_mount, sonar, self.sonar_mount)
        self.tick_s = tick_s
        self.clock_driver: rc.ClockDriver | None = None   # in one process: the nodes' clocks, set each tick
        self.odom_taps: list[Callable[[bytes], None]] = []   # in one process: handed each /odom's bytes

        self.odom_pub = self.create_publisher(Odometry, '/odom', rc.RELIABLE_10)
        self.tf_pub = self.create_publisher(TFMessage, '/tf', TF_QOS) if p['publish_tf'] else None
        self.tf_static_pub = self.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        self.scan_pub = self.create_publisher(LaserScan, '/scan', rc.SENSOR)
        self.marker_pub = self.create_publisher(MarkerArray, '/scene/markers', rc.LATCHED)
        self.diag_pub = self.create_publisher(rc.DiagnosticArray, '/diagnostics', rc.RELIABLE_10)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', 10) if p['publish_clock'] else None
        self.sonar_pub = self.create_publisher(PointCloud2, '/sonar/points', rc.SENSOR) if self.sim.sonar else None
        self.altitude_pub = (self.create_publisher(Range, '/altitude', rc.SENSOR) if p['altimeter_enabled']
                             else None)
        self.create_subscription(Float64MultiArray, '/thrusters/rpm', self.on_rpm, rc.RELIABLE_1)

        if p['publish_clock']:
            rtf = p['real_time_factor']
            period = self.tick_s / rtf if rtf > 0.0 else 0.0
            self.timer = self.create_timer(period, self.tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self.timer = self.create_timer(self.tick_s, self.tick)
        self.marker_pub.publish(self.scene_markers())
        self.markers_next_s = MARKERS_PERIOD_S
        self.tf_static_pub.publish(TFMessage(transforms=[
            mount_transform(m, self.stamp()) for m in (self.radar_mount, self.sonar_mount)]))
        self.get_logger().info(
            f'scene "{self.scene.name}" from {p["scene_file"]}: {len(self.scene.obstacles)} obstacles, '
            f'start ({s.x:g}, {s.y:g}) depth {s.depth:g} m; '
            + (f'owning time at real_time_factor {p["real_time_factor"]:g}' if p['publish_clock']
               else 'following the node clock'))

    # ---- inputs -----------------------------------------------------------------------------

    def on_rpm(self, msg: Float64MultiArray) -> None:
        """Take a [left, vertical, right] command; drop malformed ones with a throttled warning."""
        data = list(msg.data)
        if len(data) != 3 or not rc.all_finite(*data):
            self.get_logger().warning(f'dropping /thrusters/rpm: need 3 finite values, got {data}',
                                      throttle_duration_sec=5.0)
            return
        self.sim.command(np.asarray(data, float), self.now_s())

    def now_s(self) -> float:
        """Simulation time [s]: our own when owning time, else the node clock."""
        if self.clock_pub is not None:
            return self.sim.time_s
        return self.get_clock().now().nanoseconds * 1e-9

    @property
    def sim_time_s(self) -> float:
        """The simulator's time [s]."""
        return self.sim.time_s

    # ---- the physics tick -------------------------------------------------------------------

    def tick(self) -> None:
        """Advance one tick, then publish clock, odometry and (when due) scan and diagnostics."""
        if self.waiting_for_subscribers():
            return
        step = self.sim.step(self.now_s())
        sec, nanosec = self.stamp_parts()
        if self.clock_pub is not None and self.clock_pub.get_subscription_count():   # in one process: often none
            self.clock_pub.publish(cdr.clock_bytes(sec, nanosec))
        if step.collision is not None:
            x, y, z = step.collision.position
            self.get_logger().error(
                f'collision at ({x:.2f}, {y:.2f}, depth {-z:.2f}): {step.collision.distance_m:.2f} m from an '
                f'obstacle, hull radius {self.p["vehicle_radius_m"]:g} m; vehicle ' +
                ('stopped' if self.p['collision_behavior'] == 'stop' else 'continues'))
            self.diag_pub.publish(rc.diagnostic_array(self, [self.diagnostic(self.sim.cmd)]))
        odom = cdr.odometry_bytes(sec, nanosec, 'map', 'base_link', step.pose, step.twist)
        if not self.odom_taps or self.odom_pub.get_subscription_count():   # in one process: often none
            self.odom_pub.publish(odom)
        if self.odom_taps:
            shared = OdometryBytes(odom)      # read once by the first of the nodes that take it
            for tap in self.odom_taps:
                tap(shared)
        if self.tf_pub is not None and self.tf_pub.get_subscription_count():    # volatile: none missed
            self.tf_pub.publish(cdr.tf_message_bytes(
                (cdr.TransformFields(sec, nanosec, 'map', 'base_link', step.pose[:3], step.pose[3:]),)))
        if Output.SCAN in step.due:
            self.scan_pub.publish(self.laser_scan())
        if Output.SONAR in step.due:
            self.sonar_pub.publish(self.sonar_cloud())
        if Output.ALTITUDE in step.due:
            self.altitude_pub.publish(self.altitude_range())
        if Output.DIAGNOSTICS in step.due:
            self.diag_pub.publish(rc.diagnostic_array(self, [self.diagnostic(step.command_rpm)]))
        if self.scene_moves and step.time_s >= self.markers_next_s:   # where they are now (seabed once)
            self.markers_next_s = step.time_s + MARKERS_PERIOD_S
            self.marker_pub.publish(self.scene_markers(self.scene.at(step.time_s), with_seabed=False))
        if self.clock_driver is not None:      # last, as /clock's callbacks came after this tick's messages
            self.clock_driver.set(sec * 1_000_000_000 + nanosec)

    def waiting_for_subscribers(self) -> bool:
        """True while owned time is held for ``wait_for_subscribers`` (logged once)."""
        need = self.p['wait_for_subscribers']
        if self.clock_pub is None or need == 0 or self.sim_time_s > 0.0:
            return False
        if min(self.odom_pub.get_subscription_count(), self.scan_pub.get_subscription_count()) >= need:
            self.get_logger().info(f'{need} subscriber(s) on /odom and /scan: time starts')
            return False
        self.get_logger().info(f'holding time at 0 until /odom and /scan have {need} subscriber(s)',
                               once=True)
        return True

    def stamp(self):
        """The current simulation time as a message stamp."""
        if self.clock_pub is None:
            return self.get_clock().now().to_msg()
        return Time(nanoseconds=int(round(self.sim_time_s * 1e9))).to_msg()

    def stamp_parts(self) -> tuple[int, int]:
        """(sec, nanosec) of :meth:`stamp`."""
        ns = self.get_clock().now().nanoseconds if self.clock_pub is None else int(round(self.sim_time_s * 1e9))
        return divmod(ns, 1_000_000_000)

    def laser_scan(self) -> bytes:
        """One radar sweep in ``radar_link`` (REP-117 ranges): a serialised LaserScan (no message objects)."""
        radar = self.sim.radar
        cfg = radar.config
        sec, nanosec = self.stamp_parts()
        return cdr.laser_scan_bytes(sec, nanosec, RADAR_FRAME, float(radar.angle_min_rad), float(radar.angle_max_rad),
                                    float(radar.angle_increment_rad), 0.0, 1.0 / self.p['radar_rate_hz'],
                                    cfg.range_min_m, cfg.range_max_m, self.sim.radar_ranges())

    def sonar_cloud(self) -> bytes:
        """One sonar ping from its mount: float32 x, y, z, range in ``sonar_link``, one point per returned
        beam; a serialised PointCloud2 (no message objects).
        """
        sec, nanosec = self.stamp_parts()
        return cdr.point_cloud_bytes(sec, nanosec, SONAR_FRAME, self.sim.sonar_points(), ('x', 'y', 'z', 'range'))

    def altitude_range(self) -> Range:
        """Altimeter reading: straight down to the seabed, ``+inf`` without one in range (REP-117)."""
        lo, hi = self.p['altimeter_range_min_m'], self.p['altimeter_range_max_m']
        a = self.sim.altitude_m()
        msg = Range()
        msg.header.stamp = self.stamp()
        msg.header.frame_id = 'base_link'
        msg.radiation_type = Range.ULTRASOUND
        msg.field_of_view = math.radians(10.0)
        msg.min_range, msg.max_range = float(lo), float(hi)
        msg.range = float(a) if a >= lo else -math.inf
        return msg

    def diagnostic(self, cmd: np.ndarray) -> rc.DiagnosticStatus:
        """The simulator's status (of the command ``cmd`` [rev/min]) as a ``/diagnostics`` DiagnosticStatus."""
        return rc.typed_status(self, self.sim.status(cmd, self.callback_errors))

    def scene_markers(self, scene: Scene | None = None, with_seabed: bool = True) -> MarkerArray:
        """Ground-truth obstacles (one marker each) of ``scene`` (default: as loaded, t = 0), start and
        goal, latched.
        """
        arr = MarkerArray()
        stamp = self.stamp()
        scene = self.scene if scene is None else scene
        depth = scene.start.depth
        for i, geo in enumerate(scene.obstacle_geometry):
            m = Marker()
            m.header.frame_id = 'map'
            m.header.stamp = stamp
            m.ns = 'obstacles'
            m.id = i
            m.action = Marker.ADD
            m.pose.orientation.w = 1.0
            m.color.r, m.color.g, m.color.b, m.color.a = 0.8, 0.3, 0.1, 1.0
            if len(geo.circles):
                cx, cy, r = map(float, geo.circles[0])
                m.type = Marker.CYLINDER
                m.pose.position.x, m.pose.position.y, m.pose.position.z = cx, cy, -depth
                m.scale.x = m.scale.y = 2.0 * r
                m.scale.z = 1.0
            else:
                m.type = Marker.LINE_LIST
                m.scale.x = 0.05
                for poly in geo.polygons:
                    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
                        m.points += [Point(x=float(a[0]), y=float(a[1]), z=-depth),
                                     Point(x=float(b[0]), y=float(b[1]), z=-depth)]
            arr.markers.append(m)
        if scene.is_3d:
            arr.markers += solid_markers(scene, stamp, with_seabed)
        for j, (name, pose, color) in enumerate((('start', self.scene.start, (0.1, 0.4, 1.0)),
                                                 ('goal', self.scene.goal, (0.1, 0.8, 0.2)))):
            m = Marker()
            m.header.frame_id = 'map'
            m.header.stamp = stamp
            m.ns = name
            m.id = j
            m.type = Marker.SPHERE
            m.pose.position.x, m.pose.position.y = pose.x, pose.y
            m.pose.position.z = -(pose.depth if self.scene.is_3d else depth)
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = 0.5
            m.color.r, m.color.g, m.color.b = color
            m.color.a = 1.0
            arr.markers.append(m)
        return arr


def transform_stamped(parent: str, child: str, stamp, xyz, xyzw) -> TransformStamped:
    """A geometry_msgs/TransformStamped parent → child: translation [m], rotation (x, y, z, w)."""
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id, t.child_frame_id = parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = map(float, xyz)
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = map(float, xyzw)
    return t


def mount_transform(mount: Mount, stamp) -> TransformStamped:
    """A sensor mount as the transform ``parent → child`` of ``/tf_static``."""
    return transform_stamped(mount.parent_frame, mount.child_frame, stamp, mount.translation(), mount.quaternion())


def odometry_transform(odom: Odometry) -> TransformStamped:
    """``map → base_link`` of an Odometry message: its stamp, position and orientation."""
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    return transform_stamped(odom.header.frame_id, odom.child_frame_id, odom.header.stamp,
                             (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


def point_cloud(points: np.ndarray, stamp, frame_id: str, names: tuple[str, ...]) -> PointCloud2:
    """An unorganised PointCloud2 of float32 fields ``names`` from an (M, len(names)) array."""
    pts = np.ascontiguousarray(points, np.float32).reshape(-1, len(names))
    msg = PointCloud2()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = 1, len(pts)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate(names)]
    msg.is_bigendian = False
    msg.point_step = 4 * len(names)
    msg.row_step = msg.point_step * len(pts)
    msg.is_dense = True
    msg.data = pts.tobytes()
    return msg


def _marker(stamp, ns: str, mid: int, kind: int, rgba: tuple[float, float, float, float]) -> Marker:
    m = Marker()
    m.header.frame_id = 'map'
    m.header.stamp = stamp
    m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b, m.color.a = rgba
    return m


def _column(scene: Scene, top: float, bottom: float) -> tuple[float, float]:
    """A drawable depth interval [m]: the whole water column ends at the surface and the seabed."""
    deepest = float(scene.seabed.depth_at(np.array([scene.bounds.x_min, scene.bounds.x_max]),
                                          np.array([scene.bounds.y_min, scene.bounds.y_max])).max()
                    ) if scene.seabed is not None else 2.0 * max(scene.start.depth, scene.goal.depth) + 5.0
    return max(top, 0.0), min(bottom, max(deepest, max(top, 0.0) + 0.1))


def solid_markers(scene: Scene, stamp, with_seabed: bool = True) -> list[Marker]:
    """3-D markers (ns ``solids``, id = obstacle index; ns ``seabed``): prisms as triangle lists
    over their depth range, boxes as cubes, spheres, and the seabed as a triangle grid.
    """
    out = []
    rgba = (0.8, 0.3, 0.1, 0.6)
    for i, (ob, sol) in enumerate(zip(scene.obstacles, scene.obstacle_solids)):
        if ob['type'] == 'box':
            cx, cy, d, hl, hw, hh, yaw = map(float, sol.boxes[0])
            m = _marker(stamp, 'solids', i, Marker.CUBE, rgba)
            m.pose.position.x, m.pose.position.y, m.pose.position.z = cx, cy, -d
            m.pose.orientation.z, m.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
            m.scale.x, m.scale.y, m.scale.z = 2.0 * hl, 2.0 * hw, 2.0 * hh
        elif ob['type'] == 'sphere':
            cx, cy, d, r = map(float, sol.spheres[0])
            m = _marker(stamp, 'solids', i, Marker.SPHERE, rgba)
            m.pose.position.x, m.pose.position.y, m.pose.position.z = cx, cy, -d
            m.scale.x = m.scale.y = m.scale.z = 2.0 * r
        else:
            m = _marker(stamp, 'solids', i, Marker.TRIANGLE_LIST, rgba)
            m.scale.x = m.scale.y = m.scale.z = 1.0
            rings = list(sol.polygons)
            depths = list(sol.polygon_depths)
            for cx, cy, r, top, bottom in sol.circles:
                a = np.linspace(0.0, 2.0 * np.pi, 25)[:-1]
                rings.append(np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1))
                depths.append((top, bottom))
            for ring, (top, bottom) in zip(rings, depths):
                z0, z1 = (-v for v in _column(scene, float(top), float(bottom)))
                for a, b in zip(ring, np.roll(ring, -1, axis=0)):              # side walls
                    quad = [(a, z0), (b, z0), (b, z1), (a, z0), (b, z1), (a, z1)]
                    m.points += [Point(x=float(p[0]), y=float(p[1]), z=float(z)) for p, z in quad]
                for z in (z0, z1):                                              # caps (fan: convex rings)
                    for k in range(1, len(ring) - 1):
                        m.points += [Point(x=float(p[0]), y=float(p[1]), z=float(z))
                                     for p in (ring[0], ring[k], ring[k + 1])]
        out.append(m)
    if scene.seabed is not None and with_seabed:
        b = scene.bounds
        nx = int(min(max((b.x_max - b.x_min) / 1.0, 2), 60))
        ny = int(min(max((b.y_max - b.y_min) / 1.0, 2), 60))
        gx, gy = np.meshgrid(np.linspace(b.x_min, b.x_max, nx + 1), np.linspace(b.y_min, b.y_max, ny + 1))
        gz = -scene.seabed.depth_at(gx, gy)
        m = _marker(stamp, 'seabed', 0, Marker.TRIANGLE_LIST, (0.6, 0.5, 0.3, 1.0))
        m.scale.x = m.scale.y = m.scale.z = 1.0

        def pt(j: int, k: int) -> Point:
            return Point(x=float(gx[j, k]), y=float(gy[j, k]), z=float(gz[j, k]))
        for j in range(ny):
            for k in range(nx):
                m.points += [pt(j, k), pt(j, k + 1), pt(j + 1, k + 1), pt(j, k), pt(j + 1, k + 1), pt(j + 1, k)]
        out.append(m)
    return out


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run uv_navigation vehicle_sim``."""
    rc.exit_with(rc.spin_main(lambda: VehicleSimNode(), args, fatal=(SceneError,), name='vehicle_sim'))
