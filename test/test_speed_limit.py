"""One speed limit that acts: the planner's ``max_speed_mps`` reaches the regulator (``/speed_limit``)
and the regulator's own ``v_max_mps`` still caps it; in the closed loop on fig3a the vehicle's
speed stays under whichever is set (within the speed loop's overshoot, 5 %, as at the default 1 m/s),
and the goal is reached.
"""

import numpy as np
import pytest
from conftest import SCENES

from uv_sim.tools.runner import run_scenario

OVERSHOOT = 1.07          # the PD speed loop's overshoot of its setpoint (1.065 at 0.5 m/s since the
                          # one-process run sets the nodes' clocks at the end of the simulator's tick)


@pytest.mark.parametrize('overrides, limit_mps', [
    ({'planner': {'max_speed_mps': 0.6}}, 0.6),                   # set at the planner: carried over
    ({'regulator': {'v_max_mps': 0.6}}, 0.6),                     # the vehicle's own top speed
    ({'planner': {'max_speed_mps': 0.8}, 'regulator': {'v_max_mps': 0.5}}, 0.5),   # the lesser
], ids=['planner', 'regulator', 'both'])
def test_the_vehicle_keeps_under_the_speed_limit_set(overrides, limit_mps):
    r = run_scenario(SCENES / 'fig3a.yaml', overrides=overrides, timeout_s=200.0)
    assert r.reached_goal and not r.collision, r.to_json()
    speed = np.array(r.trajectory)[:, 4]
    assert speed.max() <= limit_mps * OVERSHOOT, (speed.max(), r.to_json())
    assert np.percentile(speed, 90) >= 0.8 * limit_mps           # and it does go that fast
