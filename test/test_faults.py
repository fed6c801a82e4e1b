"""Faults while driving, with the four nodes as processes: a node stopped (SIGSTOP) or killed
(SIGKILL) while the vehicle moves; the vehicle stops, and after SIGCONT or a restart it goes on
and reaches the goal.

One drive of ``fig3a`` (the simulator owning time at 3x real time), the faults one after the other
(one row of :data:`FAULTS` each).  The truth is the simulator's own ``/odom``: "moving" is a
horizontal speed above 0.3 m/s, "stopped" below 0.05 m/s (thrust off: the drag stops the vehicle),
"reached" within 0.6 m of the scene's goal and slower than 0.1 m/s.  The nodes talk over UDP
loopback (:data:`uv_common.ros.KILLABLE_PROCESS_ENV`): with Fast DDS's shared memory, a SIGKILL
can leave ``/odom`` silent for the others (seen once on a loaded CI machine: the vehicle stopped
and the probe's last ``/odom`` stood for 120 s).
"""

from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass

import pytest
from conftest import SCENES
from test_exit_codes import Proc

MOVING_MPS, STOPPED_MPS = 0.3, 0.05


@dataclass(frozen=True)
class Fault:
    """What happens to which node, and how it comes back ('cont': SIGCONT, 'restart': a new process)."""

    node: str
    sig: signal.Signals
    back: str


FAULTS = [
    Fault('regulator', signal.SIGSTOP, 'cont'),       # its last command stands: the simulator's timeout
    Fault('planner', signal.SIGKILL, 'restart'),      # no /local_plan: the regulator's plan timeout
    Fault('regulator', signal.SIGKILL, 'restart'),
]


@pytest.mark.timeout(240)
def test_a_node_stopped_or_killed_while_driving_stops_the_vehicle_which_then_reaches_the_goal(ros):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry

    from uv_common.ros import KILLABLE_PROCESS_ENV, LATCHED, RELIABLE_10
    from uv_sim.scene import load_scene
    scene = load_scene(SCENES / 'fig3a.yaml')
    procs = {name: Proc(name, KILLABLE_PROCESS_ENV) for name in ('vehicle_sim', 'mapper', 'planner', 'regulator')}
    h = ros.node('fault_probe')
    odom: list[tuple[float, float, float]] = []          # x, y [m], horizontal speed [m/s]
    odom_wall_s = [0.0]                                   # when the last /odom came [s, monotonic]

    def on_odom(m: Odometry) -> None:
        odom.append((m.pose.pose.position.x, m.pose.pose.position.y,
                     math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y)))
        odom_wall_s[0] = time.monotonic()
    h.create_subscription(Odometry, '/odom', on_odom, RELIABLE_10)
    goal = PoseStamped()
    goal.header.frame_id = 'map'
    goal.pose.position.x, goal.pose.position.y = scene.goal.x, scene.goal.y
    goal.pose.orientation.w = 1.0
    h.create_publisher(PoseStamped, '/goal_pose', LATCHED).publish(goal)

    def speed() -> float:
        return odom[-1][2] if odom else 0.0

    def reached() -> bool:
        return bool(odom) and math.hypot(odom[-1][0] - scene.goal.x, odom[-1][1] - scene.goal.y) < 0.6 \
            and speed() < 0.1

    try:
        for i, f in enumerate(FAULTS):
            assert ros.spin_until(lambda: speed() > MOVING_MPS, 60), (i, f, speed(), procs[f.node].lines[-5:])
            procs[f.node].proc.send_signal(f.sig)
            assert ros.spin_until(lambda: speed() < STOPPED_MPS, 15), (i, f, speed())
            assert not reached(), (i, f)                 # stopped by the fault, not at the goal
            if f.back == 'cont':
                procs[f.node].proc.send_signal(signal.SIGCONT)
            else:
                procs[f.node].proc.wait(10)
                procs[f.node] = Proc(f.node, KILLABLE_PROCESS_ENV)
        assert ros.spin_until(reached, 120), (odom[-1] if odom else None, len(odom),
                                              f'last /odom {time.monotonic() - odom_wall_s[0]:.1f} s ago',
                                              {n: p.lines[-8:] for n, p in procs.items()})
    finally:
        for p in procs.values():
            if p.proc.poll() is None:
                p.proc.send_signal(signal.SIGCONT)
                p.proc.kill()
                p.proc.wait()
