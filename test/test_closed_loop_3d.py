"""The 3-D system closed loop, in one process under sim time: the paper's □ trap left over the top,
a wall passed under, and a goal walled in at every depth reported unreachable (exit 1).  Judged on the
true geometry: 3-D clearance ≥ the passing distance − 0.1 m, never shallower than ``min_depth_m``.
"""

import pytest
from conftest import CONFIG

from uv_sim.tools.runner import run_scenario

PASSING_M, MIN_DEPTH_M = 2.0, 1.0


@pytest.mark.parametrize('scene', ['box_trap', 'wall_under'])
def test_scene_is_reached_with_3d_clearance(scene):
    r = run_scenario(CONFIG / 'scenes' / '3d' / f'{scene}.yaml', params_dir=CONFIG / '3d', timeout_s=150)
    assert r.reached_goal and not r.collision, r.end_reason
    assert r.min_clearance_m >= PASSING_M - 0.1
    assert r.min_depth_m >= MIN_DEPTH_M - 0.1


def test_enclosed_goal_is_reported_unreachable():
    r = run_scenario(CONFIG / 'scenes' / '3d' / 'enclosed_goal.yaml', params_dir=CONFIG / '3d', timeout_s=150)
    assert not r.reached_goal and not r.collision
    assert r.end_reason.startswith('unreachable'), r.end_reason


@pytest.mark.timeout(900)            # 150 s of sim time: ~100 s wall alone, ~450 s on a loaded machine
def test_long_transit_beyond_the_window_is_reached():
    """A 130 m transit in a 145 m × 40 m scene: the voxel map and the planner's map are 50 m windows
    that roll with the vehicle, the goal lies beyond the window (coarse route refined in it)."""
    r = run_scenario(CONFIG.parent / 'test' / 'scenes' / 'transit_3d_long.yaml', params_dir=CONFIG / '3d',
                     timeout_s=400)
    assert r.reached_goal and not r.collision, r.end_reason
    assert r.min_clearance_m >= PASSING_M - 0.1
    assert r.min_depth_m >= MIN_DEPTH_M - 0.1
