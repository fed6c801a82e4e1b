"""VehicleModel.step_many against repeated step: the same state, bit for bit, noise included."""

import numpy as np
import pytest

from uv_sim.dynamics import VehicleModel, VehicleParams


@pytest.mark.parametrize('noise', [0.0, 2.5])
def test_step_many_equals_repeated_step(noise):
    a = VehicleModel(VehicleParams(), (0.1, -0.2, 0.0), noise, seed=4)
    b = VehicleModel(VehicleParams(), (0.1, -0.2, 0.0), noise, seed=4)
    for cmd in ([1500.0, -200.0, 900.0], [3000.0, 3000.0, -3000.0], [0.0, 0.0, 0.0]):
        for _ in range(20):
            a.step(np.array(cmd), 0.01)
            a.step(np.array(cmd), 0.01)
            b.step_many(np.array(cmd), 0.01, 2)
        np.testing.assert_array_equal(a.state.vector(), b.state.vector())
