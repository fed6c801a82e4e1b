"""Long scenes (issue 26): the shipped ones load and leave a route with 2 m clearance, the generators
are deterministic by seed, the route check tells a blocked mission from an open one.

Truth: a route check on a grid whose free cells keep the clearance everywhere inside them (distance
is 1-Lipschitz), against scenes whose answer is known by construction (a wall across the whole
corridor, a gap of known width).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from uv_sim.scene import SceneError, distance
from uv_sim.tools import long_scenes as ls

LONG = Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'long'
SCENES = sorted(LONG.glob('*.yaml'))


def test_the_issue_s_scenes_are_there():
    names = {p.stem for p in SCENES}
    assert {'transit_1km', 'lawnmower_400m', 'seabed_transit_3d', 'wide_2km', 'field_56x140'} <= names


@pytest.mark.parametrize('path', SCENES, ids=[p.stem for p in SCENES])
def test_long_scene_loads_says_why_and_is_feasible(path):
    text = path.read_text()
    assert text.startswith('# Why: ')                                 # each says why it exists
    m = ls.load_mission(path)
    b = m.scene.bounds
    check = ls.check_route(m)
    assert check.feasible, check.reason
    assert check.passing_m == 2.0
    t = np.array(m.targets())
    if path.stem == 'transit_1km':
        assert math.dist(t[0, :2], t[-1, :2]) >= 1000.0 and len(m.waypoints) >= 1
        assert check.length_m >= 1000.0
    if path.stem == 'lawnmower_400m':
        assert (b.x_max - b.x_min) >= 400.0 and (b.y_max - b.y_min) >= 400.0
        xs, ys = t[:, 0], t[:, 1]
        assert set(np.round(xs)) == {0.0, 400.0}                       # every target at a lane's end
        assert np.all(np.diff(ys) >= 0.0)                               # lanes in order, south to north
        lanes = np.array([(x, y) for y in np.unique(ys) for x in np.arange(0.0, 400.0, 0.1)])
        on_lanes = sum(1 for g in m.scene.obstacle_geometry if distance(g, lanes).min() <= 0.1)
        assert on_lanes >= 40                                           # obstacles across the lines
    if path.stem == 'seabed_transit_3d':
        assert m.scene.is_3d and len(m.scene.seabed.hills) >= 20
        floor = m.scene.seabed.depth_at(*np.meshgrid(np.linspace(b.x_min, b.x_max, 200),
                                                     np.linspace(b.y_min, b.y_max, 40)))
        assert floor.min() < 10.0 < floor.max()                         # hills rise above the cruise depth
    if path.stem == 'wide_2km':
        assert (b.x_max - b.x_min, b.y_max - b.y_min) == (2000.0, 2000.0)
        assert 150 <= len(m.scene.obstacles) <= 250


def test_route_check_sees_a_wall_and_a_gap():
    base = {'name': 'wall', 'bounds': {'x_min': 0, 'y_min': -20, 'x_max': 100, 'y_max': 20},
            'start': {'x': 5, 'y': 0}, 'goal': {'x': 95, 'y': 0}}
    wall = {'type': 'polyline', 'points': [[50, -20.5], [50, 20.5]], 'thickness': 1.0}
    closed = ls.parse_mission({**base, 'obstacles': [wall]})
    assert not ls.check_route(closed).feasible
    open_ = ls.parse_mission(base)
    c = ls.check_route(open_)
    assert c.feasible and c.length_m == pytest.approx(90.0, abs=0.3)     # straight, on the grid
    # a gap 6 m wide passes 2 m of clearance (with the cells' margin), a gap 4 m wide does not
    for gap, ok in ((7.0, True), (4.0, False)):
        walls = [{'type': 'polyline', 'points': [[50, -20.5], [50, -gap / 2 - 0.5]], 'thickness': 1.0},
                 {'type': 'polyline', 'points': [[50, gap / 2 + 0.5], [50, 20.5]], 'thickness': 1.0}]
        assert ls.check_route(ls.parse_mission({**base, 'obstacles': walls}), res_m=0.1).feasible is ok
    # a waypoint behind a wall makes the mission infeasible even though start and goal are joined
    behind = {**base, 'bounds': {**base['bounds'], 'y_max': 40}, 'waypoints': [{'x': 50, 'y': 35}],
              'obstacles': [{'type': 'polyline', 'points': [[-1, 25], [101, 25]], 'thickness': 1.0}]}
    c = ls.check_route(ls.parse_mission(behind))
    assert not c.feasible and 'joined' in c.reason


def test_feasible_route_keeps_the_clearance():
    """The A* route of the check, sampled finely, keeps 2 m from every obstacle (the exact distance)."""
    data = ls.transit(7, length_m=150.0, width_m=30.0, obstacles=25)
    m = ls.parse_mission(data)
    free, xs, ys = ls.free_cells_2d(m.scene, 0.25, 2.0)
    j, i = np.nonzero(free)
    pts = np.column_stack([xs[i], ys[j]])
    sample = pts[np.random.default_rng(0).choice(len(pts), 4000, replace=False)]
    jitter = np.random.default_rng(1).uniform(-0.125, 0.125, sample.shape)     # anywhere in the cell
    assert distance(m.scene.geometry, sample + jitter).min() >= 2.0


def test_generators_are_deterministic_by_seed():
    kw = {'length_m': 200.0, 'width_m': 30.0, 'obstacles': 30}
    a, b, c = ls.transit(3, **kw), ls.transit(3, **kw), ls.transit(4, **kw)
    assert a == b and a != c
    assert ls.scene_text(a, 'x') == ls.scene_text(b, 'x')
    small = {'side_m': 100.0, 'lane_m': 25.0, 'per_lane': 2, 'scattered': 5}
    assert ls.lawnmower(5, **small) == ls.lawnmower(5, **small) != ls.lawnmower(6, **small)
    d3 = {'length_m': 120.0, 'width_m': 40.0, 'hills': 6, 'obstacles': 10}
    assert ls.seabed_transit(1, **d3) == ls.seabed_transit(1, **d3)


def test_scene_text_round_trips(tmp_path):
    data = ls.lawnmower(1, side_m=100.0, lane_m=25.0, per_lane=2, scattered=5)
    p = tmp_path / 'l.yaml'
    p.write_text(ls.scene_text(data, 'Why: a test'))
    m = ls.load_mission(p)
    assert [(w.x, w.y) for w in m.waypoints] == [(w['x'], w['y']) for w in data['waypoints']]
    assert len(m.scene.obstacles) == len(data['obstacles'])


def test_bad_waypoints_are_refused_in_one_line():
    base = {'name': 'w', 'bounds': {'x_min': 0, 'y_min': 0, 'x_max': 10, 'y_max': 10},
            'start': {'x': 1, 'y': 1}, 'goal': {'x': 9, 'y': 9}}
    for bad, word in (([{'x': 1}], 'waypoints[0]'), ([{'x': 1, 'y': 50}], 'outside'),
                      ([{'x': 1, 'y': 2, 'tolerance_m': 0}], 'tolerance_m'), ('no', 'list'),
                      ([{'x': 1, 'y': 2, 'speed': 1}], 'waypoints[0]')):
        with pytest.raises(SceneError, match=re.escape(word)) as e:
            ls.parse_mission({**base, 'waypoints': bad})
        assert '\n' not in str(e.value)
