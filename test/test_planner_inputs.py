"""The planner's inputs that it cannot take, without ROS (the plain :class:`uv_planning.planner.Planner`
and its navigator, as the node and the replay run them): ``/altitude`` readings against REP-117, the
seabed bound a single reading must not widen, 3-D goals it cannot honour, a 2-D goal the first
costmap shows off the map, and a Ctrl-C inside the compiled A* search.

Truth: the seabed depth the valid readings give (vehicle depth + altitude), the voxel grid's and the
depth limits' extent, the goal's position.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from uv_common.odometry import OdomSample
from uv_common.status import Level
from uv_planning import astar_kernel
from uv_planning.astar3d import AStar3DConfig, plan_on_costmap3d
from uv_planning.planner import Planner, altitude_problem
from uv_planning.planner_setup import PARAMS
from uv_planning.voxel import VoxelSpec

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def planner_params(mode: str) -> dict:
    """The planner's parameter values of config/ (2d) or config/3d/ (3d)."""
    path = CONFIG / ('3d' if mode == '3d' else '') / 'planner.yaml'
    p = {row.name: row.default for row in PARAMS}
    p.update(yaml.safe_load(path.read_text())['planner']['ros__parameters'])
    return p


def odom(x: float, y: float, depth_m: float, t_s: float = 0.0) -> OdomSample:
    return OdomSample(t_s, x, y, -depth_m, 0.0, 0.0, 0.0)


# ---- /altitude: REP-117 ---------------------------------------------------------------------

# (range, min_range, max_range, frame), the words of the reason (None: a valid reading)
ALTITUDE_ROWS = [
    ((5.0, 0.1, 50.0, 'base_link'), None),
    ((math.nan, 0.1, 50.0, 'base_link'), 'no distance measured'),
    ((math.inf, 0.1, 50.0, 'base_link'), 'no distance measured'),
    ((-math.inf, 0.1, 50.0, 'base_link'), 'no distance measured'),
    ((-2.0, 0.0, 50.0, 'base_link'), 'outside'),
    ((0.0, 0.0, 50.0, 'base_link'), 'outside'),
    ((0.05, 0.1, 50.0, 'base_link'), 'outside'),                  # below min_range
    ((1000.0, 0.1, 50.0, 'base_link'), 'outside'),                # above max_range
    ((5.0, 0.1, 50.0, 'sonar_link'), 'frame "sonar_link"'),       # not the altimeter's frame
    ((5.0, math.nan, 50.0, 'base_link'), 'limits'),
    ((5.0, 0.1, math.nan, 'base_link'), 'limits'),
    ((5.0, 0.1, math.inf, 'base_link'), 'limits'),
    ((5.0, 60.0, 50.0, 'base_link'), 'limits'),                   # min above max
    ((5.0, -1.0, 50.0, 'base_link'), 'limits'),
]


@pytest.mark.parametrize('reading, words', ALTITUDE_ROWS, ids=[str(r[0]) for r in ALTITUDE_ROWS])
def test_an_altitude_reading_against_rep117_is_dropped_and_counted(reading, words):
    assert (altitude_problem(*reading, 'base_link') is None) == (words is None)
    planner = Planner(planner_params('3d'))
    planner.odometry(odom(5.0, 5.0, 5.0), 0.0)
    for _ in range(10):                                        # as many as would confirm a bound
        problem = planner.altitude(*reading)
    vp = planner.nav.planner
    if words is None:
        assert problem is None and planner.status().dropped_altitudes == 0
        assert vp.deepest_seabed_m == pytest.approx(5.0 + reading[0])
    else:
        assert words in problem and planner.status().dropped_altitudes == 10
        assert vp.deepest_seabed_m == -math.inf               # the bound never moved
        planner.altitude(5.0, 0.1, 50.0, 'base_link')          # a valid reading is still taken
        assert planner.status().dropped_altitudes == 10


def confirmed_seabed_planner(seabed_m: float = 10.0) -> Planner:
    """A 3-D planner at depth 5 m whose altimeter confirmed a seabed ``seabed_m`` deep, on a voxel map
    that holds the seabed only under the start (what the sonar saw): unknown voxels count as free.
    """
    planner = Planner(planner_params('3d'))
    spec = planner.nav.planner.vspec
    planner.odometry(odom(2.0, 2.0, 5.0), 0.0)
    x, y = np.meshgrid(np.arange(0.125, 6.0, 0.25), np.arange(0.125, 6.0, 0.25))
    floor = np.stack([x.ravel(), y.ravel(), np.full(x.size, -(seabed_m + spec.resolution / 2))], axis=1)
    planner.map(0.0, floor, 0.0)
    for _ in range(planner.p['seabed_confirm_readings']):
        assert planner.altitude(seabed_m - 5.0, 0.1, 50.0, 'base_link') is None
    return planner


def test_one_reading_of_1000_m_does_not_widen_the_seabed_bound_nor_let_a_goal_below_it_be_driven_to():
    planner = confirmed_seabed_planner(10.0)
    vp = planner.nav.planner
    assert vp.deepest_seabed_m == pytest.approx(10.0)
    assert planner.altitude(1000.0, 0.1, 2000.0, 'base_link') is None    # valid by REP-117, but alone
    assert planner.altitude(995.0, 0.1, 2000.0, 'base_link') is None     # two of five: still a minority
    assert vp.deepest_seabed_m == pytest.approx(10.0)
    out = planner.goal(18.0, 18.0, -15.0, 0.0)                          # 5 m below the seabed
    assert planner.nav.goal is None and planner.status().refused_goals == 1
    assert 'below the seabed bound' in planner.status().goal_refused
    assert any(e.level == 'warning' and 'goal refused' in e.text for e in out.events)
    out = planner.goal(18.0, 18.0, -6.0, 0.0)                           # above the seabed: taken, planned
    assert out.plan is not None and len(out.plan)
    passing = planner.p['passing_distance_m']
    assert (-out.plan[:, 2]).max() <= 10.0 - passing + 0.25 + 1e-9      # never below the bound (one voxel)
    assert planner.status().goal_refused == 'none'


def test_a_deeper_seabed_confirmed_by_most_readings_moves_the_bound():
    planner = confirmed_seabed_planner(10.0)
    for _ in range(3):                                                  # three of the last five
        planner.altitude(9.0, 0.1, 50.0, 'base_link')
    assert planner.nav.planner.deepest_seabed_m == pytest.approx(14.0)


# ---- 3-D goals ------------------------------------------------------------------------------

# The 3-D grid of config/3d: x, y in [-2.5, 22.5) m, depths [0, 20] m; min_depth_m 1, tolerance 0.5.
GOAL3D_ROWS = [
    ((10.0, 10.0, math.nan), 'not finite'),
    ((math.nan, 10.0, -5.0), 'not finite'),
    ((10.0, -math.inf, -5.0), 'not finite'),
    ((1e9, 10.0, -5.0), 'outside the map'),
    ((23.8, 10.0, -5.0), 'outside the map'),                    # just off the grid: not clamped to its edge
    ((10.0, -3.0, -5.0), 'outside the map'),
    ((10.0, 10.0, -1e9), 'below the voxel map'),
    ((10.0, 10.0, -21.0), 'below the voxel map'),
    ((10.0, 10.0, 3.0), 'shallower than min_depth_m'),          # above the surface
    ((10.0, 10.0, -0.2), 'shallower than min_depth_m'),
    ((10.0, 10.0, -12.0), 'below the seabed bound'),            # seabed confirmed at 10 m
]


@pytest.mark.parametrize('goal, words', GOAL3D_ROWS, ids=[str(r[0]) for r in GOAL3D_ROWS])
def test_a_3d_goal_it_cannot_honour_is_refused_and_a_later_good_goal_is_taken(goal, words):
    planner = confirmed_seabed_planner(10.0)
    out = planner.goal(*goal, 0.0)
    st = planner.status()
    assert planner.nav.goal is None and st.refused_goals == 1 and words in st.goal_refused
    assert st.level == Level.WARN and words in st.message                 # waiting, with the reason
    assert out.plan is None and out.diagnostics
    assert any(e.level == 'warning' and words in e.text for e in out.events)
    out = planner.goal(15.0, 15.0, -6.0, 0.0)
    assert out.plan is not None and len(out.plan) and planner.nav.failure is None
    np.testing.assert_allclose(out.plan[-1], [15.0, 15.0, -6.0])
    assert planner.status().goal_refused == 'none' and planner.status().refused_goals == 1


# ---- a 2-D goal judged by the first costmap -------------------------------------------------

def test_a_2d_goal_off_the_first_costmap_is_refused_there_not_clamped():
    from uv_planning.grid import GridSpec
    from uv_planning.grid_parts import GridMap
    planner = Planner(planner_params('2d'))
    planner.odometry(odom(1.0, 1.0, 2.0), 0.0)
    assert planner.goal(40.0, 5.0, 0.0, 0.0).events[0].text.startswith('goal (40.00, 5.00)')   # no map yet
    outs = planner.map(0.0, GridMap(np.zeros((100, 100), np.int8), GridSpec(0.0, 0.0, 0.1, 100, 100)), 0.0)
    out = outs[-1]
    assert planner.nav.failure == 'GoalRefused' and len(out.plan) == 0 and len(out.local) == 0   # stop
    assert any(e.level == 'error' and '(40, 5) m is outside the map' in e.text for e in out.events)
    assert planner.status().goal_refused.startswith('(40, 5) m is outside the map')
    out = planner.goal(8.0, 8.0, 0.0, 0.0)
    assert planner.nav.failure is None and out.plan is not None
    np.testing.assert_allclose(out.plan[-1], [8.0, 8.0])


# ---- Ctrl-C inside the compiled search ------------------------------------------------------

def test_ctrl_c_inside_the_compiled_search_is_a_keyboard_interrupt(monkeypatch):
    def interrupted(*_):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:        # what CPython makes of an exception set under numba
            raise SystemError('CPUDispatcher(<function search>) returned a result with an exception set') from exc

    monkeypatch.setattr(astar_kernel, 'search', interrupted)
    spec = VoxelSpec.from_bounds(0.0, 0.0, 2.0, 2.0, 2.0, 0.5)
    with pytest.raises(KeyboardInterrupt):
        plan_on_costmap3d(np.zeros(spec.shape, np.int8), (0, 0, 0), (3, 3, 3), spec, AStar3DConfig(min_depth_m=0.0))

    def broken(*_):
        raise SystemError('another fault')

    monkeypatch.setattr(astar_kernel, 'search', broken)
    with pytest.raises(SystemError):                                     # a real fault stays one
        plan_on_costmap3d(np.zeros(spec.shape, np.int8), (0, 0, 0), (3, 3, 3), spec, AStar3DConfig(min_depth_m=0.0))
