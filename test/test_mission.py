"""Waypoint missions without ROS: the :class:`uv_planning.mission.Mission` order and tolerances, the
planner flying one on a known grid, the scene's ``waypoints`` validated, and the Nav2 actions'
bookkeeping (:class:`uv_planning.actions.MissionActions`: feedback, cancel, preempt, error codes).

Truth: the waypoints' coordinates and tolerances (geometry: a vehicle placed at a known distance
from each), the grid's extent (a waypoint off it), Nav2 Jazzy's error codes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_planner_inputs import odom, planner_params

from uv_common.status import NavState
from uv_planning.actions import (
    GOAL_OUTSIDE_MAP,
    NO_VALID_WAYPOINTS,
    STOP_ON_MISSED_WAYPOINT,
    ActionConfig,
    ActionKind,
    MissionActions,
    Outcome,
)
from uv_planning.grid import GridSpec
from uv_planning.grid_parts import GridMap
from uv_planning.mission import Mission, MissionError, Waypoint, format_waypoints, parse_waypoints
from uv_planning.planner import Planner
from uv_sim.scene import SceneError, parse_scene

TOL = 0.5          # the planner's goal_tolerance_m in config/planner.yaml (checked below)


# ---- the mission object ----------------------------------------------------------------------

def test_waypoints_are_reached_in_order_each_within_its_own_tolerance():
    m = Mission([Waypoint(10.0, 0.0), Waypoint(10.0, 10.0, tolerance_m=2.0), Waypoint(0.0, 10.0)])
    assert (m.index, m.reached, m.total, m.current) == (0, 0, 3, Waypoint(10.0, 0.0))
    assert m.passed(10.0, 10.0, TOL) is None                 # at waypoint 1 before 0: out of order
    assert m.passed(10.0 - TOL - 0.01, 0.0, TOL) is None      # just outside the default tolerance
    assert m.passed(10.0 - TOL + 0.01, 0.0, TOL) == Waypoint(10.0, 10.0, tolerance_m=2.0)
    assert (m.index, m.reached) == (1, 1)
    assert m.passed(10.0, 10.0 - 2.01, TOL) is None           # its own tolerance: 2 m
    assert m.passed(10.0 + 1.99, 10.0, TOL) == Waypoint(0.0, 10.0)
    assert m.on_last and m.passed(0.0, 10.0, TOL) is None     # the goal is reached as a goal, not passed
    m.finish()
    assert m.done and (m.index, m.reached) == (3, 3) and m.current is None


def test_a_waypoint_is_reached_horizontally_its_depth_is_the_target_depth():
    w = Waypoint(5.0, 5.0, depth_m=6.0)
    assert w.z == -6.0 and Waypoint(5.0, 5.0).z == 0.0     # z 0: keep the depth (/goal_pose's rule)
    m = Mission([w, Waypoint(9.0, 9.0)])
    assert m.passed(5.3, 5.0, TOL) is not None                # 0.3 m off horizontally, at any depth


def test_the_waypoints_parameter_reads_back_what_is_written_and_refuses_bad_groups():
    wps = [Waypoint(100.0, 0.0), Waypoint(100.0, 100.0, 6.0, 2.0), Waypoint(-3.5, 1e-3, None, 1.5)]
    assert parse_waypoints(format_waypoints(wps)) == wps
    assert parse_waypoints('100 0; 100 100 6 2; -3.5 0.001 nan 1.5') == wps
    assert parse_waypoints('') == [] and parse_waypoints(' ; ') == []
    for text, words in [('1', 'waypoint 0'), ('1 2; 3', 'waypoint 1'), ('1 x', 'not a number'),
                        ('1 2 -1', 'depth_m'), ('1 2 nan 0', 'tolerance_m'), ('inf 2', 'not finite'),
                        ('1 2 3 4 5', 'waypoint 0')]:
        with pytest.raises(MissionError, match=words):
            parse_waypoints(text)
    with pytest.raises(MissionError):
        Mission([])


# ---- the planner flies a mission ------------------------------------------------------------------

def grid_planner() -> Planner:
    """A 2-D planner with a free 30 m x 30 m costmap (origin 0, 0) and the vehicle at (1, 1)."""
    p = planner_params('2d')
    assert p['goal_tolerance_m'] == TOL
    planner = Planner(p)
    planner.odometry(odom(1.0, 1.0, 2.0), 0.0)
    spec = GridSpec.from_bounds(0.0, 0.0, 30.0, 30.0, 0.1)
    planner.map(0.0, GridMap(np.zeros(spec.shape, np.int8), spec), 0.0)
    return planner


def at(planner: Planner, x: float, y: float, t_s: float) -> list:
    """The vehicle at (x, y) at ``t_s``: the planner's outputs for that odometry."""
    return planner.odometry(odom(x, y, 2.0, t_s), t_s)


def test_the_planner_moves_on_past_each_waypoint_and_reports_it():
    planner = grid_planner()
    out = planner.start_mission([Waypoint(10.0, 1.0), Waypoint(10.0, 10.0, tolerance_m=2.0), Waypoint(1.0, 10.0)])
    np.testing.assert_allclose(out.plan[-1], [10.0, 1.0])    # planned at once to the first
    st = planner.status()
    assert (st.waypoint_index, st.waypoints_total, st.waypoints_reached) == (0, 3, 0)
    at(planner, 1.0, 10.0, 0.1)                              # at the goal before the others: nothing
    planner.step(0.1)
    assert tuple(planner.nav.goal) == (10.0, 1.0)
    (out,) = at(planner, 9.7, 1.0, 0.2)                      # 0.3 m short of waypoint 0: moved on at once
    assert tuple(planner.nav.goal) == (10.0, 10.0) and planner.nav.tolerance_m == 2.0
    assert out.plan is not None and len(out.plan) and np.allclose(out.plan[-1], [10.0, 10.0])   # a new plan
    assert any('waypoint 0 reached' in e.text for e in out.events) and out.diagnostics
    at(planner, 11.5, 9.0, 0.3)                              # 1.8 m from waypoint 1 (its tolerance 2 m)
    planner.step(0.3)
    assert tuple(planner.nav.goal) == (1.0, 10.0) and planner.nav.tolerance_m == TOL
    at(planner, 1.2, 10.0, 0.4)                              # at the goal, still: reached
    planner.step(0.4)
    st = planner.status()
    assert st.state is NavState.REACHED and planner.mission.done
    assert (st.waypoint_index, st.waypoints_total, st.waypoints_reached) == (3, 3, 3)


def test_a_waypoint_off_the_map_stops_the_mission_and_the_vehicle():
    planner = grid_planner()
    planner.start_mission([Waypoint(5.0, 5.0), Waypoint(40.0, 5.0)])
    (out,) = at(planner, 5.0, 5.0, 0.1)
    assert planner.mission_failure.startswith('(40, 5) m is outside the map')
    assert planner.nav.goal is None and len(out.plan) == 0 and len(out.local) == 0        # stop, hold depth
    assert len(planner.step(0.2).local) == 0                                               # and it stays so
    st = planner.status()
    assert st.state is NavState.WAITING and 'waypoint 1 refused' in st.message and st.waypoints_reached == 1


# ---- the scene's waypoints ---------------------------------------------------------------------

SCENE = {'bounds': {'x_min': 0, 'y_min': -10, 'x_max': 50, 'y_max': 10}, 'start': {'x': 1, 'y': 0},
         'obstacles': [{'type': 'circle', 'center': [30.0, 0.0], 'radius': 1.0}]}


def test_scene_waypoints_are_visited_before_the_goal_and_the_goal_may_be_left_out():
    s = parse_scene({**SCENE, 'goal': {'x': 40, 'y': 0},
                     'waypoints': [{'x': 10, 'y': 0}, {'x': 20, 'y': 5, 'depth': 6.0, 'tolerance_m': 2.0}]}, 'w.yaml')
    assert s.waypoints_given and s.mission == [Waypoint(10.0, 0.0), Waypoint(20.0, 5.0, 6.0, 2.0), Waypoint(40.0, 0.0)]
    s = parse_scene({**SCENE, 'waypoints': [{'x': 10, 'y': 0}, {'x': 20, 'y': 5, 'tolerance_m': 2.0}]}, 'w.yaml')
    assert s.mission == [Waypoint(10.0, 0.0), Waypoint(20.0, 5.0, None, 2.0)] and (s.goal.x, s.goal.y) == (20, 5)
    s = parse_scene({**SCENE, 'goal': {'x': 40, 'y': 0}}, 'w.yaml')
    assert not s.waypoints_given and s.mission == [Waypoint(40.0, 0.0)]


@pytest.mark.parametrize('bad, where', [
    ({'x': 10}, 'waypoints[1]: missing field "y"'),
    ({'x': 10, 'y': 0, 'tol': 1}, "waypoints[1]: unknown field(s) ['tol']"),
    ({'x': 60, 'y': 0}, 'waypoints[1]: (60, 0) lies outside the bounds'),
    ({'x': 10, 'y': 0, 'tolerance_m': 0}, 'waypoints[1].tolerance_m: must be > 0'),
    ({'x': 10, 'y': 0, 'depth': -1}, 'waypoints[1].depth: must be >= 0'),
    ({'x': 10, 'y': math.nan}, 'waypoints[1].y: must be a finite number'),
    ({'x': 30, 'y': 0.5}, 'obstacles[0]: contains the waypoints[1]'),
    (7, 'waypoints[1]: must be a mapping'),
])
def test_a_bad_waypoint_is_refused_naming_the_file_its_index_and_field(bad, where):
    with pytest.raises(SceneError) as e:
        parse_scene({**SCENE, 'waypoints': [{'x': 3, 'y': 0}, bad]}, 'w.yaml')
    assert str(e.value).startswith(f'w.yaml: {where}'), str(e.value)
    assert '\n' not in str(e.value)
    with pytest.raises(SceneError, match='w.yaml: waypoints: must be a list'):
        parse_scene({**SCENE, 'waypoints': {'x': 1}}, 'w.yaml')
    with pytest.raises(SceneError, match='missing field "goal"'):
        parse_scene(SCENE, 'w.yaml')                                # neither goal nor waypoints


# ---- the actions' bookkeeping ------------------------------------------------------------------

def served(planner: Planner) -> MissionActions:
    return MissionActions(planner, ActionConfig(action_abort_after_s=1.0))


def test_feedback_follows_the_vehicle_and_the_path_and_the_mission_succeeds():
    planner = grid_planner()
    acts = served(planner)
    out, ended = acts.start('a', ActionKind.FOLLOW_WAYPOINTS, [Waypoint(1.0, 20.0), Waypoint(9.0, 9.0),
                                                              Waypoint(20.0, 1.0)], 10.0, goal_index=1)
    assert ended == [] and acts.kind == 'follow_waypoints' and tuple(planner.nav.goal) == (9.0, 9.0)
    fb = acts.feedback(12.5)
    assert (fb.x, fb.y, fb.z) == (1.0, 1.0, -2.0) and fb.navigation_time_s == pytest.approx(2.5)
    assert fb.current_waypoint == 1                                   # an index into the goal's poses
    assert fb.distance_remaining_m == pytest.approx(8.0 * math.sqrt(2.0), rel=0.02)   # the free diagonal
    at(planner, 9.0, 9.0, 13.0)
    planner.step(13.0)
    assert acts.tick(13.0) == [] and acts.feedback(13.0).current_waypoint == 2
    at(planner, 20.0, 1.0, 14.0)
    planner.step(14.0)
    assert acts.tick(14.0) == [('a', acts_end(Outcome.SUCCEEDED))] and acts.served is None


def acts_end(outcome: Outcome):
    from uv_planning.actions import GoalEnd
    return GoalEnd(outcome)


def test_cancel_stops_the_vehicle_and_a_new_goal_preempts_the_old_one():
    planner = grid_planner()
    acts = served(planner)
    acts.start('a', ActionKind.NAVIGATE_TO_POSE, [Waypoint(20.0, 20.0)], 0.0)
    _, ended = acts.start('b', ActionKind.FOLLOW_WAYPOINTS, [Waypoint(5.0, 20.0), Waypoint(9.0, 9.0)], 1.0)
    assert [(k, e.outcome, e.error_code) for k, e in ended] == [('a', Outcome.ABORTED, 0)]   # as Nav2 does
    assert 'preempted' in ended[0][1].error_msg and tuple(planner.nav.goal) == (5.0, 20.0)
    assert acts.cancel('a') == (acts.cancel('a')[0], [])               # not the goal served: nothing
    out, ended = acts.cancel('b')
    assert [(k, e.outcome) for k, e in ended] == [('b', Outcome.CANCELED)]
    assert len(out.plan) == 0 and len(out.local) == 0 and planner.nav.goal is None   # stop, hold depth
    assert len(planner.step(2.0).local) == 0 and planner.nav.state is NavState.WAITING
    # A /goal_pose preempts an action goal too.
    acts.start('c', ActionKind.NAVIGATE_TO_POSE, [Waypoint(20.0, 20.0)], 3.0)
    planner.goal(10.0, 10.0, 0.0, 0.0)
    assert [(k, e.outcome) for k, e in acts.tick(3.1)] == [('c', Outcome.ABORTED)]


def test_goals_that_cannot_be_flown_end_with_nav2s_error_codes():
    planner = grid_planner()
    acts = served(planner)
    _, ended = acts.start('off', ActionKind.NAVIGATE_TO_POSE, [Waypoint(40.0, 5.0)], 0.0)
    (key, end), = ended
    assert (key, end.outcome, end.error_code) == ('off', Outcome.ABORTED, GOAL_OUTSIDE_MAP)
    assert '(40, 5) m is outside the map' in end.error_msg and acts.served is None
    _, ended = acts.start('nan', ActionKind.NAVIGATE_TO_POSE, [Waypoint(math.nan, 5.0)], 0.0)
    assert ended[0][1].error_code == GOAL_OUTSIDE_MAP and 'not finite' in ended[0][1].error_msg
    _, ended = acts.start('none', ActionKind.FOLLOW_WAYPOINTS, [], 0.0)
    assert ended[0][1].error_code == NO_VALID_WAYPOINTS
    # FollowWaypoints: the waypoint missed, in missed_waypoints, as Nav2's follower with stop_on_failure.
    _, ended = acts.start('wp', ActionKind.FOLLOW_WAYPOINTS, [Waypoint(5.0, 5.0), Waypoint(40.0, 5.0)], 0.0)
    assert ended == []
    at(planner, 5.0, 5.0, 0.5)
    planner.step(0.5)
    (key, end), = acts.tick(0.5)
    assert (key, end.error_code) == ('wp', STOP_ON_MISSED_WAYPOINT)
    assert [(m.index, m.x, m.y, m.error_code) for m in end.missed] == [(1, 40.0, 5.0, GOAL_OUTSIDE_MAP)]


def test_a_plan_that_keeps_failing_ends_the_goal_after_the_grace_time_with_no_valid_path():
    from uv_planning.grid import LETHAL
    planner = grid_planner()
    acts = served(planner)
    acts.start('g', ActionKind.NAVIGATE_TO_POSE, [Waypoint(20.0, 20.0)], 0.0)
    spec = GridSpec.from_bounds(0.0, 0.0, 30.0, 30.0, 0.1)
    walled = np.zeros(spec.shape, np.int8)
    walled[:, 100] = LETHAL                                          # a wall at x = 10 m: no way through
    planner.map(1.0, GridMap(walled, spec), 1.0)
    at(planner, 1.0, 1.0, 1.0)                                       # the map is planned on at its pose
    assert planner.nav.failure == 'NoPath'
    assert acts.tick(1.0) == [] and acts.tick(1.9) == []             # the map may open again meanwhile
    (key, end), = acts.tick(2.0)
    assert (end.outcome, end.error_code) == (Outcome.ABORTED, 208)   # ComputePathToPose NO_VALID_PATH
