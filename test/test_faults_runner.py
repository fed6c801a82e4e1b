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

DOWN_AT_S, BACK_AT_S = 8.0, 16.0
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
                         fault_plan=plans)
    trace = plans[0].trace
    moving_before = max(v for t, v in trace if DOWN_AT_S - 6.0 <= t < DOWN_AT_S)
    held = [v for t, v in trace if BACK_AT_S - 2.0 <= t < BACK_AT_S]
    assert moving_before > 0.3, f'{case}: not moving before the fault ({moving_before:.2f} m/s)'
    assert held and max(held) < 0.15, f'{case}: still moving at {max(held):.2f} m/s while {node} was gone'
    assert r.reached_goal and not r.collision, f'{case}: {r}'
    assert r.min_clearance_m >= 2.0 - 0.1, f'{case}: clearance {r.min_clearance_m:.2f} m'
