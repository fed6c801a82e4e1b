import math

import numpy as np
import pytest

from uv_sim.dynamics import VehicleModel, VehicleParams


def run(model, rpm, seconds, dt=0.01):
    for _ in range(int(round(seconds / dt))):
        model.step(np.asarray(rpm, float), dt)


def test_equal_rpm_reaches_drag_balance_speed():
    p = VehicleParams()
    m = VehicleModel(p)
    m.set_pose_enu(0, 0, -2, 0.3)
    run(m, [2000, p.hover_rpm(), 2000], 25.0)
    u = m.twist_flu()[0]
    assert u == pytest.approx(p.terminal_surge_mps(2000), rel=0.02)
    _, rpy = m.pose_enu()
    assert rpy[2] == pytest.approx(0.3, abs=1e-3)          # straight: heading kept


def test_right_thruster_faster_turns_left_rep103():
    p = VehicleParams()
    m = VehicleModel(p)
    m.set_pose_enu(0, 0, -2, 0.0)
    run(m, [1000, p.hover_rpm(), 1600], 10.0)
    r = m.twist_flu()[5]
    run(m, [1000, p.hover_rpm(), 1600], 1.0)
    assert r > 0.1 and m.twist_flu()[5] == pytest.approx(r, rel=0.05)   # steady, positive yaw rate
    m2 = VehicleModel(p)
    m2.set_pose_enu(0, 0, -2, 0.0)
    run(m2, [1000, p.hover_rpm(), 1600], 0.5)
    assert m2.pose_enu()[1][2] > 0                          # yaw increases (ENU, counter-clockwise)


def test_hover_rpm_holds_depth():
    p = VehicleParams()
    m = VehicleModel(p)
    m.set_pose_enu(0, 0, -3, 0.0)
    m.state.rpm[1] = p.hover_rpm()                          # thruster already spun up
    run(m, [0, p.hover_rpm(), 0], 20.0)
    assert m.pose_enu()[0][2] == pytest.approx(-3.0, abs=0.01)


def test_drifts_with_the_current():
    p = VehicleParams()
    m = VehicleModel(p, current_ned_mps=(0.2, 0.3, 0.0))      # north 0.2, east 0.3
    m.set_pose_enu(0, 0, -2, 1.0)
    run(m, [0, p.hover_rpm(), 0], 40.0)
    pos0 = m.pose_enu()[0]
    run(m, [0, p.hover_rpm(), 0], 10.0)
    v = (m.pose_enu()[0] - pos0) / 10.0
    np.testing.assert_allclose(v[:2], [0.3, 0.2], atol=0.01)    # ENU: east 0.3, north 0.2


def test_energy_never_grows_without_thrust():
    p = VehicleParams(buoyancy_n=VehicleParams().weight_n)    # neutral: no work by W - B
    m = VehicleModel(p)
    m.set_pose_enu(0, 0, -2, 0.0)
    m.state.nu[:] = [1.0, 0.3, -0.2, 0.5, -0.4, 0.8]
    e = m.kinetic_energy_j() + m.potential_energy_j()
    for _ in range(2000):
        m.step(np.zeros(3), 0.01)
        e_new = m.kinetic_energy_j() + m.potential_energy_j()
        assert e_new <= e + 1e-9
        e = e_new
    assert e < 0.05


def test_rk4_step_converges():
    """RK4 at 0.01 s against 0.001 s over 20 s of a manoeuvre: within 1 cm and 1 mrad."""
    p = VehicleParams()
    a, b = VehicleModel(p), VehicleModel(p)
    for m in (a, b):
        m.set_pose_enu(0, 0, -2, 0.0)
    for k in range(20):
        rpm = [1800, -400, 1200] if k % 2 else [900, -900, 2200]
        run(a, rpm, 1.0, 0.01)
        run(b, rpm, 1.0, 0.001)
    pa, ra = a.pose_enu()
    pb, rb = b.pose_enu()
    assert np.max(np.abs(pa - pb)) < 0.01
    assert abs(math.remainder(ra[2] - rb[2], 2 * math.pi)) < 1e-3


def test_thrusters_saturate_and_lag():
    p = VehicleParams()
    m = VehicleModel(p)
    m.step(np.array([1e6, 0, -1e6]), 0.01)
    run(m, [1e6, 0, -1e6], 2.0)
    np.testing.assert_allclose(m.state.rpm[[0, 2]], [p.max_rpm, -p.max_rpm], rtol=1e-3)
    m2 = VehicleModel(p)
    run(m2, [1000, 0, 1000], p.thruster_time_constant_s)
    assert m2.state.rpm[0] == pytest.approx(1000 * (1 - math.exp(-1)), rel=0.01)   # first-order lag
