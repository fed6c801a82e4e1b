"""The planner node's Nav2 actions through rclpy's ActionClient in a private Context:
``/navigate_to_pose`` and ``/follow_waypoints`` accept goals, send feedback, stop the vehicle on a
cancel (and, with the whole system in one process, the true vehicle comes to rest at its depth),
let a new goal preempt the old one, and fail with Nav2's error codes; the example client.

Truth: the vehicle's pose the test publishes (the feedback's pose, the waypoint it is at), the
straight-line distance on a free grid (the distance remaining), the grid's extent (off the map),
Nav2 Jazzy's error codes; an empty ``/local_plan`` is the stop-and-hold-depth command.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIG, SCENES
from rclpy.parameter import Parameter

WAIT_S = 20.0


@pytest.fixture
def rig(ros):
    """The planner on a free 10 m x 10 m costmap, the vehicle where ``rig.pose`` says (published at
    20 Hz), the action clients, and what the planner publishes.
    """
    from action_msgs.msg import GoalStatus  # noqa: F401 - the fixture's users compare with it
    from nav2_msgs.action import FollowWaypoints, NavigateToPose
    from nav_msgs.msg import OccupancyGrid, Odometry, Path
    from rclpy.action import ActionClient

    from uv_common.ros import LATCHED, RELIABLE_1, RELIABLE_10
    from uv_planning.conversions import grid_to_msg
    from uv_planning.grid import GridSpec
    from uv_planning.planner_node import PlannerNode

    class Rig:
        pass

    r = Rig()
    r.ros = ros
    r.planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=[
        Parameter('action_feedback_rate_hz', value=10.0), Parameter('action_abort_after_s', value=1.0)]))
    h = r.h = ros.node('mission_client')
    r.pose = [1.0, 1.0]
    odom_pub = h.create_publisher(Odometry, '/odom', RELIABLE_10)
    cost_pub = h.create_publisher(OccupancyGrid, '/costmap', LATCHED)
    r.local = []
    h.create_subscription(Path, '/local_plan', r.local.append, RELIABLE_1)

    def publish_odom():
        m = Odometry()
        m.header.frame_id, m.child_frame_id = 'map', 'base_link'
        m.header.stamp = h.get_clock().now().to_msg()
        m.pose.pose.position.x, m.pose.pose.position.y = r.pose
        m.pose.pose.position.z = -2.0
        m.pose.pose.orientation.w = 1.0
        odom_pub.publish(m)

    h.create_timer(0.05, publish_odom)
    spec = GridSpec.from_bounds(0, 0, 10, 10, 0.1)
    assert ros.spin_until(lambda: odom_pub.get_subscription_count() and cost_pub.get_subscription_count(), 5)
    assert ros.spin_until(lambda: r.planner.planner.pose is not None, 5)
    cost_pub.publish(grid_to_msg(np.zeros(spec.shape, np.int8), spec, 'map', h.get_clock().now().to_msg()))
    assert ros.spin_until(lambda: r.planner.planner.nav.has_map, 5)
    r.nav = ActionClient(h, NavigateToPose, '/navigate_to_pose')
    r.wps = ActionClient(h, FollowWaypoints, '/follow_waypoints')
    assert ros.spin_until(lambda: r.nav.server_is_ready() and r.wps.server_is_ready(), 5)
    return r


def pose_stamped(x: float, y: float, frame: str = 'map'):
    from geometry_msgs.msg import PoseStamped
    p = PoseStamped()
    p.header.frame_id = frame
    p.pose.position.x, p.pose.position.y = x, y
    p.pose.orientation.w = 1.0
    return p


def send(ros, client, goal, feedback: list):
    """Send ``goal``; the accepted goal handle (the feedback goes into ``feedback``)."""
    fut = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
    assert ros.spin_until(fut.done, WAIT_S)
    handle = fut.result()
    assert handle.accepted
    return handle


def result_of(ros, handle):
    fut = handle.get_result_async()
    assert ros.spin_until(fut.done, WAIT_S)
    return fut.result()


def navigate_goal(x: float, y: float, frame: str = 'map'):
    from nav2_msgs.action import NavigateToPose
    return NavigateToPose.Goal(pose=pose_stamped(x, y, frame))


def waypoints_goal(points, goal_index: int = 0):
    from nav2_msgs.action import FollowWaypoints
    return FollowWaypoints.Goal(poses=[pose_stamped(x, y) for x, y in points], goal_index=goal_index)


def test_feedback_arrives_a_new_goal_preempts_and_a_cancel_stops_the_vehicle(rig):
    from action_msgs.msg import GoalStatus

    from uv_common.status import NavState
    fb1: list = []
    first = send(rig.ros, rig.nav, navigate_goal(8.0, 8.0), fb1)
    assert rig.ros.spin_until(lambda: len(fb1) >= 3, WAIT_S)
    f = fb1[-1]
    p = f.current_pose
    assert p.header.frame_id == 'map' and (p.pose.position.x, p.pose.position.y, p.pose.position.z) == (1.0, 1.0, -2.0)
    assert f.distance_remaining == pytest.approx(7.0 * math.sqrt(2.0), rel=0.03)      # the free diagonal
    times = [x.navigation_time.sec + x.navigation_time.nanosec * 1e-9 for x in fb1]
    assert times == sorted(times) and times[-1] > 0.0
    assert rig.planner.planner_status().action == 'navigate_to_pose'
    # A FollowWaypoints goal preempts it: the first ends aborted, as Nav2 ends a preempted goal.
    fb2: list = []
    second = send(rig.ros, rig.wps, waypoints_goal([(2.0, 8.0), (8.0, 2.0)]), fb2)
    assert result_of(rig.ros, first).status == GoalStatus.STATUS_ABORTED
    assert rig.ros.spin_until(lambda: fb2 and fb2[-1].current_waypoint == 0, WAIT_S)
    rig.pose[:] = [2.1, 7.9]                                       # at waypoint 0: on to waypoint 1
    assert rig.ros.spin_until(lambda: fb2[-1].current_waypoint == 1, WAIT_S)
    st = rig.planner.planner.status()
    assert (st.waypoint_index, st.waypoints_total, st.waypoints_reached) == (1, 2, 1)
    assert rig.ros.spin_until(lambda: rig.local and len(rig.local[-1].poses) > 0, WAIT_S)   # driving
    cancel = second.cancel_goal_async()
    assert rig.ros.spin_until(cancel.done, WAIT_S) and len(cancel.result().goals_canceling) == 1
    assert result_of(rig.ros, second).status == GoalStatus.STATUS_CANCELED
    n = len(rig.local)
    assert rig.ros.spin_until(lambda: len(rig.local) >= n + 3, WAIT_S)
    assert all(len(m.poses) == 0 for m in rig.local[n:])          # stop and hold depth, every period
    assert rig.planner.planner.nav.state is NavState.WAITING and rig.planner.planner_status().action == 'none'


def test_goals_that_cannot_be_flown_end_aborted_with_nav2s_error_codes(rig):
    from action_msgs.msg import GoalStatus
    res = result_of(rig.ros, send(rig.ros, rig.nav, navigate_goal(40.0, 5.0), []))
    assert res.status == GoalStatus.STATUS_ABORTED and res.result.error_code == 204     # GOAL_OUTSIDE_MAP
    assert 'outside the map' in res.result.error_msg
    res = result_of(rig.ros, send(rig.ros, rig.nav, navigate_goal(5.0, 5.0, frame='odom'), []))
    assert res.result.error_code == 202 and 'frame "odom"' in res.result.error_msg     # TF_ERROR
    res = result_of(rig.ros, send(rig.ros, rig.wps, waypoints_goal([]), []))
    assert res.status == GoalStatus.STATUS_ABORTED and res.result.error_code == 602    # NO_VALID_WAYPOINTS
    res = result_of(rig.ros, send(rig.ros, rig.wps, waypoints_goal([(5.0, 5.0), (math.nan, 2.0)]), []))
    assert res.result.error_code == 603                                                 # STOP_ON_MISSED_WAYPOINT
    (missed,) = res.result.missed_waypoints
    assert missed.waypoint_index == 1 and missed.error_code == 204 and 'not finite' in missed.error_msg
    assert rig.planner.planner.nav.goal is None                  # nothing left to drive to


def test_follow_waypoints_succeeds_once_each_is_reached_in_order_and_goal_pose_preempts(rig):
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import PoseStamped

    from uv_common.ros import RELIABLE_1
    fb: list = []
    handle = send(rig.ros, rig.wps, waypoints_goal([(9.0, 9.0), (5.0, 5.0), (2.0, 8.0)], goal_index=1), fb)
    for k, place in enumerate([(5.0, 5.2), (2.0, 8.0)], start=1):
        assert rig.ros.spin_until(lambda k=k: fb and fb[-1].current_waypoint == k, WAIT_S)
        rig.pose[:] = place
    res = result_of(rig.ros, handle)
    assert res.status == GoalStatus.STATUS_SUCCEEDED and res.result.error_code == 0
    assert len(res.result.missed_waypoints) == 0
    # /goal_pose keeps working, and preempts an action goal.
    handle = send(rig.ros, rig.nav, navigate_goal(8.0, 2.0), [])
    pub = rig.h.create_publisher(PoseStamped, '/goal_pose', RELIABLE_1)
    assert rig.ros.spin_until(lambda: pub.get_subscription_count() > 0, 5)
    pub.publish(pose_stamped(8.0, 8.0))
    assert result_of(rig.ros, handle).status == GoalStatus.STATUS_ABORTED
    assert tuple(rig.planner.planner.nav.goal) == (8.0, 8.0)


CLIENT = [sys.executable, str(Path(__file__).resolve().parents[1] / 'scripts' / 'mission_client.py')]


@pytest.mark.parametrize('args', [['1,x'], ['1'], ['1,2', '--timeout-s', '-1'], ['nan,2']])
def test_the_example_client_refuses_bad_input_with_one_line(args):
    p = subprocess.run(CLIENT + args, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert p.stderr.startswith('mission_client: ') or 'usage' in p.stderr


def test_the_example_client_flies_a_mission_and_cancels_it_on_ctrl_c(rig):
    def run(points, interrupt_at=None):
        proc = subprocess.Popen(CLIENT + points + ['--server-wait-s', '20'], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        interrupted = False
        try:
            deadline = time.monotonic() + 60.0
            while proc.poll() is None and time.monotonic() < deadline:
                rig.ros.executor.spin_once(timeout_sec=0.05)
                m = rig.planner.planner.mission
                if m is not None and m.current is not None and rig.planner.actions.served is not None:
                    if interrupt_at is not None and m.index == interrupt_at:
                        if not interrupted:
                            proc.send_signal(signal.SIGINT)
                            interrupted = True          # the vehicle stays where it is from now on
                    elif interrupt_at is None or m.index < interrupt_at:
                        rig.pose[:] = [m.current.x, m.current.y]            # the vehicle gets there
            assert proc.poll() is not None, 'the client did not end'
            return proc.returncode, proc.stdout.read()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()

    code, out = run(['5,5', '8,2'])
    assert code == 0 and 'heading for waypoint 1 of 2' in out and 'mission succeeded' in out, out
    code, out = run(['2,8', '8,8', '8,2'], interrupt_at=1)
    assert code == 1 and 'canceling the mission' in out and 'canceled' in out, out
    assert rig.planner.planner.nav.goal is None and rig.planner.planner.nav.holding      # stopped, holding depth


def test_a_cancel_stops_the_simulated_vehicle_which_holds_its_depth(ros):
    """The whole system in one process (as run_scenario builds it), a NavigateToPose goal across
    fig3a, cancelled at full speed: the true vehicle comes to rest at its depth and stays there.
    """
    from action_msgs.msg import GoalStatus
    from nav2_msgs.action import NavigateToPose
    from rclpy.action import ActionClient

    from uv_common import cdr
    from uv_control.regulator_node import RegulatorNode
    from uv_planning.mapper_node import MapperNode
    from uv_planning.planner_node import PlannerNode
    from uv_sim.tools.run_config import load_scene_input, scenario_parameters
    from uv_sim.tools.runner import wire_in_process
    from uv_sim.tools.warmup import warm_kernels
    from uv_sim.vehicle_sim_node import VehicleSimNode
    scene_file = SCENES / 'fig3a.yaml'
    scene = load_scene_input(scene_file)
    params = scenario_parameters(scene, scene_file, 0.0, None)
    warm_kernels(False, scene)
    nodes = []
    for name, cls in (('vehicle_sim', VehicleSimNode), ('mapper', MapperNode), ('planner', PlannerNode),
                      ('regulator', RegulatorNode)):
        nodes.append(ros.add(cls(context=ros.context, cli_args=['--ros-args', '--params-file',
                                                                  str(CONFIG / f'{name}.yaml')],
                                 parameter_overrides=[Parameter(k, value=v) for k, v in params[name].items()])))
    wire_in_process(nodes)
    truth = []                                           # (t [s], x, y, depth [m], speed [m/s])

    def on_odom(data: bytes) -> None:
        f = cdr.read_odometry(data)
        truth.append((f.sec + f.nanosec * 1e-9, f.pose[0], f.pose[1], -f.pose[2], math.hypot(*f.twist[:2])))

    nodes[0].odom_taps.append(on_odom)
    client = ActionClient(ros.node('mission_client'), NavigateToPose, '/navigate_to_pose')
    assert ros.spin_until(lambda: client.server_is_ready() and truth, WAIT_S)
    handle = send(ros, client, navigate_goal(scene.goal.x, scene.goal.y), [])
    assert ros.spin_until(lambda: truth[-1][4] > 0.8, 60.0), truth[-1]          # at about full speed
    t_cancel = truth[-1][0]
    cancel = handle.cancel_goal_async()
    assert ros.spin_until(cancel.done, WAIT_S) and len(cancel.result().goals_canceling) == 1
    assert ros.spin_until(lambda: truth[-1][0] > t_cancel + 20.0, 60.0)
    assert result_of(ros, handle).status == GoalStatus.STATUS_CANCELED
    after = [s for s in truth if s[0] >= t_cancel]
    rest = [s for s in after if s[0] >= t_cancel + 10.0]
    assert max(s[4] for s in rest) < 0.1, max(s[4] for s in rest)                 # at rest ...
    assert math.dist(rest[0][1:3], rest[-1][1:3]) < 0.5                           # ... and staying there
    assert max(abs(s[3] - scene.start.depth) for s in after) < 0.3                # at its depth
    assert math.dist(after[0][1:3], (scene.goal.x, scene.goal.y)) > 5.0            # far from the goal

