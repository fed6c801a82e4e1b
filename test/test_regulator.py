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
    approach_speed,
    lookahead_target,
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


# ---- the channels of eqs. 5–9 against hand computations ------------------------------------------

B = 3.5e-6                                   # thrust coefficient b [N/rpm²] of RegulatorConfig
ARM = 0.2                                    # thruster arm [m]


def thrusts(cmd):
    """Surge force [N], yaw moment [N·m] and vertical thrust [N] a command produces (b n |n|)."""
    tl, tv, tr = (B * n * abs(n) for n in cmd.as_list())
    return tl + tr, ARM * (tr - tl), tv


def test_zero_error_gives_the_drag_feed_forward_and_the_hover_rpm():
    """On the path, at V_max, at depth, heading along: every PD output is 0 (and D has no kick),
    so each horizontal thruster gives half the drag at V_max and the vertical one √(|W−B|/b)."""
    for v_max, net_weight in [(1.0, -2.0), (0.5, 3.0)]:
        cfg = RegulatorConfig(v_max_mps=v_max, net_weight_n=net_weight)
        reg = PositionPathRegulator(cfg)
        fb = VehicleFeedback(0.0, 0.0, -2.0, 0.0, v_max)
        drag = 4.03 * v_max + 18.18 * v_max ** 2                     # −X_u V − X_u|u| V²
        side = math.sqrt(drag / 2 / B)
        hover = math.copysign(math.sqrt(abs(net_weight) / B), net_weight)
        for _ in range(3):                                           # and it stays so
            c = reg.follow(fb, np.array([[0.0, 0.0], [30.0, 0.0]]), 2.0, 0.05)
            assert (c.left_rpm, c.right_rpm, c.vertical_rpm) == pytest.approx((side, side, hover), rel=1e-9)
        assert cfg.hover_rpm() == pytest.approx(hover, rel=1e-12)
    assert RegulatorConfig().hover_rpm() == pytest.approx(-755.93, abs=0.01)   # √(2 / 3.5e-6), down


def test_surge_depth_and_yaw_channels_by_hand():
    cfg = RegulatorConfig(max_rpm=1e9, derivative_filter_s=0.0)
    reg = PositionPathRegulator(cfg)
    # Target 60° to the left, at 0.2 m/s, 1 m above the wanted depth of 3 m.
    path = np.array([[0.0, 0.0], [10 * math.cos(math.pi / 3), 10 * math.sin(math.pi / 3)]])
    fx, mz, fz = thrusts(reg.follow(VehicleFeedback(0.0, 0.0, -2.0, 0.0, 0.2), path, 3.0, 0.05))
    v_des = 1.0 * math.cos(math.pi / 3)                              # eq. 8: V_max cos φ
    assert fx == pytest.approx(4.03 * v_des + 18.18 * v_des ** 2 + 40.0 * (v_des - 0.2), rel=1e-9)   # eq. 5
    assert fz == pytest.approx(-2.0 + 20.0 * (-3.0 - -2.0), rel=1e-9)                                # eq. 6
    assert mz == pytest.approx(8.0 * math.pi / 3, rel=1e-9)                                          # eq. 7
    # One period later, 0.1 m deeper: the depth D term by the trapezoid rule, 2 k_d Δe / T.
    _, _, fz = thrusts(reg.follow(VehicleFeedback(0.0, 0.0, -2.1, 0.0, 0.2), path, 3.0, 0.05))
    assert fz == pytest.approx(-2.0 + 20.0 * -0.9 + 2 * 30.0 * 0.1 / 0.05, rel=1e-9)


@pytest.mark.parametrize('xy, lookahead, want', [
    ((1.0, 0.5), 1.5, (2.5, 0.0)),           # projection (1, 0), 1.5 m on along the first leg
    ((1.0, -0.5), 4.0, (4.0, 1.0)),          # round the corner: 3 m to it, 1 m up the second leg
    ((5.0, 2.0), 1.5, (4.0, 3.5)),           # nearest point on the second leg (4, 2)
    ((3.9, 0.1), 0.05, (3.95, 0.0)),         # near the corner, still on the first leg
    ((4.0, 3.0), 5.0, (4.0, 4.0)),           # the rest is shorter: the end
    ((9.0, 9.0), 1.0, (4.0, 4.0)),           # beyond the end: the end
    ((-3.0, 0.0), 1.0, (1.0, 0.0)),          # before the start: from the start
])
def test_lookahead_target_geometry(xy, lookahead, want):
    path = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]])
    assert lookahead_target(path, *xy, lookahead) == pytest.approx(want, abs=1e-12)
    assert lookahead_target(np.array([[2.0, 3.0]]), *xy, lookahead) == pytest.approx((2.0, 3.0))


def test_approach_speed_is_negative_once_the_last_point_is_behind():
    cfg = RegulatorConfig()
    half = slowdown_factor(0.5, cfg.slowdown_a_per_m, cfg.slowdown_b)
    assert half == pytest.approx(0.5)                                # b/a = 0.5 m: speed halved
    assert approach_speed(0.0, 0.5, cfg) == pytest.approx(0.5)
    assert approach_speed(math.pi / 2, 0.5, cfg) == pytest.approx(0.0, abs=1e-12)
    assert approach_speed(math.pi, 0.5, cfg) == pytest.approx(-0.5)
    assert approach_speed(3 * math.pi / 4, 1.0, cfg) < 0.0
    # Through the regulator: 0.5 m past the final point (ahead of it by the heading), backing up.
    reg = PositionPathRegulator(RegulatorConfig(max_rpm=1e9))
    fx, _, _ = thrusts(reg.follow(VehicleFeedback(10.5, 0.0, -2.0, 0.0, 0.0),
                                  np.array([[0.0, 0.0], [10.0, 0.0]]), 2.0, 0.05))
    assert fx == pytest.approx(4.03 * -0.5 + 18.18 * -0.25 + 40.0 * -0.5, rel=1e-9)


def test_stop_brakes_and_holds_the_yaw_it_began_with():
    cfg = RegulatorConfig(max_rpm=1e9)
    reg = PositionPathRegulator(cfg)
    T, tau = 0.05, cfg.derivative_filter_s
    fx, mz, _ = thrusts(reg.stop(VehicleFeedback(0.0, 0.0, -2.0, 0.3, 0.8), 2.0, T))
    assert fx == pytest.approx(40.0 * -0.8, rel=1e-9) and mz == pytest.approx(0.0, abs=1e-9)
    # Turned to 0.5 rad: steered back to 0.3, P plus the filtered trapezoid D.
    kp, kd = cfg.hold_yaw_kp, cfg.hold_yaw_kd                        # the stop's gains
    d = 2 * kd * (-0.2) / (2 * tau + T)
    _, mz, _ = thrusts(reg.stop(VehicleFeedback(0.0, 0.0, -2.0, 0.5, 0.0), 2.0, T))
    assert mz == pytest.approx(kp * -0.2 + d, rel=1e-9)
    d = ((2 * tau - T) * d + 2 * kd * 0.2) / (2 * tau + T)
    _, mz, _ = thrusts(reg.stop(VehicleFeedback(0.0, 0.0, -2.0, 0.3, 0.0, -4.0), 2.0, T))
    assert mz == pytest.approx(d, rel=1e-9)                          # back at 0.3 (turning): no P term
    # Following a path forgets the held yaw; the next stop holds the yaw it begins with.
    reg.follow(VehicleFeedback(0.0, 0.0, -2.0, 0.3, 0.0), np.array([[0.0, 0.0], [30.0, 0.0]]), 2.0, T)
    reg2 = PositionPathRegulator(cfg)
    for r in (reg, reg2):
        r.yaw.reset()
        _, mz, _ = thrusts(r.stop(VehicleFeedback(0.0, 0.0, -2.0, 1.2, 0.0), 2.0, T))
        assert mz == pytest.approx(0.0, abs=1e-9)


def test_hover_only_turns_the_horizontal_thrusters_off():
    reg = PositionPathRegulator(RegulatorConfig())
    assert reg.hover_only(False).as_list() == pytest.approx([0.0, reg.cfg.hover_rpm(), 0.0])
    assert reg.hover_only(True).as_list() == [0.0, 0.0, 0.0]
