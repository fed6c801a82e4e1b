import math

import numpy as np
import pytest
from conftest import CONFIG, SCENES
from rclpy.parameter import Parameter

from uv_common.ros import ParameterError


def sim_node(ros, **params):
    from uv_sim.vehicle_sim_node import VehicleSimNode
    over = [Parameter('scene_file', value=str(SCENES / 'fig3d.yaml'))]
    over += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(VehicleSimNode(context=ros.context, parameter_overrides=over,
                                  cli_args=['--ros-args', '--params-file', str(CONFIG / 'vehicle_sim.yaml')]))


NODES = {
    'mapper': ('uv_planning.mapper_node', 'MapperNode', {}),
    'planner': ('uv_planning.planner_node', 'PlannerNode', {}),
    'regulator': ('uv_control.regulator_node', 'RegulatorNode', {}),
    'vehicle_sim': ('uv_sim.vehicle_sim_node', 'VehicleSimNode', {'scene_file': str(SCENES / 'fig3d.yaml')}),
}
#: Strings whose parameter declares no choices: another value that is valid.
OTHER_STRING = {'stop': 'continue', 'continue': 'stop', 'octile': 'euclidean', 'radar_link': 'laser',
                '': '1 1'}          # the planner's waypoints: none, then a mission of one


def changed_value(desc, value):
    """A value unlike ``value`` that the parameter's descriptor allows.  Non-zero numbers are
    scaled by one factor (1.1, or 0.9 at the top of the range), which keeps every ordering
    between the values of one file, so constraints across parameters hold as in the file."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, list):                     # a mount's xyz or rpy: every entry moved
        return [float(v) + 0.1 for v in value]
    if isinstance(value, str):
        if desc.additional_constraints.startswith('one of: '):
            return next(c for c in desc.additional_constraints[8:].split(', ') if c != value)
        assert value in OTHER_STRING, f'{desc.name}: give OTHER_STRING an alternative to {value!r}'
        return OTHER_STRING[value]
    rng = (desc.integer_range or desc.floating_point_range)
    lo, hi = (rng[0].from_value, rng[0].to_value) if rng else (-math.inf, math.inf)
    if isinstance(value, int):
        return value + 1 if value + 1 <= hi else value - 1
    if math.isnan(value):
        return 1.0
    if value == 0.0:
        return 0.1 if lo <= 0.1 <= hi else lo + (hi - lo) / 10
    return value * 1.1 if lo <= value * 1.1 <= hi else value * 0.9


def check_config_file_is_read(ros, tmp_path, name):
    """A copy of config/<name>.yaml with every value changed: the node holds the copy's values,
    each unlike its default (so a node that ignored the file would fail)."""
    import importlib

    import yaml
    module, cls, needed = NODES[name]
    node_cls = getattr(importlib.import_module(module), cls)
    over = [Parameter(k, value=v) for k, v in needed.items()]
    plain = ros.add(node_cls(context=ros.context, parameter_overrides=over))
    values = yaml.safe_load((CONFIG / f'{name}.yaml').read_text())[name]['ros__parameters']
    changed = {k: changed_value(plain.describe_parameter(k), v) for k, v in values.items()}
    f = tmp_path / f'{name}.yaml'
    f.write_text(yaml.safe_dump({name: {'ros__parameters': changed}}))
    node = ros.add(node_cls(context=ros.context, parameter_overrides=over,
                            cli_args=['--ros-args', '--params-file', str(f)]))
    for k, v in changed.items():
        default, got = plain.get_parameter(k).value, node.get_parameter(k).value
        assert type(got) is type(v) and (got == v if not isinstance(v, float) else math.isclose(got, v)), (k, got, v)
        assert default != got, (k, default, got)


@pytest.mark.parametrize('name', ['mapper', 'planner', 'regulator'])
def test_config_files_load_through_params_file(ros, tmp_path, name):
    check_config_file_is_read(ros, tmp_path, name)


def test_vehicle_sim_config_loads(ros, tmp_path):
    check_config_file_is_read(ros, tmp_path, 'vehicle_sim')
    node = sim_node(ros)                                     # and the file as shipped loads
    assert node.get_parameter('radar_range_max_m').value == 10.0


def test_out_of_range_parameter_is_refused_at_start_and_at_set(ros, tmp_path):
    from uv_control.regulator_node import RegulatorNode
    f = tmp_path / 'bad.yaml'
    f.write_text('regulator:\n  ros__parameters:\n    v_max_mps: -1.0\n')
    with pytest.raises(ParameterError, match='v_max_mps'):
        RegulatorNode(context=ros.context, cli_args=['--ros-args', '--params-file', str(f)])
    node = ros.add(RegulatorNode(context=ros.context))
    res = node.set_parameters([Parameter('surge_kp', value=-5.0)])
    assert not res[0].successful
    assert 'surge_kp' in res[0].reason or 'range' in res[0].reason
    assert node.get_parameter('surge_kp').value == 40.0
    assert node.set_parameters([Parameter('surge_kp', value=55.0)])[0].successful
    assert node.regulator.cfg.surge_kp == 55.0


def test_vehicle_sim_publishes_odom_scan_clock_fast(ros):
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import Float64MultiArray

    from uv_common.ros import RELIABLE_1, SENSOR
    sim_node(ros, publish_clock=True, real_time_factor=0.0)
    h = ros.node('probe')
    got = {'odom': [], 'scan': [], 'clock': []}
    h.create_subscription(Odometry, '/odom', got['odom'].append, 50)
    h.create_subscription(LaserScan, '/scan', got['scan'].append, SENSOR)
    h.create_subscription(Clock, '/clock', got['clock'].append, 50)
    pub = h.create_publisher(Float64MultiArray, '/thrusters/rpm', RELIABLE_1)
    assert ros.spin_until(lambda: len(got['scan']) >= 3, 20.0)
    pub.publish(Float64MultiArray(data=[1500.0, -750.0, 1500.0]))
    assert ros.spin_until(lambda: got['odom'] and got['odom'][-1].twist.twist.linear.x > 0.2, 20.0)
    od, sc = got['odom'][-1], got['scan'][-1]
    assert (od.header.frame_id, od.child_frame_id, sc.header.frame_id) == ('map', 'base_link', 'radar_link')
    stamp_ns = od.header.stamp.sec * 10**9 + od.header.stamp.nanosec
    assert ros.spin_until(lambda: max(c.clock.sec * 10**9 + c.clock.nanosec for c in got['clock']) >= stamp_ns, 5)
    clock_ns = {c.clock.sec * 10**9 + c.clock.nanosec for c in got['clock']}
    assert stamp_ns in clock_ns                                                  # stamps from /clock
    r = np.array(sc.ranges)
    assert np.isposinf(r).any() and np.all((r >= sc.range_min) | np.isinf(r))   # REP-117
    # real_time_factor 0: as fast as it can (bench/bench.py loop measures how fast).
    assert ros.spin_until(lambda: got['clock'][-1].clock.sec >= 10, 60)


def test_vehicle_sim_holds_time_until_enough_subscribers(ros, log):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    from uv_common.ros import RELIABLE_10, SENSOR
    node = sim_node(ros, publish_clock=True, real_time_factor=0.0, wait_for_subscribers=2)
    first = ros.node('first')
    got = []
    first.create_subscription(Odometry, '/odom', got.append, RELIABLE_10)
    first.create_subscription(LaserScan, '/scan', lambda m: None, SENSOR)
    assert ros.spin_until(lambda: node.odom_pub.get_subscription_count() == 1
                          and node.scan_pub.get_subscription_count() == 1, 5)
    # The tick ran and chose to hold (it logs that once) ...
    assert ros.spin_until(lambda: log.has('holding time at 0'), 5)
    # ... and keeps holding: at real_time_factor 0 its timer has period 0, so each executor
    # iteration runs a tick; 50 of them are 50 ticks that must all hold time at 0.
    for _ in range(50):
        ros.executor.spin_once(timeout_sec=0.01)
    assert node.sim_time_s == 0.0 and not got
    second = ros.node('second')
    second.create_subscription(Odometry, '/odom', lambda m: None, RELIABLE_10)
    second.create_subscription(LaserScan, '/scan', lambda m: None, SENSOR)
    assert ros.spin_until(lambda: got and node.sim_time_s > 0.0, 10)
    assert got[0].header.stamp.sec == 0 and got[0].header.stamp.nanosec > 0   # from the first tick


def test_malformed_rpm_command_is_dropped(ros):
    from std_msgs.msg import Float64MultiArray
    node = sim_node(ros)
    node.on_rpm(Float64MultiArray(data=[1.0, float('nan'), 2.0]))
    node.on_rpm(Float64MultiArray(data=[1.0, 2.0]))
    assert np.all(node.sim.cmd == 0.0)


def make_scan(ranges, frame='base_link', stamp=(1, 0)):
    from sensor_msgs.msg import LaserScan
    m = LaserScan()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.angle_min, m.angle_increment = -math.pi, 2 * math.pi / len(ranges)
    m.angle_max = m.angle_min + m.angle_increment * (len(ranges) - 1)
    m.range_min, m.range_max = 0.1, 10.0
    m.ranges = [float(v) for v in ranges]
    return m


def make_odom(x, y, yaw=0.0, stamp=(1, 0)):
    from nav_msgs.msg import Odometry
    m = Odometry()
    m.header.frame_id, m.child_frame_id = 'map', 'base_link'
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return m


def test_mapper_node_publishes_latched_maps_and_survives_bad_scans(ros):
    from nav_msgs.msg import OccupancyGrid, Odometry
    from sensor_msgs.msg import LaserScan

    from uv_common.ros import LATCHED, RELIABLE_10, SENSOR
    from uv_planning.mapper_node import MapperNode
    mapper = ros.add(MapperNode(context=ros.context, parameter_overrides=[
        Parameter('publish_rate_hz', value=20.0)]))
    h = ros.node('feeder')
    scan_pub = h.create_publisher(LaserScan, '/scan', SENSOR)
    odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    assert ros.spin_until(lambda: mapper.count_publishers('/scan') and scan_pub.get_subscription_count(), 5)
    ranges = np.full(360, np.inf)
    ranges[170:190] = 3.0                                        # a wall 3 m behind (angle ±π)
    for k in range(4):
        odom_pub.publish(make_odom(5.0, 5.0, stamp=(1 + k // 2, 500_000_000 * (k % 2))))
    assert ros.spin_until(lambda: len(mapper.mapping.poses._t) >= 4, 5)
    short = make_scan(ranges[:100])
    short.angle_max = 3.0           # angle_max disagrees: beam i is still at angle_min + i·increment
    sent = [short, make_scan(np.full(360, np.nan), stamp=(1, 0)), make_scan(ranges, frame='laser')]
    sent += [make_scan(ranges, stamp=(1 + k // 2, 500_000_000 * (k % 2))) for k in range(4)]
    for k, msg in enumerate(sent):                               # one at a time: best effort
        scan_pub.publish(msg)
        assert ros.spin_until(lambda k=k: mapper.mapping.integrated + mapper.mapping.dropped > k, 5)
    assert mapper.mapping.integrated == 6 and mapper.mapping.map.occupied.any()
    assert mapper.mapping.dropped == 1                                   # the wrong frame
    late = ros.node('late')
    maps = []
    late.create_subscription(OccupancyGrid, '/costmap', maps.append, LATCHED)
    assert ros.spin_until(lambda: maps and maps[-1].header.stamp.nanosec == 500_000_000, 10)
    assert maps[-1].header.frame_id == 'map' and 100 in np.asarray(maps[-1].data)   # stamped by the scan
    # Which scans it integrated, stamp by stamp, for a late subscriber too (a recorder) ...
    from std_msgs.msg import Header

    from uv_planning.mapper_node import INTEGRATED_QOS, INTEGRATED_TOPIC
    integrated = []
    late.create_subscription(Header, INTEGRATED_TOPIC, integrated.append, INTEGRATED_QOS)
    assert ros.spin_until(lambda: len(integrated) == 6, 10)
    stamps = [(h.stamp.sec, h.stamp.nanosec) for h in integrated]
    assert stamps == [(1, 0), (1, 0), (1, 0), (1, 500_000_000), (2, 0), (2, 500_000_000)]
    # ... and the counts in its typed /diagnostics.
    from diagnostic_msgs.msg import DiagnosticArray

    from uv_common.status import MapperStatus
    diags = []
    late.create_subscription(DiagnosticArray, '/diagnostics', diags.append, RELIABLE_10)
    assert ros.spin_until(lambda: any(MapperStatus.is_from(st) for d in diags for st in d.status), 10)
    st = next(MapperStatus.from_diagnostic(st) for d in diags for st in d.status if MapperStatus.is_from(st))
    assert (st.scans, st.dropped_scans, st.clouds) == (6, 1, 0) and st.occupied_cells > 0


def test_planner_node_plans_and_reports_unreachable(ros):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid, Odometry, Path

    from uv_common.ros import LATCHED, RELIABLE_1, RELIABLE_10
    from uv_planning.conversions import grid_to_msg
    from uv_planning.grid import LETHAL, GridSpec
    from uv_planning.planner_node import PlannerNode
    planner = ros.add(PlannerNode(context=ros.context))
    h = ros.node('feeder')
    cost_pub = h.create_publisher(OccupancyGrid, '/costmap', LATCHED)
    odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    goal_pub = h.create_publisher(PoseStamped, '/goal_pose', RELIABLE_1)
    plans, local, diags = [], [], []
    h.create_subscription(Path, '/plan', plans.append, LATCHED)
    h.create_subscription(Path, '/local_plan', local.append, RELIABLE_1)
    h.create_subscription(DiagnosticArray, '/diagnostics', diags.append, RELIABLE_10)
    spec = GridSpec.from_bounds(0, 0, 10, 10, 0.1)
    cm = np.zeros(spec.shape, np.int8)
    assert ros.spin_until(lambda: goal_pub.get_subscription_count() and odom_pub.get_subscription_count(), 5)
    odom_pub.publish(make_odom(1.0, 1.0))
    assert ros.spin_until(lambda: planner.planner.pose is not None, 5)
    # Stamped by another clock than the odometry: taken at once, at the latest pose.
    cost_pub.publish(grid_to_msg(cm, spec, 'map', h.get_clock().now().to_msg()))
    assert ros.spin_until(lambda: planner.planner.nav.has_map, 5)
    goal = PoseStamped()
    goal.header.frame_id = 'map'
    goal.pose.position.x, goal.pose.position.y = 8.0, 8.0
    goal_pub.publish(goal)
    assert ros.spin_until(lambda: plans and len(plans[-1].poses) > 10 and local and local[-1].poses, 10)
    assert plans[-1].header.frame_id == 'map' and local[-1].header.frame_id == 'map'
    end = plans[-1].poses[-1].pose.position
    assert (end.x, end.y) == pytest.approx((8.0, 8.0))
    cm[:, 50] = LETHAL                                           # wall off the goal
    cost_pub.publish(grid_to_msg(cm, spec, 'map', h.get_clock().now().to_msg()))
    assert ros.spin_until(lambda: plans and len(plans[-1].poses) == 0, 10)
    assert ros.spin_until(lambda: any(s.name == 'planner' and s.level == s.ERROR for d in diags for s in d.status), 10)
    assert planner.planner.nav.failure == 'NoPath'
    assert ros.spin_until(lambda: local and len(local[-1].poses) == 0, 5)


def test_planner_replans_on_costmap_events_once_per_cause(ros):
    """Blocked cell: one replan; moved goal: one, on the next costmap; unchanged map: none."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid, Odometry, Path

    from uv_common.messages import msg_to_path
    from uv_common.ros import LATCHED, RELIABLE_1, RELIABLE_10
    from uv_planning.conversions import grid_to_msg
    from uv_planning.grid import LETHAL, GridSpec
    from uv_planning.planner_node import PlannerNode
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=[
        Parameter('replan_rate_hz', value=1.0),
        Parameter('costmap_timeout_s', value=3600.0)]))             # costmap events only
    h = ros.node('feeder')
    cost_pub = h.create_publisher(OccupancyGrid, '/costmap', LATCHED)
    odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    goal_pub = h.create_publisher(PoseStamped, '/goal_pose', RELIABLE_1)
    plans = []
    h.create_subscription(Path, '/plan', plans.append, 10)
    assert ros.spin_until(lambda: all(p.get_subscription_count() for p in (cost_pub, odom_pub, goal_pub))
                          and planner.count_publishers('/plan') and h.count_publishers('/plan'), 5)
    spec = GridSpec.from_bounds(0, 0, 10, 10, 0.1)

    def event(t_s, cm):
        stamp = (int(t_s), int(round(t_s % 1 * 1e9)))
        odom_pub.publish(make_odom(1.0, 1.0, stamp=stamp))
        assert ros.spin_until(lambda: planner.planner.poses.latest_s == pytest.approx(t_s), 5)
        cost_pub.publish(grid_to_msg(cm, spec, 'map', Time(sec=stamp[0], nanosec=stamp[1])))
        assert ros.spin_until(lambda: planner.planner.nav.costmap_s == pytest.approx(t_s), 5)
        return planner.planner.nav.replans

    def send_goal(x, y, t_s):
        g = PoseStamped()
        g.header.frame_id = 'map'
        g.header.stamp.sec, g.header.stamp.nanosec = int(t_s), int(round(t_s % 1 * 1e9))
        g.pose.position.x, g.pose.position.y = x, y
        goal_pub.publish(g)
        nav = planner.planner.nav
        assert ros.spin_until(lambda: nav.goal is not None and tuple(nav.goal) == (x, y), 5)

    free = np.zeros(spec.shape, np.int8)
    assert event(1.0, free) == 0                                  # no goal yet
    send_goal(8.0, 8.0, 0.0)                                      # stamped 0: planned at once
    assert planner.planner.nav.replans == 1
    assert [event(t, free) for t in (1.5, 2.0, 2.5)] == [1, 1, 1]   # periodic plan at 2.0 not taken
    blocked = free.copy()
    r, c = planner.planner.nav.planner.cells[len(planner.planner.nav.planner.cells) // 2]
    blocked[r - 1:r + 2, c - 1:c + 2] = LETHAL
    assert [event(t, blocked) for t in (3.0, 3.5, 4.0)] == [2, 2, 2]
    send_goal(8.0, 2.0, 4.2)                                      # after the newest costmap ...
    assert planner.planner.nav.replans == 2
    assert [event(t, blocked) for t in (4.5, 5.0, 5.5, 6.0)] == [3, 3, 3, 3]   # ... planned on the next
    assert ros.spin_until(lambda: len(plans) == 3, 5)
    end = plans[-1].poses[-1].pose.position
    assert (end.x, end.y) == pytest.approx((8.0, 2.0))
    cells = np.stack(spec.world_to_cell(*msg_to_path(plans[1])[:, :2].T), axis=1)
    assert not np.any(blocked[cells[:, 0], cells[:, 1]] == LETHAL)


def test_regulator_stops_thrusters_on_stale_odometry(ros):
    from nav_msgs.msg import Odometry, Path
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    from uv_common.messages import path_to_msg
    from uv_common.ros import RELIABLE_1, RELIABLE_10
    from uv_common.status import RegulatorState
    from uv_control.regulator_node import RegulatorNode
    reg = ros.add(RegulatorNode(context=ros.context, parameter_overrides=[
        Parameter('use_sim_time', value=True)]))
    h = ros.node('world')
    clock_pub = h.create_publisher(Clock, '/clock', 10)
    odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    path_pub = h.create_publisher(Path, '/local_plan', RELIABLE_1)
    cmds = []
    h.create_subscription(Float64MultiArray, '/thrusters/rpm', lambda m: cmds.append((sim['t'], list(m.data))), 10)
    sim = {'t': 1.0}
    assert ros.spin_until(lambda: clock_pub.get_subscription_count() and odom_pub.get_subscription_count(), 5)

    seen = {'tick': None, 'cmds': 0}

    def advance(seconds, with_odom):
        end = sim['t'] + seconds
        while sim['t'] < end - 1e-9:
            sim['t'] += 0.01
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(int(round(sim['t'] * 1e9)), 10**9)
            clock_pub.publish(c)
            if with_odom:
                odom_pub.publish(make_odom(0.0, 0.0, stamp=(c.clock.sec, c.clock.nanosec)))
                path_pub.publish(path_to_msg(np.array([[0, 0, -2], [10, 0, -2]], float), 'map',
                                             c.clock))
            assert ros.spin_until(lambda: reg.now_s() >= sim['t'] - 1e-6, 2)
            # The control tick this step makes due has run, and its command has arrived (so each
            # command is labelled with the sim time it was computed at).
            assert ros.spin_until(lambda: reg.timer.time_until_next_call() > 0, 2)
            if reg.last_tick_s != seen['tick']:
                seen['tick'], seen['cmds'] = reg.last_tick_s, seen['cmds'] + 1
            assert ros.spin_until(lambda: len(cmds) >= seen['cmds'], 2)

    advance(1.0, True)
    assert ros.spin_until(lambda: cmds and cmds[-1][1][0] > 100, 5)   # following: thrust ahead
    stop_at = sim['t']
    advance(1.0, False)
    assert ros.spin_until(lambda: cmds and cmds[-1][0] >= stop_at + 0.9, 5)
    later = [c for t, c in cmds if t >= stop_at + 0.5 + 0.06]
    assert later and all(c[0] == 0.0 and c[2] == 0.0 for c in later)
    assert reg.state in (RegulatorState.STALE_ODOMETRY, RegulatorState.WATCHDOG)   # the watchdog may look first
