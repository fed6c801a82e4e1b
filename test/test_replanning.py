import numpy as np

from uv_planning.dwa import DwaConfig
from uv_planning.grid import LETHAL, GridSpec
from uv_planning.grid_parts import FlatClearance, GridMap, GridPlanner
from uv_planning.navigator import Navigator, NavigatorConfig
from uv_planning.replanning import ReplanPolicy, path_blocked


def test_policy_reasons_and_switch_margin():
    pol = ReplanPolicy(rate_hz=1.0, deviation_m=1.0, switch_margin=0.1)
    pol.last_plan_s = 0.0
    assert pol.reasons(0.5, False, False, 0.0, False) == []
    assert pol.reasons(1.0, False, False, 0.0, False) == ['periodic']
    assert pol.reasons(0.5, True, False, 0.0, False) == ['goal']
    assert pol.reasons(0.5, False, True, 2.0, False) == ['blocked', 'deviation']
    assert not pol.accept(['periodic'], 100.0, 95.0)          # only 5 % cheaper: keep
    assert pol.accept(['periodic'], 100.0, 85.0)
    assert pol.accept(['blocked'], 100.0, 120.0)


def simulate(costmaps, goals, rate_hz=1.0):
    """Drive a Navigator as the planner node does, one costmap every 0.25 s with the vehicle at
    cell (0, 0): returns how many plans were taken and their cells.
    """
    nav = Navigator(NavigatorConfig(replan_rate_hz=rate_hz, dwa=DwaConfig(passing_distance_m=0.0),
                                    planning_margin_m=0.0), GridPlanner(), FlatClearance())
    shape = costmaps[0].shape
    spec = GridSpec(0.0, 0.0, 0.1, shape[1], shape[0])
    xy = tuple(float(v) for v in spec.cell_to_world(0, 0))
    paths, last_goal = [], None
    for k, (cm, goal) in enumerate(zip(costmaps, goals)):
        t = 0.25 * k
        nav.take_map(t, GridMap(cm, spec), t)
        outs = []
        if goal != last_goal:
            outs.append(nav.set_goal(*(float(v) for v in spec.cell_to_world(*goal)), t, xy))
            last_goal = goal
        outs.append(nav.replan(t, xy))
        paths += [nav.planner.cells for out in outs if out.plan is not None]
    return nav.replans, paths


def test_blocked_cell_on_path_triggers_exactly_one_replan():
    free = np.zeros((30, 30), np.int8)
    _, paths = simulate([free], [(29, 29)])
    blocked = free.copy()
    r, c = paths[0][15]
    blocked[r - 1:r + 2, c - 1:c + 2] = LETHAL
    taken, _ = simulate([free, blocked, blocked, blocked], [(29, 29)] * 4, rate_hz=0.0)
    assert taken == 2


def test_moving_goal_triggers_one_replan():
    free = np.zeros((30, 30), np.int8)
    taken, _ = simulate([free] * 4, [(29, 29), (29, 29), (20, 29), (20, 29)], rate_hz=0.0)
    assert taken == 2


def test_unchanged_map_keeps_the_same_path_at_the_replan_rate():
    cm = np.zeros((40, 40), np.int8)
    cm[15:25, 15:25] = LETHAL                                  # symmetric: two equal ways round
    taken, paths = simulate([cm] * 40, [(39, 39)] * 40, rate_hz=1.0)
    assert taken == 1 and len(paths) == 1


def test_path_off_a_smaller_grid_counts_as_blocked():
    cells = np.array([[0, 0], [5, 5], [9, 9]])
    planned = np.zeros(3, np.int8)
    assert not path_blocked(np.zeros((10, 10), np.int8), cells, planned, 0)
    assert path_blocked(np.zeros((6, 6), np.int8), cells, planned, 0)       # (9, 9) is off it
    assert not path_blocked(np.zeros((6, 6), np.int8), cells, planned, 3)   # nothing ahead
    assert path_blocked(np.zeros((0, 0), np.int8), cells, planned, 0)
