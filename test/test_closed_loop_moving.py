"""Moving obstacles closed loop, in one process under sim time: a vessel head-on and one crossing
from starboard (the give-way case), with the mapper's tracker on ``/obstacles`` and the planner's
time-aware dynamic window.  Judged on the true geometry: the goal reached, no collision, the least
distance to the moving obstacle, each where it was at the same instant, ≥ the passing distance − 0.1 m.
"""

import pytest
from conftest import CONFIG

from uv_sim.tools.runner import run_scenario

PASSING_M = 2.0


@pytest.mark.parametrize('scene, mapper', [('head_on', {}), ('crossing_starboard', {}),
                                           ('head_on', {'log_odds_hit_moving': 0.0})])
def test_moving_obstacle_is_avoided_with_the_passing_distance(scene, mapper):
    # log_odds_hit_moving 0: a moving track's present cells mark nothing in the costmap (only the
    # planner's prediction and soft band keep the vehicle away): head-on still passes.
    r = run_scenario(CONFIG / 'scenes' / 'moving' / f'{scene}.yaml', timeout_s=150,
                     overrides={'mapper': mapper} if mapper else None)
    assert r.reached_goal and not r.collision, r.end_reason
    assert r.min_clearance_moving_m is not None and r.min_clearance_moving_m >= PASSING_M - 0.1
    assert r.min_clearance_m >= PASSING_M - 0.1


@pytest.mark.parametrize('scene, params', [('fig3d', None), ('3d/wall_over', '3d')])
def test_no_moving_track_is_confirmed_in_a_static_scene(scene, params, monkeypatch):
    # The truth: nothing in these scenes moves, so every track the tracker would publish as moving
    # is false. Walls seen for the first time (not static yet, their visible part sliding along
    # them as the vehicle moves) gave 4 (fig3d) and 6 (wall_over) before the motion evidence.
    import uv_planning.mapper as mapper_module
    from uv_planning.tracker import Tracker
    from uv_sim.scene import load_scene

    trackers = []

    class Counted(Tracker):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            trackers.append(self)

    monkeypatch.setattr(mapper_module, 'Tracker', Counted)
    scene_file = CONFIG / 'scenes' / f'{scene}.yaml'
    assert not load_scene(scene_file).moving_indices
    r = run_scenario(scene_file, params_dir=CONFIG / params if params else None, timeout_s=150)
    assert r.reached_goal and not r.collision, r.end_reason
    assert len(trackers) == 1 and trackers[0].last_s > 0.0        # the mapper tracked all along
    assert trackers[0].moving_started == 0
