"""Moving obstacles closed loop, in one process under sim time: a vessel head-on and one crossing
from starboard (the give-way case), with the mapper's tracker on ``/obstacles`` and the planner's
time-aware dynamic window.  Judged on the true geometry: the goal reached, no collision, the least
distance to the moving obstacle, each where it was at the same instant, ≥ the passing distance − 0.1 m.
"""

import pytest
from conftest import CONFIG

from uv_sim.tools.runner import run_scenario

PASSING_M = 2.0


@pytest.mark.parametrize('scene', ['head_on', 'crossing_starboard'])
def test_moving_obstacle_is_avoided_with_the_passing_distance(scene):
    r = run_scenario(CONFIG / 'scenes' / 'moving' / f'{scene}.yaml', timeout_s=150)
    assert r.reached_goal and not r.collision, r.end_reason
    assert r.min_clearance_moving_m is not None and r.min_clearance_moving_m >= PASSING_M - 0.1
    assert r.min_clearance_m >= PASSING_M - 0.1
