import numpy as np

from uv_planning import astar as A
from uv_planning.grid import LETHAL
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
    """Drive the policy as the planner node does: returns how many plans were taken."""
    pol = ReplanPolicy(rate_hz=rate_hz)
    cells = np.zeros((0, 2), np.int64)
    planned = np.zeros(0, np.int8)
    taken, last_goal, t, paths = 0, None, 0.0, []
    for cm, goal in zip(costmaps, goals):
        blocked = path_blocked(cm, cells, planned, 0)
        reasons = pol.reasons(t, goal != last_goal, blocked, 0.0, len(cells) == 0)
        if reasons:
            pol.last_plan_s = t
            res = A.plan_on_costmap(cm, (0, 0), goal, 0.1, A.AStarConfig())
            mult = A.step_multipliers(cm, A.AStarConfig())
            current = A.path_cost(mult, cells) if len(cells) and not blocked else np.inf
            if pol.accept(reasons, current, res.cost):
                cells, planned = res.cells, cm[res.cells[:, 0], res.cells[:, 1]]
                taken += 1
                paths.append(cells)
        last_goal = goal
        t += 0.25
    return taken, paths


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
