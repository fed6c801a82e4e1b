"""Issue 13's bad inputs, one table row each, against the real mapper and regulator nodes.

Every case runs the node in a private context, sends one bad input over its topic and checks three
things: the warning was logged (read from stderr, where rclpy's logging goes), the behaviour (the
input dropped or repaired, nothing phantom in ``/map``, the thrusters not driven by a bad plan), and
that the node is alive afterwards: it still processes a good message the way it should.  No fixed
sleeps: every wait is a condition with a deadline.

A second table covers parameters: integer literals for float parameters, empty strings,
inconsistent values at start-up, and refused runtime changes that keep the old value.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter

from uv_common.status import MapperStatus, PlannerStatus, RegulatorStatus, SimulatorStatus

NAN, INF = math.nan, math.inf
T0 = 10.0                       # first odometry stamp [s] of every mapper case
VEHICLE = (5.0, 5.0)            # where the mapper's vehicle sits [m]
WALL = np.full(360, INF)
WALL[175:186] = 3.0             # ±5° about the bow (beam 180 is at 0 rad): a wall 3 m ahead


def stamp_of(t_s: float):
    from builtin_interfaces.msg import Time
    sec = int(math.floor(t_s))
    return Time(sec=sec, nanosec=int(round((t_s - sec) * 1e9)) % 1_000_000_000)


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def yaw_q(yaw: float, scale: float = 1.0) -> tuple[float, float, float, float]:
    return (0.0, 0.0, scale * math.sin(yaw / 2), scale * math.cos(yaw / 2))


def odom_msg(t_s, x, y, z=0.0, q=(0.0, 0.0, 0.0, 1.0), frame='map'):
    from nav_msgs.msg import Odometry
    m = Odometry()
    m.header.frame_id, m.child_frame_id = frame, 'base_link'
    m.header.stamp = stamp_of(t_s) if isinstance(t_s, float) else t_s
    p = m.pose.pose.position
    p.x, p.y, p.z = float(x), float(y), float(z)
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = map(float, q)
    return m


def cells(grid: np.ndarray, x: float, y: float) -> np.ndarray:
    """The 3×3 cells of a 0.1 m grid with origin (0, 0) around world point (x, y) [m]."""
    r, c = int(y / 0.1), int(x / 0.1)
    return grid[r - 1:r + 2, c - 1:c + 2]


# ---- the mapper ----------------------------------------------------------------------------------

class MapperRig:
    """A mapper on a 10 m × 10 m grid with the vehicle at (5, 5) facing east, and a feeder."""

    def __init__(self, ros, log) -> None:
        from nav_msgs.msg import OccupancyGrid, Odometry
        from sensor_msgs.msg import LaserScan

        from uv_common.ros import LATCHED, RELIABLE_10, SENSOR
        from uv_planning.mapper_node import MapperNode
        self.ros, self.log = ros, log
        self.mapper = ros.add(MapperNode(context=ros.context, parameter_overrides=[
            Parameter('x_min', value=0.0), Parameter('y_min', value=0.0),
            Parameter('x_max', value=10.0), Parameter('y_max', value=10.0),
            Parameter('publish_rate_hz', value=50.0)]))        # a /map after every scan 0.1 s apart
        h = ros.node('feeder')
        self.scan_pub = h.create_publisher(LaserScan, '/scan', SENSOR)
        self.odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
        self.maps = []
        h.create_subscription(OccupancyGrid, '/map', self.maps.append, LATCHED)
        assert ros.spin_until(lambda: self.scan_pub.get_subscription_count()
                              and self.odom_pub.get_subscription_count()
                              and self.mapper.map_pub.get_subscription_count(), 5)
        self.t = T0
        self.maps_before = 0
        self.pose(self.t)

    def odom(self, t_s, x=VEHICLE[0], y=VEHICLE[1], **kw) -> None:
        """Publish one /odom (no wait)."""
        self.odom_pub.publish(odom_msg(t_s, x, y, **kw))

    def pose(self, t_s: float, yaw: float = 0.0, **kw) -> None:
        """Publish a good /odom at ``t_s`` and wait until the mapper holds it (it reads /odom when
        it computes: here it is asked to look, as a scan would)."""
        self.odom(t_s, q=yaw_q(yaw), **kw)
        holds = lambda: self.mapper.take_odom() or self.mapper.mapping.poses.latest_s == pytest.approx(t_s)  # noqa: E731
        assert self.ros.spin_until(holds, 5)

    def scan_msg(self, t_s: float | None = None, ranges=WALL, **fields):
        """A 360-beam scan as laser_geometry reads it (beam i at angle_min + i·increment)."""
        from sensor_msgs.msg import LaserScan
        m = LaserScan()
        m.header.frame_id = fields.pop('frame', 'base_link')
        m.header.stamp = stamp_of(self.t if t_s is None else t_s)
        m.angle_min, m.angle_increment = -math.pi, 2 * math.pi / 360
        m.angle_max = math.pi - m.angle_increment
        m.range_min, m.range_max = 0.1, 10.0
        for k, v in fields.items():
            setattr(m, k, v)
        m.ranges = [float(v) for v in ranges]
        return m

    def send(self, msg) -> str:
        """Publish a scan and wait until the mapper counted it: 'integrated' or 'dropped'."""
        m = self.mapper
        scans, dropped = m.mapping.integrated, m.mapping.dropped
        self.maps_before = len(self.maps)
        self.scan_pub.publish(msg)
        assert self.ros.spin_until(lambda: m.mapping.integrated + m.mapping.dropped > scans + dropped, 5)
        assert m.mapping.integrated + m.mapping.dropped == scans + dropped + 1
        return 'integrated' if m.mapping.integrated > scans else 'dropped'

    def step(self, ranges=WALL, yaw: float = 0.0, **fields) -> str:
        """Odometry 0.1 s on, then a scan at that stamp."""
        self.t = round(self.t + 0.1, 6)
        self.pose(self.t, yaw)
        return self.send(self.scan_msg(ranges=ranges, **fields))

    def grid(self, t_s: float | None = None) -> np.ndarray:
        """The /map published after the last scan sent, stamped ``t_s`` (default: the newest
        odometry's stamp)."""
        t_s = self.t if t_s is None else t_s
        assert self.ros.spin_until(lambda: len(self.maps) > self.maps_before and stamp_s(
            self.maps[-1].header.stamp) == pytest.approx(t_s, abs=1e-6), 5)
        m = self.maps[-1]
        return np.asarray(m.data, np.int8).reshape(m.info.height, m.info.width)

    def alive(self) -> None:
        """The mapper still integrates good scans: four put the wall 3 m ahead into /map (from the
        log-odds floor, −2 + 4 · 0.85 > 1.2, whatever the case left there)."""
        assert [self.step() for _ in range(4)] == ['integrated'] * 4
        assert cells(self.grid(), VEHICLE[0] + 3.0, VEHICLE[1]).max() == 100


def dropped(rig: MapperRig, msg) -> None:
    assert rig.send(msg) == 'dropped'


def integrated(rig: MapperRig, msg) -> None:
    assert rig.send(msg) == 'integrated'


def range_max_huge(rig: MapperRig) -> None:
    """range_max 1e7 once allocated ~48 GB: now the beams stop at the grid and it is quick."""
    t0 = time.monotonic()
    assert rig.step(np.full(360, INF), range_max=1e7) == 'integrated'
    assert time.monotonic() - t0 < 1.0
    assert rig.mapper.mapping.update_ms[-1] < 500.0
    assert np.all(rig.grid()[50, :] == 0)                   # +inf beams cleared to the grid's edges


def invalid_ranges_no_obstacle(value: float):
    def case(rig: MapperRig) -> None:
        """REP-117: below range_min (or negative) is invalid; it once made a ring of obstacles
        and occupied the vehicle's own cell."""
        for _ in range(3):                                  # 3 hits would make any cell occupied
            assert rig.step(np.full(360, value)) == 'integrated'
        g = rig.grid()
        assert not (g == 100).any() and cells(g, *VEHICLE).max() < 100
    return case


def far_future_scan(rig: MapperRig) -> None:
    """Dropped at once (it once stalled the mapper), and later scans are integrated."""
    t0 = time.monotonic()
    dropped(rig, rig.scan_msg(rig.t + 1e5))
    assert time.monotonic() - t0 < 1.0 and len(rig.mapper.mapping.pending) == 0


def laser_geometry_360(rig: MapperRig) -> None:
    """angle_max = +π, one step past the last beam as many drivers publish: accepted, and beam i
    lands at angle_min + i·increment (beam 0 points astern, west)."""
    astern = np.full(360, INF)
    astern[:6] = astern[-5:] = 3.0
    for _ in range(2):
        assert rig.step(astern, angle_max=math.pi) == 'integrated'
    g = rig.grid()
    assert cells(g, VEHICLE[0] - 3.0, VEHICLE[1]).max() == 100 and not (g[:, 60:] == 100).any()


def odom_future_jump(rig: MapperRig) -> None:
    """One /odom at +1e5 s is dropped; the mapper does not latch off (the alive check)."""
    rig.odom(rig.t + 1e5)
    assert rig.ros.spin_until(lambda: rig.mapper.take_odom() or rig.log.has('dropping /odom', 'jumps ahead'), 5)
    assert rig.mapper.mapping.poses.latest_s == pytest.approx(rig.t)


def odom_time_back(rig: MapperRig) -> None:
    """Time going back (a bag played again) resets the history; scans on the new timeline count."""
    rig.t = 1.0
    rig.pose(rig.t)
    assert rig.mapper.mapping.poses._t == [pytest.approx(1.0)]


def odom_dropped(**bad):
    def case(rig: MapperRig) -> None:
        """A bad /odom at (2, 2) between two good ones at (5, 5): scans next to its stamp use (5, 5)."""
        t_bad = round(rig.t + 0.1, 6)
        rig.odom(t_bad, 2.0, 2.0, **bad)
        rig.t = round(rig.t + 0.2, 6)
        rig.pose(rig.t)
        for t_s in (t_bad, t_bad + 0.05):                 # (5.75, 2.75) had it been taken
            integrated(rig, rig.scan_msg(t_s))
        g = rig.grid(t_bad + 0.05)
        assert cells(g, 8.0, 5.0).max() == 100 and cells(g, 5.0, 2.0).max() < 100
    return case


def odom_unnormalised(rig: MapperRig) -> None:
    """A quaternion of norm 2 for yaw 90°: normalised, so the wall ahead lands north."""
    for _ in range(2):
        rig.t = round(rig.t + 0.1, 6)
        rig.odom(rig.t, q=yaw_q(math.pi / 2, scale=2.0))
        assert rig.ros.spin_until(
            lambda: rig.mapper.take_odom() or rig.mapper.mapping.poses.latest_s == pytest.approx(rig.t), 5)
        integrated(rig, rig.scan_msg())
    g = rig.grid()
    assert cells(g, 5.0, 8.0).max() == 100 and cells(g, 8.0, 5.0).max() < 100


MAPPER_CASES = [  # id, what is sent and what must follow, the warning (None: accepted silently)
    ('scan-angle_min-nan', lambda r: dropped(r, r.scan_msg(angle_min=NAN)), ('dropping /scan', 'angle_min')),
    ('scan-angle_min-inf', lambda r: dropped(r, r.scan_msg(angle_min=-INF)), ('dropping /scan', 'angle_min')),
    ('scan-increment-nan', lambda r: dropped(r, r.scan_msg(angle_increment=NAN)), ('dropping /scan', 'increment')),
    ('scan-increment-inf', lambda r: dropped(r, r.scan_msg(angle_increment=INF)), ('dropping /scan', 'increment')),
    ('scan-increment-zero', lambda r: dropped(r, r.scan_msg(angle_increment=0.0)), ('dropping /scan', 'increment')),
    ('scan-angle_max-nan', lambda r: integrated(r, r.scan_msg(angle_max=NAN)), None),   # unused, as laser_geometry
    ('scan-range_max-1e7', range_max_huge, None),
    ('scan-range_max-nan', lambda r: dropped(r, r.scan_msg(range_max=NAN)), ('dropping /scan', 'range limits')),
    ('scan-range_max-negative', lambda r: dropped(r, r.scan_msg(range_max=-1.0)), ('dropping /scan', 'range limits')),
    ('scan-range_min-above-max', lambda r: dropped(r, r.scan_msg(range_min=20.0)), ('dropping /scan', 'range limits')),
    ('scan-ranges-below-range_min', invalid_ranges_no_obstacle(0.05), None),
    ('scan-ranges-negative', invalid_ranges_no_obstacle(-1.0), None),
    ('scan-ranges-nan', invalid_ranges_no_obstacle(NAN), None),
    ('scan-no-ranges', lambda r: dropped(r, r.scan_msg(ranges=[])), ('dropping /scan', 'no ranges')),
    ('scan-wrong-frame', lambda r: dropped(r, r.scan_msg(frame='laser')),
     ('dropping /scan', 'frame "laser" has no mount')),
    ('scan-far-future', far_future_scan, ('dropping /scan', 'after the newest odometry')),
    ('scan-stamp-zero', lambda r: dropped(r, r.scan_msg(0.0)), ('dropping /scan', 'no odometry near its stamp')),
    ('scan-360-beams-to-plus-pi', laser_geometry_360, None),
    ('odom-future-jump', odom_future_jump, ('dropping /odom', 'jumps ahead')),
    ('odom-time-back', odom_time_back, ('/odom time moved', 'reset')),
    ('odom-zero-quaternion', odom_dropped(q=(0.0, 0.0, 0.0, 0.0)), ('dropping /odom', 'zero quaternion')),
    ('odom-nan-quaternion', odom_dropped(q=(0.0, 0.0, NAN, 1.0)), ('dropping /odom', 'non-finite')),
    ('odom-nan-position', odom_dropped(z=NAN), ('dropping /odom', 'non-finite')),
    ('odom-wrong-frame', odom_dropped(frame='odom'), ('dropping /odom', 'frame "odom", want "map"')),
    ('odom-unnormalised-quaternion', odom_unnormalised, ('/odom quaternion has norm 2', 'normalised')),
]


@pytest.mark.parametrize('case, warning', [pytest.param(c, w, id=i) for i, c, w in MAPPER_CASES])
def test_mapper_bad_input(ros, log, case, warning):
    rig = MapperRig(ros, log)
    case(rig)
    if warning is None:
        assert not log.has('[WARN]'), log.read()
    else:
        assert ros.spin_until(lambda: log.has('[WARN]', '[mapper]', *warning), 2), log.read()
    rig.alive()


# ---- the regulator -------------------------------------------------------------------------------

def forward(rpm) -> bool:
    """Both horizontal thrusters ahead, no turn."""
    return rpm[0] > 100.0 and rpm[2] > 100.0 and abs(rpm[0] - rpm[2]) < 50.0


def turning_left(rpm) -> bool:
    return rpm[2] - rpm[0] > 100.0


def turning_right(rpm) -> bool:
    return rpm[0] - rpm[2] > 100.0


class RegulatorRig:
    """A regulator fed /odom at (0, 0), depth 2 m, facing east, at 20 Hz, following a path east."""

    def __init__(self, ros, log) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry, Path
        from std_msgs.msg import Float64MultiArray

        from uv_common.ros import RELIABLE_1, RELIABLE_10
        from uv_control.regulator_node import RegulatorNode
        self.ros, self.log = ros, log
        self.reg = ros.add(RegulatorNode(context=ros.context, parameter_overrides=[
            Parameter('plan_timeout_s', value=60.0)]))           # one path is enough
        h = self.h = ros.node('world')
        self.odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
        self.path_pub = h.create_publisher(Path, '/local_plan', RELIABLE_1)
        self.rpms, self.diags = [], []
        h.create_subscription(Float64MultiArray, '/thrusters/rpm', lambda m: self.rpms.append(list(m.data)), 10)
        h.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, RELIABLE_10)
        self.q = yaw_q(0.0)
        assert ros.spin_until(lambda: self.odom_pub.get_subscription_count()
                              and self.path_pub.get_subscription_count()
                              and self.reg.rpm_pub.get_subscription_count(), 5)
        h.create_timer(0.05, lambda: self.odom_pub.publish(self.odom()))
        self.send_path([[0, 0], [10, 0]])
        assert ros.spin_until(lambda: self.rpms and forward(self.rpms[-1]), 5)

    def odom(self, **kw):
        kw.setdefault('q', self.q)
        return odom_msg(self.h.get_clock().now().to_msg(), 0.0, 0.0, -2.0, **kw)

    def send_path(self, xy, frame='map') -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Path
        m = Path()
        m.header.frame_id = frame
        m.header.stamp = self.h.get_clock().now().to_msg()
        for x, y in xy:
            p = PoseStamped()
            p.header = m.header
            p.pose.position.x, p.pose.position.y, p.pose.position.z = float(x), float(y), -2.0
            p.pose.orientation.w = 1.0
            m.poses.append(p)
        self.path_pub.publish(m)

    def next_rpms(self, n: int) -> list:
        k = len(self.rpms)
        assert self.ros.spin_until(lambda: len(self.rpms) >= k + n, 5)
        return self.rpms[k:k + n]

    def alive(self) -> None:
        """The regulator still follows a good path: one north turns it left."""
        self.q = yaw_q(0.0)
        self.send_path([[0, 0], [0, 10]])
        assert self.ros.spin_until(lambda: self.rpms and turning_left(self.rpms[-1]), 5)


def bad_plan(xy, frame='map'):
    def case(rig: RegulatorRig) -> None:
        """The plan (which points north, so taking it would turn the vehicle) is dropped: the
        regulator keeps driving east on the last good one."""
        rig.send_path(xy, frame)
        assert rig.ros.spin_until(lambda: rig.log.has('dropping /local_plan'), 5)
        assert all(forward(r) for r in rig.next_rpms(5))
    return case


def bad_odom(**bad):
    def case(rig: RegulatorRig) -> None:
        """One bad /odom amid the good ones is dropped; the thrusters stay finite and ahead."""
        rig.odom_pub.publish(rig.odom(**bad))
        assert rig.ros.spin_until(lambda: rig.log.has('dropping /odom'), 5)
        assert all(forward(r) and all(map(math.isfinite, r)) for r in rig.next_rpms(5))
    return case


def unnormalised_odom(rig: RegulatorRig) -> None:
    """Norm-2 quaternions for yaw 90°: normalised, so the path east is to starboard."""
    rig.q = yaw_q(math.pi / 2, scale=2.0)
    assert rig.ros.spin_until(lambda: rig.rpms and turning_right(rig.rpms[-1]), 5)


REGULATOR_CASES = [  # id, what is sent and what must follow, the warning
    ('plan-1e308', bad_plan([[0, 0], [0, 1e308]]), ('dropping /local_plan', 'huge')),
    ('plan-minus-1e308', bad_plan([[0, 0], [-1e308, 1e308]]), ('dropping /local_plan', 'huge')),
    ('plan-nan', bad_plan([[0, 0], [NAN, 10]]), ('dropping /local_plan', 'non-finite')),
    ('plan-inf', bad_plan([[0, 0], [0, INF]]), ('dropping /local_plan', 'non-finite')),
    ('plan-wrong-frame', bad_plan([[0, 0], [0, 10]], 'odom'), ('dropping /local_plan', 'frame "odom"')),
    ('odom-zero-quaternion', bad_odom(q=(0.0, 0.0, 0.0, 0.0)), ('dropping /odom', 'zero quaternion')),
    ('odom-nan-quaternion', bad_odom(q=(NAN, 0.0, 0.0, 1.0)), ('dropping /odom', 'non-finite')),
    ('odom-wrong-frame', bad_odom(frame='odom'), ('dropping /odom', 'want "map"')),
    ('odom-unnormalised-quaternion', unnormalised_odom, ('/odom quaternion has norm 2', 'normalised')),
]


@pytest.mark.parametrize('case, warning', [pytest.param(c, w, id=i) for i, c, w in REGULATOR_CASES])
def test_regulator_bad_input(ros, log, case, warning):
    rig = RegulatorRig(ros, log)
    case(rig)
    assert ros.spin_until(lambda: log.has('[WARN]', '[regulator]', *warning), 2), log.read()
    rig.alive()


# ---- a callback that raises anyway ---------------------------------------------------------------

STATUS_OF = {c.NODE: c for c in (MapperStatus, PlannerStatus, RegulatorStatus, SimulatorStatus)}


def diag_errors(diags, name: str) -> int:
    """The largest ``callback_errors`` a node reported in /diagnostics."""
    kind = STATUS_OF[name]
    vals = [kind.from_diagnostic(s).callback_errors for d in diags for s in d.status if kind.is_from(s)]
    return max(vals, default=0)


def boom(*args, **kwargs):
    raise RuntimeError('boom from the test')


def test_mapper_callback_that_raises_is_logged_counted_and_the_node_keeps_running(ros, log, monkeypatch):
    from diagnostic_msgs.msg import DiagnosticArray

    from uv_common.ros import RELIABLE_10
    rig = MapperRig(ros, log)
    diags = []
    rig.ros.nodes[-1].create_subscription(DiagnosticArray, '/diagnostics', diags.append, RELIABLE_10)
    monkeypatch.setattr(rig.mapper.mapping.map, 'integrate', boom)    # raises inside the /scan or /odom callback
    rig.t = round(rig.t + 0.1, 6)
    rig.pose(rig.t)
    rig.scan_pub.publish(rig.scan_msg())
    assert ros.spin_until(lambda: rig.mapper.callback_errors == 1, 5)
    assert ros.spin_until(lambda: log.has('[ERROR]', '[mapper]', 'raised'), 2)
    assert 'Traceback' in log.read() and 'RuntimeError: boom from the test' in log.read()
    assert ros.spin_until(lambda: diag_errors(diags, 'mapper') == 1, 3)
    monkeypatch.undo()
    rig.alive()


def test_regulator_callback_that_raises_is_logged_counted_throttled_and_the_node_keeps_running(
        ros, log, monkeypatch):
    rig = RegulatorRig(ros, log)
    monkeypatch.setattr(rig.reg.regulator, 'follow', boom)    # raises inside the control timer
    assert ros.spin_until(lambda: rig.reg.callback_errors >= 5, 5)
    assert ros.spin_until(lambda: diag_errors(rig.diags, 'regulator') >= 1, 3)
    assert log.count('raised') == 1                           # throttled: one ERROR line for many
    assert log.has('[ERROR]', '[regulator]', 'raised') and 'RuntimeError: boom from the test' in log.read()
    monkeypatch.undo()
    assert ros.spin_until(lambda: rig.rpms and forward(rig.rpms[-1]), 5)
    rig.alive()


# ---- parameters ----------------------------------------------------------------------------------

def make(ros, module: str, cls: str, overrides=(), cli=(), **kw):
    import importlib
    node_cls = getattr(importlib.import_module(module), cls)
    extra = {'scene_file': str(__import__('conftest').SCENES / 'fig3a.yaml')} if cls == 'VehicleSimNode' else {}
    over = [Parameter(k, value=v) for k, v in {**extra, **dict(overrides)}.items()]
    args = ['--ros-args', *[a for k, v in cli for a in ('-p', f'{k}:={v}')]] if cli else None
    return ros.add(node_cls(context=ros.context, parameter_overrides=over, cli_args=args, **kw))


MAPPER = ('uv_planning.mapper_node', 'MapperNode')
PLANNER = ('uv_planning.planner_node', 'PlannerNode')
REGULATOR = ('uv_control.regulator_node', 'RegulatorNode')
SIM = ('uv_sim.vehicle_sim_node', 'VehicleSimNode')


@pytest.mark.parametrize('node, how, name, value', [
    (MAPPER, 'cli', 'passing_distance_m', 3),               # -p passing_distance_m:=3
    (MAPPER, 'override', 'passing_distance_m', 3),
    (PLANNER, 'cli', 'passing_distance_m', 3),
    (PLANNER, 'override', 'goal_tolerance_m', 1),
    (REGULATOR, 'cli', 'v_max_mps', 1),
    (REGULATOR, 'override', 'surge_kp', 50),
])
def test_integer_literal_for_a_float_parameter_is_taken_as_that_float(ros, node, how, name, value):
    n = make(ros, *node, **{'overrides' if how == 'override' else 'cli': [(name, value)]})
    got = n.get_parameter(name)
    assert got.type_ == Parameter.Type.DOUBLE and got.value == float(value)
    res = n.set_parameters([Parameter(name, value=value + 1)])[0]          # and at runtime
    assert res.successful, res.reason
    assert n.get_parameter(name).value == float(value + 1)
    assert isinstance(n.get_parameter(name).value, float)


def test_mapper_applies_an_integer_passing_distance_at_runtime(ros):
    n = make(ros, *MAPPER)
    assert n.set_parameters([Parameter('passing_distance_m', value=4)])[0].successful
    assert n.mapping.map.config.passing_distance_m == 4.0 and n.mapping.map.max_distance_m == 5.0


@pytest.mark.parametrize('node, values, reason', [
    (MAPPER, {'log_odds_min': 0.0, 'log_odds_max': 0.0, 'free_threshold': 0.0, 'occupied_threshold': 0.0},
     'log_odds_min 0 must be below log_odds_max 0'),                                # each in its range
    (MAPPER, {'free_threshold': 0.0, 'occupied_threshold': 0.0}, 'free_threshold < occupied_threshold'),
    (MAPPER, {'occupied_threshold': 5.0}, 'occupied_threshold <= log_odds_max'),
    (MAPPER, {'free_threshold': -3.0}, 'log_odds_min <= free_threshold'),
    (MAPPER, {'x_min': 30.0}, 'empty'),
    (MAPPER, {'resolution_m': 0.01, 'x_min': -1e5, 'x_max': 1e5, 'window_size_m': 0.0},   # one grid over
         'raise resolution_m'),                                          # the bounds: too large
    (MAPPER, {'log_odds_hit': -1.0}, 'log_odds_hit'),
    (PLANNER, {'heuristic': ''}, 'heuristic'),
    (PLANNER, {'heuristic': 'bogus'}, 'heuristic'),
    (REGULATOR, {'v_max_mps': 0.0}, 'v_max_mps'),
    (SIM, {'scene_file': ''}, 'scene_file'),
    (SIM, {'collision_behavior': 'explode'}, 'collision_behavior'),
])
def test_bad_values_are_refused_at_start_up_with_a_reason(ros, node, values, reason):
    with pytest.raises(ValueError) as exc:                     # ParameterError, or the scene's own error
        make(ros, *node, overrides=values)
    assert reason in str(exc.value), str(exc.value)


def test_inconsistent_mapper_values_raise_parameter_error(ros):
    from uv_common.ros import ParameterError
    with pytest.raises(ParameterError, match='log_odds_min'):
        make(ros, *MAPPER, cli=[('log_odds_min', 1.0), ('log_odds_max', 1.0)])


@pytest.mark.parametrize('node, name, bad, reason', [
    (MAPPER, 'occupied_threshold', 4.0, 'occupied_threshold <= log_odds_max'),   # against the others
    (MAPPER, 'free_threshold', -2.5, 'log_odds_min <= free_threshold'),
    (MAPPER, 'log_odds_max', -1.0, ''),                                        # out of its range
    (MAPPER, 'log_odds_hit', 0.0, ''),
    (MAPPER, 'resolution_m', 0.2, 'read-only'),
    (PLANNER, 'heuristic', 'bogus', 'heuristic'),
    (PLANNER, 'heuristic', '', 'heuristic'),
    (REGULATOR, 'v_max_mps', 100.0, ''),
    (REGULATOR, 'surge_kp', 'fast', ''),                                       # wrong type
])
def test_refused_runtime_change_gives_the_reason_and_keeps_the_old_value(ros, node, name, bad, reason):
    n = make(ros, *node)
    old = n.get_parameter(name).value
    res = n.set_parameters([Parameter(name, value=bad)])[0]
    assert not res.successful and res.reason and reason in res.reason, res.reason
    assert n.get_parameter(name).value == old
