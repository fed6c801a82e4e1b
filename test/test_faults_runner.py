"""Faults while driving through ``run_as_processes(faults=...)`` (issue 24): the mapper killed and
restarted (the planner's stale-costmap stop, a fresh map after it); ``test_faults.py`` covers the
regulator stopped or killed and the planner killed.
The vehicle stops while a node it needs is gone (the planner's and regulator's stale-input
rules), then reaches the goal once the node is back, without passing an obstacle closer than the
passing distance.  The nodes run as processes (``run_as_processes``) at 3× real time.
"""

from __future__ import annotations

import pytest
from conftest import SCENES

from uv_sim.tools.runner import Fault, run_as_processes

DOWN_AT_S, BACK_AT_S = 6.0, 14.0     # after the vehicle first goes at MOVING_MPS (a loaded machine starts slowly)
MOVING_MPS = 0.3
CASES = {   # node, the fault and its undoing
    'mapper killed, restarted': ('mapper', 'kill', 'restart'),
}


@pytest.mark.timeout(180)
@pytest.mark.parametrize('case', list(CASES))
def test_vehicle_stops_while_a_node_is_gone_then_reaches_the_goal(tmp_path, case):
    node, down, back = CASES[case]
    plans: list = []
    r = run_as_processes(SCENES / 'fig3a.yaml', real_time_factor=3.0, timeout_s=120.0, wall_timeout_s=150.0,
                         log_dir=tmp_path, faults=[Fault(DOWN_AT_S, node, down), Fault(BACK_AT_S, node, back)],
                         fault_plan=plans, faults_after_mps=MOVING_MPS)
    plan = plans[0]
    assert plan.t0_s is not None, f'{case}: the vehicle never went at {MOVING_MPS} m/s'
    down_s, back_s = plan.t0_s + DOWN_AT_S, plan.t0_s + BACK_AT_S
    moving_before = max(v for t, v in plan.trace if down_s - 6.0 <= t < down_s)
    held = [v for t, v in plan.trace if back_s - 2.0 <= t < back_s]
    assert moving_before > 0.3, f'{case}: not moving before the fault ({moving_before:.2f} m/s)'
    assert held and max(held) < 0.15, f'{case}: still moving at {max(held):.2f} m/s while {node} was gone'
    assert r.reached_goal and not r.collision, f'{case}: {r}'
    assert r.min_clearance_m >= 2.0 - 0.1, f'{case}: clearance {r.min_clearance_m:.2f} m'
