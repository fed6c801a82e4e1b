"""Issue 26, 2-D closed loop: a scene longer than the 60 m window, with the paper's trap half way
(the vehicle goes in, the goal off the window, and out by the route on the coarse layer), reached with
the passing distance.
"""

import numpy as np
from conftest import TEST_SCENES

from uv_sim.tools.runner import run_scenario


def test_long_corridor_larger_than_the_window_is_reached_with_clearance():
    r = run_scenario(TEST_SCENES / 'long_corridor_2d.yaml', timeout_s=500.0)
    assert r.reached_goal and not r.collision, r.to_json()
    assert r.min_clearance_m >= 2.0, r.to_json()
    xy = np.array([p[1:3] for p in r.trajectory])
    inside = (xy[:, 0] > 61.0) & (xy[:, 0] < 79.5) & (np.abs(xy[:, 1]) < 7.5)
    assert inside.any(), 'the vehicle never went into the trap: the scene tests nothing'   # trapped ...
    assert xy[np.flatnonzero(inside)[-1]:, 0].max() > 140.0                                # ... and out
