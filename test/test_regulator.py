import math

import numpy as np
import pytest
from scipy import signal

from uv_control.mixer import mix
from uv_control.pd import DiscretePD
from uv_control.regulator import (
    PositionPathRegulator,
    RegulatorConfig,
    VehicleFeedback,
    allocate,
    slowdown_factor,
)
from uv_sim.dynamics import VehicleModel, VehicleParams


def test_pd_trapezoid_matches_hand_computed_sequences():
    T, kp, kd, tau = 0.1, 2.0, 0.5, 0.2
    pd = DiscretePD(kp, kd, tau)
    ramp = [0.3 * i for i in range(6)]
    d, e_prev, want = 0.0, None, []
    for e in ramp:                         # D(i) = ((2τ−T) D(i−1) + 2 kd (e(i)−e(i−1))) / (2τ+T)
        d = 0.0 if e_prev is None else ((2 * tau - T) * d + 2 * kd * (e - e_prev)) / (2 * tau + T)
        want.append(kp * e + d)
        e_prev = e
    got = [pd.update(e, T) for e in ramp]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    # Pure trapezoid (τ = 0) on a step: kick 2kd/T, then alternating sign, as Tustin gives.
    pd0 = DiscretePD(0.0, kd, 0.0)
    seq = [pd0.update(e, T) for e in [0.0, 1.0, 1.0, 1.0]]
    assert seq == pytest.approx([0.0, 2 * kd / T, -2 * kd / T, 2 * kd / T])


def test_closed_loop_settles_as_the_analytic_second_order_response():
    """Plant x'' = (K u − x') / τp (velocity lag, position output) under PD.  The D-component
    has no kick at the step (first sample), so it acts on the output's motion only and the closed
    loop is K kp / (τp s² + (1 + K kd) s + K kp)."""
    K, tau_p, kp, kd, T = 1.0, 0.5, 4.0, 1.0, 0.001
    pd = DiscretePD(kp, kd, 0.0005)
    x, v, xs = 0.0, 0.0, []
    n = int(6.0 / T)
    for _ in range(n):
        u = pd.update(1.0 - x, T)
        v += T * (K * u - v) / tau_p
        x += T * v
        xs.append(x)
    sys_ = signal.TransferFunction([K * kp], [tau_p, 1 + K * kd, K * kp])
    t = np.arange(1, n + 1) * T
    _, y = signal.step(sys_, T=t)
    assert np.max(np.abs(np.array(xs) - y)) < 0.02
    assert xs[-1] == pytest.approx(1.0, abs=1e-3)


def test_mixer_surge_yaw_and_saturation():
    c = mix(1000.0, 0.0, 0.0, 2500.0)
    assert c.left_rpm == c.right_rpm == 1000.0 and not c.saturated
    c = mix(1000.0, 0.0, 400.0, 2500.0)
    assert c.right_rpm > c.left_rpm
    c = mix(2400.0, 3000.0, 800.0, 2500.0)
    assert c.saturated and c.right_rpm - c.left_rpm == pytest.approx(800.0)
    assert max(abs(c.left_rpm), abs(c.right_rpm)) == pytest.approx(2500.0) and c.vertical_rpm == 2500.0


def test_allocation_gives_the_asked_force_and_moment():
    b, arm = 3.5e-6, 0.2
    for fx, m in [(20.0, 2.0), (2.0, -3.0), (0.0, 1.0), (-5.0, 0.5)]:
        w_x, w_z = allocate(fx, m, b, arm)
        c = mix(w_x, 0.0, w_z, 1e9)
        nl, nr = c.left_rpm, c.right_rpm
        assert b * (nr * abs(nr) + nl * abs(nl)) == pytest.approx(fx, abs=1e-9)
        assert arm * b * (nr * abs(nr) - nl * abs(nl)) == pytest.approx(m, rel=1e-9)


def closed_loop(path, seconds, start_yaw=0.0, depth=2.0, start_depth=2.0, T=0.05):
    p = VehicleParams()
    m = VehicleModel(p)
    m.set_pose_enu(path[0][0], path[0][1], -start_depth, start_yaw)
    reg = PositionPathRegulator(RegulatorConfig(net_weight_n=p.weight_n - p.buoyancy_n))
    log = []
    for k in range(int(seconds / T)):
        pos, rpy = m.pose_enu()
        fb = VehicleFeedback(pos[0], pos[1], pos[2], rpy[2], m.twist_flu()[0])
        cmd = reg.follow(fb, np.asarray(path, float), depth, T)
        for _ in range(5):
            m.step(np.array(cmd.as_list()), T / 5)
        log.append((k * T, *pos, rpy[2], m.twist_flu()[0]))
    return np.array(log), reg


def test_straight_path_tracked_at_vmax_and_stops_at_the_end():
    log, reg = closed_loop([[0, 0], [30, 0]], 45.0)
    cruise = log[(log[:, 1] > 5) & (log[:, 1] < 25), 5]
    assert np.all(np.abs(cruise - reg.cfg.v_max_mps) <= 0.05 * reg.cfg.v_max_mps)
    end = log[-1]
    assert math.hypot(end[1] - 30, end[2]) <= 0.5                 # the planner's goal tolerance
    assert abs(end[5]) < 0.05                                     # and still


def test_turn_of_90_degrees_settles_without_large_overshoot():
    log, _ = closed_loop([[0, 0], [0, 20]], 15.0, start_yaw=0.0)
    yaw = log[:, 4]
    overshoot = np.max(yaw) - math.pi / 2
    assert overshoot < 0.7                                        # stated bound: 40°
    late = log[log[:, 0] > 8.0]
    assert np.all(np.abs(late[:, 1]) < 0.3)                       # on the line x = 0 after 8 s


def test_one_metre_depth_step_settles_within_ten_seconds():
    log, _ = closed_loop([[0, 0], [0.05, 0]], 20.0, depth=3.0, start_depth=2.0)
    z = log[:, 3]
    settled = log[np.abs(z + 3.0) > 0.05, 0]
    assert settled.max() < 10.0                                   # stated: within 5 cm by 10 s
    assert z.min() > -3.0 - 0.15                                  # overshoot under 15 cm


def test_eq9_slowdown():
    assert slowdown_factor(0.5, 3.0, 1.5) == pytest.approx(0.5)
    assert slowdown_factor(5.0, 3.0, 1.5) > 0.99
