"""A waypoint mission in the closed loop: the planner gets the scene's mission as its ``waypoints``
parameter (both run modes), the vehicle visits the waypoints in order, and the result counts them.

Truth: the vehicle's true trajectory against each waypoint's position and tolerance, in order, and
the true obstacle geometry (clearance).
"""

from __future__ import annotations

import math

from conftest import TEST_SCENES

from uv_planning.mission import parse_waypoints
from uv_sim.scene import load_scene
from uv_sim.tools.run_config import scenario_parameters
from uv_sim.tools.runner import run_scenario

SCENE = TEST_SCENES / 'three_waypoints.yaml'
TOL = 0.5                                 # the planner's goal_tolerance_m (config/planner.yaml)


def test_both_run_modes_give_the_planner_the_scenes_mission():
    scene = load_scene(SCENE)
    for rtf in (0.0, 10.0):                               # in one process; as processes (-p waypoints:=...)
        text = scenario_parameters(scene, SCENE, rtf, None)['planner']['waypoints']
        assert parse_waypoints(text) == scene.mission
    assert 'waypoints' not in scenario_parameters(load_scene(TEST_SCENES / 'narrow_gap.yaml'), SCENE, 0.0, None)[
        'planner']                                         # a goal alone goes on /goal_pose, as before


def test_a_mission_of_three_waypoints_is_flown_in_order_with_clearance():
    scene = load_scene(SCENE)
    r = run_scenario(SCENE, timeout_s=200.0)
    assert r.reached_goal and not r.collision, r.to_json()
    assert (r.waypoints_reached, r.waypoints_total) == (3, 3), r.to_json()
    assert r.min_clearance_m >= 2.0, r.to_json()
    # The truth: the first time the vehicle is within each waypoint's tolerance, in order.
    k, times = 0, []
    for t, x, y, _z, _v in r.trajectory:
        w = scene.mission[k]
        if math.hypot(x - w.x, y - w.y) <= w.tolerance(TOL) + 1e-6:
            times.append(t)
            k += 1
            if k == len(scene.mission):
                break
    assert len(times) == 3 and times == sorted(times), times
    # Waypoint 1 (tolerance 1.5 m) is passed through, not stopped at: no stop before the goal.
    moving = [v for t, *_xyz, v in r.trajectory if times[0] <= t <= times[1] + 2.0]
    assert min(moving) > 0.3, min(moving)


def test_the_replay_of_a_mission_makes_the_same_plans(tmp_path):
    from uv_sim.tools.replay import replay_planning
    no_tracks = {'mapper': {'track_moving_obstacles': False}}     # as test_bags: plans a function of the stamps
    r = run_scenario(SCENE, timeout_s=200.0, bag_dir=tmp_path / 'bag', overrides=no_tracks)
    assert r.reached_goal and r.waypoints_reached == 3, r.to_json()
    report = replay_planning(tmp_path / 'bag', timeout_s=300.0, scene_file=SCENE, overrides=no_tracks)
    assert report.plans_recorded >= 3                              # one per waypoint at least
    if report.inputs_complete:
        assert report.plans_equal == report.plans_recorded <= report.plans_replayed, report.first_plan_difference
    else:
        assert report.recorder_missed and report.explanation()
