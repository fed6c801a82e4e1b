"""The planner node against bad and missing input: grids that change, malformed costmaps, stale
inputs, goals in another frame, refused parameters, a restart.  Each case: the node is alive
afterwards (it still plans), the warning was given, and the behaviour."""

import math
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from test_nodes import make_odom

from uv_common.status import Level, NavState

SPEC_KW = dict(origin_x=0.0, origin_y=0.0, resolution=0.1, width=100, height=100)


class Logs:
    """Stands in for the node's logger: records (level, text)."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def _add(self, level, msg, **_):
        self.lines.append((level, msg))

    def debug(self, msg, **kw):
        self._add('debug', msg)

    def info(self, msg, **kw):
        self._add('info', msg)

    def warning(self, msg, **kw):
        self._add('warning', msg)

    warn = warning

    def error(self, msg, **kw):
        self._add('error', msg)

    def said(self, level, text):
        return any(lv == level and text in t for lv, t in self.lines)


class Rig:
    """A planner and a feeder node: /costmap, /odom, /goal_pose in; /plan, /local_plan, /diagnostics out."""

    def __init__(self, ros, goal_qos=None, **params):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import OccupancyGrid, Odometry, Path

        from uv_common.ros import LATCHED, RELIABLE_1, RELIABLE_10
        self.ros = ros
        self.planner = self.start_planner(**params)
        h = self.h = ros.node('feeder')
        self.cost_pub = h.create_publisher(OccupancyGrid, '/costmap', LATCHED)
        self.odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
        self.goal_pub = h.create_publisher(PoseStamped, '/goal_pose', goal_qos or RELIABLE_1)
        self.plans, self.local, self.diags = [], [], []
        h.create_subscription(Path, '/plan', self.plans.append, 10)
        h.create_subscription(Path, '/local_plan', self.local.append, 10)
        h.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, RELIABLE_10)
        inputs = (self.odom_pub, self.goal_pub) + ((self.cost_pub,) if params.get('mode') != '3d' else ())
        assert ros.spin_until(lambda: all(p.get_subscription_count() for p in inputs)
                              and h.count_publishers('/local_plan') and h.count_publishers('/plan'), 5)

    def start_planner(self, **params):
        from uv_planning.planner_node import PlannerNode
        node = self.ros.add(PlannerNode(context=self.ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()]))
        self.logs = Logs()
        node._logger = self.logs
        return node

    def now(self):
        return self.h.get_clock().now()

    def odom(self, x=1.0, y=1.0):
        self.odom_pub.publish(make_odom(x, y, stamp=self.stamp()))

    def stamp(self):
        t = self.now().to_msg()
        return t.sec, t.nanosec

    def costmap(self, values=None, stamp=None, **spec_kw):
        from builtin_interfaces.msg import Time

        from uv_planning.conversions import grid_to_msg
        from uv_planning.grid import GridSpec
        spec = GridSpec(**{**SPEC_KW, **spec_kw})
        values = np.zeros(spec.shape, np.int8) if values is None else values
        sec, ns = stamp or self.stamp()
        msg = grid_to_msg(values, spec, 'map', Time(sec=sec, nanosec=ns))
        msg.info.resolution = spec_kw.get('resolution', msg.info.resolution)   # also NaN, 0, < 0
        return msg

    def goal(self, x, y, frame='map', z=0.0):
        from geometry_msgs.msg import PoseStamped
        g = PoseStamped()
        g.header.frame_id = frame
        g.pose.position.x, g.pose.position.y, g.pose.position.z = x, y, z
        self.goal_pub.publish(g)

    def spin_with_odom(self, condition, timeout_s=5.0, costmaps=False):
        """Spin, sending odometry at about 50 Hz (and costmaps at 10 Hz), until ``condition()``."""
        import time
        last = [0.0, 0.0]

        def tick():
            if time.monotonic() - last[0] >= 0.02:
                self.odom()
                last[0] = time.monotonic()
            if costmaps and time.monotonic() - last[1] >= 0.1:
                self.cost_pub.publish(self.costmap())
                last[1] = time.monotonic()
            return condition()
        return self.ros.spin_until(tick, timeout_s)

    def status(self):
        """The planner's latest diagnostics (PlannerStatus), None before the first."""
        from uv_common.status import PlannerStatus
        for d in reversed(self.diags):
            for s in d.status:
                if PlannerStatus.is_from(s):
                    return PlannerStatus.from_diagnostic(s)
        return None

    def stale_input(self):
        """The latest diagnostics' stale input, None before the first."""
        st = self.status()
        return st.stale_input if st is not None else None

    def stopped(self):
        return bool(self.local) and len(self.local[-1].poses) == 0

    def moving(self):
        return bool(self.local) and len(self.local[-1].poses) > 2

    def following_a_goal(self, x=8.0, y=8.0):
        """Odometry, a costmap, a goal: a plan and local plans."""
        self.odom()
        assert self.ros.spin_until(lambda: self.planner.planner.pose is not None, 5)
        self.cost_pub.publish(self.costmap())
        assert self.spin_with_odom(lambda: self.planner.planner.nav.has_map)
        self.goal(x, y)
        assert self.spin_with_odom(lambda: self.plans and len(self.plans[-1].poses) > 10 and self.moving())


def end_of(path_msg):
    p = path_msg.poses[-1].pose.position
    return p.x, p.y


def test_costmap_of_another_size_resolution_or_origin_is_planned_on(ros):
    from uv_planning.grid import GridSpec
    rig = Rig(ros, costmap_timeout_s=3600.0)
    rig.following_a_goal()
    for spec_kw in ({'resolution': 0.2, 'width': 50, 'height': 50},       # coarser
                    {'origin_x': -5.0, 'origin_y': -5.0, 'width': 200, 'height': 200},
                    {'width': 0, 'height': 0},                              # 0 × 0: no plan
                    {}):                                                    # back to the first
        n = len(rig.plans)
        rig.cost_pub.publish(rig.costmap(**spec_kw))
        assert rig.spin_with_odom(lambda n=n: len(rig.plans) > n), spec_kw
        spec = GridSpec(**{**SPEC_KW, **spec_kw})
        got = rig.planner.planner.nav.planner.spec                                          # float32 in the message
        assert (got.width, got.height, got.origin_x, got.origin_y) == (spec.width, spec.height, spec.origin_x,
                                                                       spec.origin_y)
        assert got.resolution == pytest.approx(spec.resolution)
        if spec.width:
            assert end_of(rig.plans[-1]) == pytest.approx((8.0, 8.0))
            cells = np.array([spec.world_to_cell(p.pose.position.x, p.pose.position.y) for p in rig.plans[-1].poses])
            assert spec.in_bounds(cells[:, 0], cells[:, 1]).all()
        else:
            assert len(rig.plans[-1].poses) == 0 and rig.planner.planner.nav.failure == 'GoalRefused'  # off a 0×0 map
            assert rig.spin_with_odom(rig.stopped)
    assert rig.spin_with_odom(rig.moving)                                   # alive, and on its way again


@pytest.mark.parametrize('field, value, says', [
    ('resolution', 0.0, 'resolution'),
    ('resolution', -0.1, 'resolution'),
    ('resolution', math.nan, 'resolution'),
    ('origin_x', math.nan, 'origin'),
])
def test_costmap_of_bad_geometry_is_dropped_with_a_warning(ros, field, value, says):
    rig = Rig(ros, costmap_timeout_s=3600.0)
    rig.following_a_goal()
    bad = rig.costmap()
    if field == 'resolution':
        bad.info.resolution = value
    else:
        bad.info.origin.position.x = value
    rig.cost_pub.publish(bad)
    assert rig.spin_with_odom(lambda: rig.planner.dropped['costmap'] == 1)
    assert rig.logs.said('warning', f'dropping /costmap: {says}')
    n = len(rig.plans)
    walled = np.zeros((100, 100), np.int8)
    walled[:, 50] = 100
    rig.cost_pub.publish(rig.costmap(walled))                              # alive: a good map is planned on
    assert rig.spin_with_odom(lambda: len(rig.plans) > n and rig.planner.planner.nav.failure == 'NoPath')


def test_mapper_that_stops_publishing_stops_the_vehicle_until_it_is_back(ros):
    rig = Rig(ros, costmap_timeout_s=0.4, control_rate_hz=20.0)
    rig.following_a_goal()
    assert rig.spin_with_odom(lambda: rig.planner.planner.nav.costmap_regular, costmaps=True)   # a mapper
    assert rig.spin_with_odom(lambda: rig.stopped() and rig.stale_input() == 'costmap')
    st = rig.status()
    assert st.level == Level.ERROR and st.state is NavState.FOLLOWING   # ERROR; the goal is kept
    assert rig.logs.said('warning', 'no costmap for 0.4 s')
    rig.cost_pub.publish(rig.costmap())                                     # the mapper is back
    assert rig.spin_with_odom(lambda: rig.moving() and rig.stale_input() == 'none')


def test_a_static_map_keeps_the_vehicle_going(ros):
    rig = Rig(ros, costmap_timeout_s=0.2, control_rate_hz=20.0)
    rig.following_a_goal()                                                  # one costmap only
    n = len(rig.local)
    t0 = time.monotonic()                                                   # past 5 timeouts
    assert rig.spin_with_odom(lambda: len(rig.local) > n + 5 and time.monotonic() - t0 > 1.0, 10.0)
    assert all(len(m.poses) > 2 for m in rig.local[n:])
    assert rig.planner.planner.nav.stale is None and not rig.planner.planner.nav.costmap_regular
    # The diagnostic comes at 1 Hz: wait (with a deadline) for one that reports the inputs.
    assert rig.spin_with_odom(lambda: rig.stale_input() == 'none')


def test_stale_odometry_stops_the_vehicle(ros):
    rig = Rig(ros, costmap_timeout_s=3600.0, odom_timeout_s=0.3, control_rate_hz=20.0)
    rig.following_a_goal()
    assert ros.spin_until(lambda: rig.stopped() and rig.stale_input() == 'odometry', 5)
    assert rig.status().level == Level.ERROR and rig.logs.said('warning', 'no odometry for 0.3 s')
    assert rig.spin_with_odom(rig.moving)                                   # odometry back: moving again


# One row a class of goal the planner cannot take (the 2-D map is 10 m × 10 m at the origin): how it
# is counted, what the warning says; after each, a good goal is taken and planned to.
GOAL_ROWS = [
    # (x, y, z, frame), counter, words of the warning
    ((8.0, 8.0, 0.0, 'odom'), 'dropped_goals', 'dropping /goal_pose: frame "odom"'),
    ((math.nan, 8.0, 0.0, 'map'), 'refused_goals', 'not finite'),
    ((8.0, math.inf, 0.0, 'map'), 'refused_goals', 'not finite'),
    ((8.0, 8.0, math.nan, 'map'), 'refused_goals', 'not finite'),
    ((1e9, 8.0, 0.0, 'map'), 'refused_goals', '(1e+09, 8) m is outside the map'),
    ((-3.0, 5.0, 0.0, 'map'), 'refused_goals', '(-3, 5) m is outside the map (x 0 .. 10 m, y 0 .. 10 m)'),
    ((5.0, 10.5, 0.0, 'map'), 'refused_goals', 'outside the map'),
]


@pytest.mark.parametrize('goal, counter, words', GOAL_ROWS, ids=[str(r[0]) for r in GOAL_ROWS])
def test_a_goal_it_cannot_take_is_refused_with_a_reason_and_the_node_goes_on(ros, goal, counter, words):
    rig = Rig(ros, costmap_timeout_s=3600.0)
    rig.odom()
    rig.cost_pub.publish(rig.costmap())
    assert rig.spin_with_odom(lambda: rig.planner.planner.nav.has_map)
    rig.goal(8.0, 2.0)                                                      # a goal being followed ...
    assert rig.spin_with_odom(lambda: rig.plans and end_of(rig.plans[-1]) == pytest.approx((8.0, 2.0)))
    n_plans = len(rig.plans)
    rig.goal(*goal[:2], frame=goal[3], z=goal[2])                           # ... then the bad one
    assert rig.spin_with_odom(lambda: getattr(rig.status(), counter, 0) == 1 if rig.status() else False)
    st = rig.status()
    assert rig.logs.said('warning', words), rig.logs.lines
    if counter == 'refused_goals':
        assert words.split(' (x')[0] in st.goal_refused and st.level == Level.OK    # still following
        assert not any('GoalOccupied' in t or 'cell' in t for lv, t in rig.logs.lines if lv != 'debug')
    nav = rig.planner.planner.nav
    assert tuple(nav.goal) == (8.0, 2.0) and nav.failure is None and len(rig.plans) == n_plans   # the old goal stays
    rig.goal(2.0, 8.0)                                                      # a later good goal is taken
    assert rig.spin_with_odom(lambda: rig.plans and end_of(rig.plans[-1]) == pytest.approx((2.0, 8.0)))
    assert rig.spin_with_odom(lambda: rig.status() is not None and rig.status().goal_refused == 'none')


def test_parameter_changes_are_validated_before_they_are_accepted(ros):
    from rclpy.parameter_client import AsyncParameterClient
    rig = Rig(ros, costmap_timeout_s=3600.0)
    client = AsyncParameterClient(rig.h, 'planner')
    assert client.wait_for_services(5.0)

    def set_remote(name, value):                                            # as `ros2 param set` does
        future = client.set_parameters([Parameter(name, value=value)])
        assert ros.spin_until(future.done, 5)
        return future.result().results[0]

    res = set_remote('heuristic', 'bogus')
    assert not res.successful and 'bogus' in res.reason and 'octile' in res.reason
    assert rig.planner.get_parameter('heuristic').value == 'octile'
    for name in ('goal_x', 'goal_y'):                                       # start-up only
        res = set_remote(name, 3.0)
        assert not res.successful and 'read-only' in res.reason
    assert set_remote('heuristic', 'euclidean').successful
    assert rig.planner.planner.nav.planner.astar.heuristic == 'euclidean'
    assert set_remote('control_rate_hz', 20.0).successful
    assert rig.planner.timer.timer_period_ns == 50_000_000
    rig.following_a_goal()                                                  # alive


def test_restarted_planner_gets_a_latched_goal_again(ros):
    from uv_common.ros import LATCHED
    rig = Rig(ros, goal_qos=LATCHED, costmap_timeout_s=3600.0)
    rig.goal(8.0, 8.0)
    assert ros.spin_until(lambda: rig.planner.planner.nav.goal is not None, 5)
    ros.executor.remove_node(rig.planner)
    ros.nodes.remove(rig.planner)
    rig.planner.destroy_node()
    second = rig.start_planner(costmap_timeout_s=3600.0)                    # restarted after the goal
    assert ros.spin_until(lambda: second.planner.nav.goal is not None, 5)
    assert tuple(second.planner.nav.goal) == (8.0, 8.0)
    rig.planner = second
    rig.odom()
    rig.cost_pub.publish(rig.costmap())
    assert rig.spin_with_odom(lambda: rig.plans and end_of(rig.plans[-1]) == pytest.approx((8.0, 8.0)) and rig.moving())


# The 3-D node's inputs it cannot take, one row a class: the topic, the message's fields, the counter
# (the Planner's or the node's), the words of the warning.
BAD_3D_ROWS = [
    ('/altitude', dict(range=1000.0), 'dropped_altitudes', 'dropping /altitude: range 1000 m outside'),
    ('/altitude', dict(range=math.nan), 'dropped_altitudes', 'no distance measured'),
    ('/altitude', dict(range=-math.inf), 'dropped_altitudes', 'no distance measured'),
    ('/altitude', dict(range=-1.0), 'dropped_altitudes', 'outside'),
    ('/altitude', dict(range=0.0), 'dropped_altitudes', 'outside'),
    ('/altitude', dict(range=0.05), 'dropped_altitudes', 'outside'),                 # below min_range
    ('/altitude', dict(frame='somewhere'), 'dropped_altitudes', 'frame "somewhere"'),
    ('/altitude', dict(max_range=math.nan), 'dropped_altitudes', 'limits'),
    ('/voxel_map', dict(point=(math.nan, 1.0, -2.0)), 'dropped_costmaps', 'not finite'),
    ('/voxel_map', dict(point=(math.inf, 1.0, -2.0)), 'dropped_costmaps', 'not finite'),
]


@pytest.mark.filterwarnings('error::RuntimeWarning')
def test_3d_inputs_it_cannot_take_are_dropped_counted_and_warned_and_the_node_goes_on(ros):
    from sensor_msgs.msg import PointCloud2, Range

    from uv_common.ros import LATCHED, SENSOR
    from uv_planning.conversions import xyz_cloud
    rig = Rig(ros, mode='3d', min_depth_m=0.0, costmap_timeout_s=3600.0)
    alt_pub = rig.h.create_publisher(Range, '/altitude', SENSOR)
    vox_pub = rig.h.create_publisher(PointCloud2, '/voxel_map', LATCHED)
    assert ros.spin_until(lambda: alt_pub.get_subscription_count() and vox_pub.get_subscription_count(), 5)
    node = rig.planner

    def count(name):
        return node.planner.dropped_altitudes if name == 'dropped_altitudes' else node.dropped['costmap']

    for topic, fields, counter, words in BAD_3D_ROWS:
        before = count(counter)
        if topic == '/altitude':
            msg = Range()
            msg.header.frame_id = fields.get('frame', 'base_link')
            msg.min_range, msg.max_range = 0.1, fields.get('max_range', 50.0)
            msg.range = fields.get('range', 5.0)
            pub = alt_pub
        else:
            msg = xyz_cloud(np.array([fields['point'], (5.0, 5.0, -3.0)]), rig.now().to_msg(), 'map')
            pub = vox_pub
        last = [0.0]

        def sent_and_counted(pub=pub, msg=msg, before=before, counter=counter, last=last):
            if time.monotonic() - last[0] > 0.2:                           # best effort: send until taken
                pub.publish(msg)
                last[0] = time.monotonic()
            return count(counter) > before
        assert rig.spin_with_odom(sent_and_counted), (topic, fields)
        assert rig.logs.said('warning', words), (topic, fields, rig.logs.lines[-3:])
    assert node.planner.nav.planner.deepest_seabed_m == -math.inf and not node.planner.nav.has_map
    assert node.callback_errors == 0
    assert rig.spin_with_odom(lambda: rig.status() is not None and rig.status().dropped_altitudes >= 8
                              and rig.status().dropped_costmaps >= 2)
    vox_pub.publish(xyz_cloud(np.array([(5.0, 5.0, -3.0)]), rig.now().to_msg(), 'map'))   # alive: a good map
    rig.goal(8.0, 8.0, z=-2.0)
    assert rig.spin_with_odom(lambda: rig.plans and len(rig.plans[-1].poses)
                              and (rig.plans[-1].poses[-1].pose.position.x, rig.plans[-1].poses[-1].pose.position.y,
                                   rig.plans[-1].poses[-1].pose.position.z) == pytest.approx((8.0, 8.0, -2.0)))


def test_an_odom_flood_is_bounded_counted_and_warned_and_the_node_goes_on(ros):
    from uv_planning.planner_node import ODOM_QUEUE
    rig = Rig(ros, costmap_timeout_s=3600.0)
    rig.following_a_goal()
    msgs = [make_odom(1.0, 1.0, stamp=rig.stamp()) for _ in range(5 * ODOM_QUEUE)]
    sent = [False]

    def flooded():
        if not sent[0]:                                     # between two control ticks (10 Hz)
            for m in msgs:
                rig.odom_pub.publish(m)
            sent[0] = True
        return rig.planner.dropped['odom_full'] >= 1
    assert ros.spin_until(flooded, 5)
    assert rig.logs.said('warning', f'its queue of {ODOM_QUEUE} was full')
    assert rig.spin_with_odom(lambda: rig.status() is not None and rig.status().odom_queue_full >= 1)
    assert rig.planner.planner.poses.latest_s is not None and rig.planner.callback_errors == 0
    rig.goal(2.0, 8.0)                                                      # alive: a new goal is planned to
    assert rig.spin_with_odom(lambda: rig.plans and end_of(rig.plans[-1]) == pytest.approx((2.0, 8.0)))


@pytest.mark.parametrize('goal_x, goal_y', [(math.inf, 5.0), (5.0, -math.inf), (5.0, math.nan), (1e9, 5.0)])
def test_a_start_up_goal_it_cannot_take_is_refused_with_a_warning(ros, goal_x, goal_y):
    rig = Rig(ros, goal_x=goal_x, goal_y=goal_y, costmap_timeout_s=3600.0)
    rig.odom()
    rig.cost_pub.publish(rig.costmap())
    assert rig.spin_with_odom(lambda: rig.status() is not None and rig.status().refused_goals == 1)
    # (its warning went to the node's own logger: the Rig's takes over after start-up)
    assert 'not finite' in rig.status().goal_refused or 'outside the map' in rig.status().goal_refused
    rig.goal(8.0, 8.0)                                                      # a good goal after it
    assert rig.spin_with_odom(lambda: rig.plans and rig.plans[-1].poses
                              and end_of(rig.plans[-1]) == pytest.approx((8.0, 8.0)))


def test_obstacles_are_taken_and_a_malformed_message_is_dropped_and_counted(ros):
    from nav2_dynamic_msgs.msg import ObstacleArray

    from uv_common.ros import RELIABLE_10
    from uv_planning.track_messages import tracks_to_msg
    from uv_planning.tracks import Track, TrackSet
    rig = Rig(ros)
    pub = rig.h.create_publisher(ObstacleArray, '/obstacles', RELIABLE_10)
    now_s = rig.now().nanoseconds * 1e-9
    good = tracks_to_msg(TrackSet.of(now_s, [Track(4, now_s, (5.0, 5.0, 0.0), (0.5, 0.0, 0.0), 1.0)]))
    bad = tracks_to_msg(TrackSet.of(now_s, [Track(5, now_s, (5.0, 5.0, 0.0), (0.5, 0.0, 0.0), 1.0)]), frame_id='odom')
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    pub.publish(bad)
    assert ros.spin_until(lambda: rig.planner.dropped['obstacles'] == 1)
    assert rig.logs.said('warning', 'dropping /obstacles: frame "odom"')
    pub.publish(good)
    assert ros.spin_until(lambda: len(rig.planner.planner.nav.moving.tracks) == 1)
    assert rig.planner.planner.nav.moving.tracks.tracks[0].id == 4
    st = rig.planner.planner.status()
    assert st.tracks == 1
