"""The paper's position-path regulator (section III.A, eqs. 4–9), no rclpy.

What the paper says
    The regulator's control variables are the yaw angle and the longitudinal velocity; it outputs
    the desired rotation speeds of the screws.  Eq. (4) mixes three channel outputs into the
    thrusters; eqs. (5)–(7) are discrete PD laws for the longitudinal velocity V_x, the depth y and
    the lateral velocity V_z; eq. (6) carries a feed-forward ``sqrt(g / 4b)``; eq. (8) sets the
    desired velocity ``V₃ = V_max [cos φ, 0, sin φ]`` toward the next path point, φ being the angle
    between the vehicle's X axis and the line to that point; eq. (9) slows down near the goal with
    ``V₃ₓ = V_max cos φ · sgn(x₃ − x) / (1 + e^(−a x + b))``.  The paper's frame has Y up and Z
    lateral.

What the extracted text garbles, and what is implemented
    * Eq. (4) reads ``w_c = w_xc − w_zc/2 w_cx + w_zc/2``: it is the vector
      ``[w_x − w_z/2, w_y, w_x + w_z/2]`` for left, vertical, right (:func:`uv_control.mixer.mix`).
    * Eqs. (5)–(7) read ``k_p e(i) + k_d e(i) − (e(i) − e(i−1))/T``: the D term lost its
      parentheses.  Implemented as ``k_p e(i) + D(i)`` with D by the trapezoid rule, the paper's own
      words (:class:`uv_control.pd.DiscretePD`).
    * Eq. (7) drives the differential thrust from the lateral velocity error
      ``V_max sin φ − V_z``.  For a vehicle with little sway that is a measure of the yaw error, and
      the paper names the *yaw angle* as the control variable, so channel 3 here acts on the yaw
      error ``φ = wrap(bearing − ψ)`` directly: it has the same sign and zero, without the
      sin φ fold-over that makes a target behind the vehicle look like no error.
    * Eq. (6)'s ``sqrt(g / 4b)`` is the RPM whose thrust ``b n²`` balances the weight.  Here it is
      computed from the net weight W − B [N] and the thruster coefficient, signed, so a positively
      buoyant vehicle is pushed down (:meth:`RegulatorConfig.hover_rpm`).
    * Eq. (5) with P and D alone leaves a steady speed error (thrust needs an error to exist), so
      the same kind of feed-forward is added to channel 1: the thrust that balances the surge drag
      at the desired speed.
    * Thrust is ``b n |n|``, so a PD whose output is RPM has a loop gain that changes with the
      operating point; worst, the yaw moment of a difference w_z is ``4 b·arm·w_x·w_z/2``, which
      vanishes as the vehicle slows for a turn (seen in simulation as a yaw limit cycle).  So each
      PD computes a force or moment (gains in N or N·m per unit error), and its output becomes RPM
      through the inverse thruster curve before the mixer of eq. (4): channel 2 gives
      w_y = sgn(F)·sqrt(|F| / b) (eq. 6's square root, with the weight inside); channels 1 and 3
      give the common part w_x and difference w_z whose two thrusts produce exactly the surge
      force and yaw moment asked (:func:`allocate`; an RPM difference alone would also change the
      surge thrust once a thruster reverses).  Mixing and saturation stay in RPM.
    * Eq. (9): x there is the distance d [m] to the final path point.  ``1/(1 + e^(−a d + b))`` is
      a sigmoid in d: ``a`` [1/m] sets how sharp the slow-down is and ``b/a`` [m] is the distance at
      which the speed is halved.  ``sgn(x₃ − x)`` becomes "the final point is ahead" (cos of its
      bearing), so the vehicle backs up when it overshoots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from uv_common.config import setting
from uv_common.frames import wrap_angle
from uv_common.vehicle import THRUSTERS
from uv_control.mixer import ThrusterCommand, mix
from uv_control.pd import DiscretePD


@dataclass
class RegulatorConfig:
    """Gains named as in the paper, limits and the vehicle's constants (the node's parameters)."""

    v_max_mps: float = setting(1.0, 'V_max of eq. 8 [m/s]', 0.01, 10.0)
    lookahead_m: float = setting(1.5, 'distance along the path to the point steered at [m]', 0.05, 50.0)
    arrival_radius_m: float = setting(0.25, 'brake and hold inside this distance of the final point [m] '
                                      '(the end of eq. 9\'s slow-down)', 0.0, 10.0)
    slowdown_a_per_m: float = setting(3.0, 'a of eq. 9: sigmoid steepness [1/m]', 0.01, 100.0)
    slowdown_b: float = setting(1.5, 'b of eq. 9: speed halves at b/a metres from the final point', 0.0, 100.0)
    surge_kp: float = setting(40.0, 'k_p1 of eq. 5: surge P gain [N/(m/s)]', 0.0, 1e5)
    surge_kd: float = setting(0.0, 'k_d1 of eq. 5: surge D gain [N/(m/s²)]', 0.0, 1e5)
    depth_kp: float = setting(20.0, 'k_p2 of eq. 6: depth P gain [N/m]', 0.0, 1e5)
    depth_kd: float = setting(30.0, 'k_d2 of eq. 6: depth D gain [N/(m/s)]', 0.0, 1e5)
    yaw_kp: float = setting(8.0, 'k_p3 of eq. 7: yaw P gain [N·m/rad]', 0.0, 1e5)
    yaw_kd: float = setting(3.0, 'k_d3 of eq. 7: yaw D gain [N·m/(rad/s)]', 0.0, 1e5)
    derivative_filter_s: float = setting(0.1, 'first-order filter on the D-components [s]; 0 = none', 0.0, 10.0)
    net_weight_n: float = setting(-2.0, 'W − B [N] (negative = positively buoyant)', -1e5, 1e5)
    surge_drag_linear: float = setting(4.03, 'surge drag −X_u [N/(m/s)]', 0.0, 1e5)
    surge_drag_quadratic: float = setting(18.18, 'surge drag −X_u|u| [N/(m/s)²]', 0.0, 1e5)
    max_depth_rate_mps: float = setting(0.4, 'the depth setpoint follows the path at most this fast [m/s]',
                                        0.01, 10.0)
    hold_yaw_kp: float = setting(2.0, 'holding (stopped): yaw P gain [N·m/rad]', 0.0, 1e5)
    hold_yaw_kd: float = setting(2.0, 'holding (stopped): yaw D gain [N·m/(rad/s)]', 0.0, 1e5)
    hold_gain_speed_mps: float = setting(0.05, 'a stop steers the yaw with the hold gains once the surge speed is '
                                         'below this (until the next path) [m/s]', 0.0, 10.0)
    hold_speed_mps: float = setting(0.03, 'holding: horizontal thrusters off once the surge speed is below '
                                    'this (and the yaw settled; on again above twice it) [m/s]', 0.0, 10.0)
    hold_yaw_rad: float = setting(0.02, 'holding: the yaw error counted as settled (on again above twice it) [rad]',
                                  0.0, 3.2)
    hold_yaw_rate_radps: float = setting(0.02, 'holding: the yaw rate counted as settled (on again above twice '
                                         'it) [rad/s]', 0.0, 10.0)
    # The thrusters: the vehicle's, shared with the simulator (their parameter rows: ThrusterConfig).
    max_rpm: float = THRUSTERS.max_rpm
    thrust_coeff_n_per_rpm2: float = THRUSTERS.thrust_coeff_n_per_rpm2
    thruster_arm_m: float = THRUSTERS.thruster_arm_m

    def hover_rpm(self) -> float:
        """Eq. (6)'s feed-forward: vertical RPM whose thrust cancels W − B (positive = up)."""
        return thrust_to_rpm(self.net_weight_n, self.thrust_coeff_n_per_rpm2)

    def surge_drag_n(self, speed_mps: float) -> float:
        """Surge drag [N] at a speed: the thrust that holds it."""
        return self.surge_drag_linear * speed_mps + self.surge_drag_quadratic * speed_mps * abs(speed_mps)


def thrust_to_rpm(thrust_n: float, b: float) -> float:
    """Inverse thruster curve: the n [rev/min] with b n |n| = thrust [N]."""
    return math.copysign(math.sqrt(abs(thrust_n) / b), thrust_n)


def allocate(surge_force_n: float, yaw_moment_nm: float, b: float, arm_m: float
             ) -> tuple[float, float]:
    """The common speed w_x and difference w_z [rev/min] of eq. (4) whose thrusts give exactly a
    surge force [N] and a yaw moment [N·m]: each side's thrust F_x/2 ∓ M_z/(2·arm) through the
    inverse thruster curve, then w_x = (n_R + n_L)/2, w_z = n_R − n_L.
    """
    n_left = thrust_to_rpm(surge_force_n / 2.0 - yaw_moment_nm / (2.0 * arm_m), b)
    n_right = thrust_to_rpm(surge_force_n / 2.0 + yaw_moment_nm / (2.0 * arm_m), b)
    return (n_right + n_left) / 2.0, n_right - n_left


def desired_velocity(phi_rad: float, v_max_mps: float) -> tuple[float, float]:
    """Eq. (8): V₃ = V_max [cos φ, sin φ] (longitudinal, lateral) [m/s] toward the next point."""
    return v_max_mps * math.cos(phi_rad), v_max_mps * math.sin(phi_rad)


def slowdown_factor(distance_m: float, a_per_m: float, b: float) -> float:
    """Eq. (9)'s sigmoid 1 / (1 + e^(−a d + b)) of the distance d [m] to the final point."""
    z = -a_per_m * distance_m + b
    return 0.0 if z > 700.0 else 1.0 / (1.0 + math.exp(z))


def approach_speed(phi_final_rad: float, distance_m: float, cfg: RegulatorConfig) -> float:
    """Eq. (9): V₃ₓ = V_max cos φ sgn(ahead) / (1 + e^(−a d + b)) [m/s] near the final point."""
    # cos φ carries sgn(x₃ − x): negative once the final point is behind.
    return (cfg.v_max_mps * math.cos(phi_final_rad)
            * slowdown_factor(distance_m, cfg.slowdown_a_per_m, cfg.slowdown_b))


def lookahead_target(path_xy: np.ndarray, x: float, y: float, lookahead_m: float) -> np.ndarray:
    """The point of the path polyline ``lookahead_m`` of arc length beyond the vehicle's projection
    onto it (the path's end when the rest is shorter).

    A compiled loop with the arithmetic of :func:`lookahead_target_numpy`, in the same order
    (the same floats, without a dozen numpy calls on tiny arrays).
    """
    path_xy = np.asarray(path_xy, float)
    if len(path_xy) == 1:
        return path_xy[0]
    if not lookahead_m >= 0.0:
        return lookahead_target_numpy(path_xy, x, y, lookahead_m)
    tx, ty = _lookahead(np.ascontiguousarray(path_xy[:, :2]), float(x), float(y), float(lookahead_m))
    return np.array([tx, ty])


def lookahead_target_numpy(path_xy: np.ndarray, x: float, y: float, lookahead_m: float) -> np.ndarray:
    """:func:`lookahead_target` in numpy (the reference of the compiled form)."""
    if len(path_xy) == 1:
        return path_xy[0]
    a, d = path_xy[:-1], np.diff(path_xy, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / np.maximum(seg ** 2, 1e-12),
                0.0, 1.0)
    dist = np.hypot(a[:, 0] + t * d[:, 0] - x, a[:, 1] + t * d[:, 1] - y)
    k = int(np.argmin(dist))
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    s_target = arc[k] + t[k] * seg[k] + lookahead_m
    if s_target >= arc[-1]:
        return path_xy[-1]
    j = int(np.searchsorted(arc, s_target, side='right')) - 1
    return a[j] + (s_target - arc[j]) / max(seg[j], 1e-12) * d[j]


@njit(cache=True)
def _lookahead(p: np.ndarray, x: float, y: float, lookahead_m: float) -> tuple[float, float]:
    """(x, y) [m] of :func:`lookahead_target_numpy` on a path of at least 2 points and
    ``lookahead_m >= 0`` (the arithmetic in its order).
    """
    n = p.shape[0]
    seg = np.empty(n - 1)
    best = math.inf
    k, tk = 0, 0.0
    for i in range(n - 1):
        dx, dy = p[i + 1, 0] - p[i, 0], p[i + 1, 1] - p[i, 1]
        s = math.hypot(dx, dy)
        seg[i] = s
        t = ((x - p[i, 0]) * dx + (y - p[i, 1]) * dy) / max(s * s, 1e-12)
        t = min(max(t, 0.0), 1.0)
        dist = math.hypot(p[i, 0] + t * dx - x, p[i, 1] + t * dy - y)
        if dist < best or i == 0:
            best, k, tk = dist, i, t
    arc = np.empty(n)
    arc[0] = 0.0
    for i in range(n - 1):
        arc[i + 1] = arc[i] + seg[i]
    s_target = arc[k] + tk * seg[k] + lookahead_m
    if s_target >= arc[n - 1]:
        return p[n - 1, 0], p[n - 1, 1]
    j = 0
    while j < n and arc[j] <= s_target:
        j += 1
    j -= 1
    q = (s_target - arc[j]) / max(seg[j], 1e-12)
    return p[j, 0] + q * (p[j + 1, 0] - p[j, 0]), p[j, 1] + q * (p[j + 1, 1] - p[j, 1])


@njit(cache=True)
def _depth_at(p: np.ndarray, tx: float, ty: float) -> float:
    """The depth of :func:`path_depth_at_numpy` at the lookahead point (tx, ty) [m]."""
    n = p.shape[0]
    best = math.inf
    k, tk = 0, 0.0
    for i in range(n - 1):
        dx, dy = p[i + 1, 0] - p[i, 0], p[i + 1, 1] - p[i, 1]
        seg2 = max(dx * dx + dy * dy, 1e-12)
        t = ((tx - p[i, 0]) * dx + (ty - p[i, 1]) * dy) / seg2
        t = min(max(t, 0.0), 1.0)
        dist = math.hypot(p[i, 0] + t * dx - tx, p[i, 1] + t * dy - ty)
        if dist < best or i == 0:
            best, k, tk = dist, i, t
    return -(p[k, 2] + tk * (p[k + 1, 2] - p[k, 2]))


def path_depth_at(path_xyz: np.ndarray, x: float, y: float, lookahead_m: float) -> float:
    """The path's depth [m] (positive down, ``z = −depth``) at its lookahead point: the depth
    interpolated along the segment that holds the point :func:`lookahead_target` steers at.

    Compiled, with the arithmetic of :func:`path_depth_at_numpy` in its order.
    """
    path_xyz = np.asarray(path_xyz, float)
    if len(path_xyz) == 1:
        return float(-path_xyz[0, 2])
    if not lookahead_m >= 0.0:
        return path_depth_at_numpy(path_xyz, x, y, lookahead_m)
    p = np.ascontiguousarray(path_xyz[:, :3])
    tx, ty = _lookahead(p[:, :2].copy(), float(x), float(y), float(lookahead_m))
    return float(_depth_at(p, tx, ty))


def path_depth_at_numpy(path_xyz: np.ndarray, x: float, y: float, lookahead_m: float) -> float:
    """:func:`path_depth_at` in numpy (the reference of the compiled form)."""
    if len(path_xyz) == 1:
        return float(-path_xyz[0, 2])
    xy, z = path_xyz[:, :2], path_xyz[:, 2]
    target = lookahead_target_numpy(xy, x, y, lookahead_m)
    d = np.diff(xy, axis=0)
    seg2 = np.maximum((d ** 2).sum(axis=1), 1e-12)
    t = np.clip(((target - xy[:-1]) * d).sum(axis=1) / seg2, 0.0, 1.0)
    k = int(np.argmin(np.hypot(*(xy[:-1] + t[:, None] * d - target).T)))
    return float(-(z[k] + t[k] * (z[k + 1] - z[k])))


class DepthSetpoint:
    """The depth the depth channel holds: it follows the target at no more than
    ``max_rate_mps`` [m/s], so a depth step of the path becomes a ramp the vehicle can follow
    without overshoot (the vertical thruster is weak: about 0.7 m/s at full thrust).
    """

    def __init__(self, max_rate_mps: float) -> None:
        self.max_rate_mps = max_rate_mps
        self.depth_m: float | None = None

    def step(self, target_m: float, period_s: float) -> float:
        """The setpoint [m] after one period moving toward ``target_m`` [m]."""
        if self.depth_m is None:
            self.depth_m = target_m
        reach = self.max_rate_mps * max(period_s, 0.0)
        self.depth_m = min(max(target_m, self.depth_m - reach), self.depth_m + reach)
        return self.depth_m


@dataclass
class VehicleFeedback:
    """What the regulator measures: ENU position [m], yaw [rad], body surge speed [m/s], yaw rate
    [rad/s] (ENU, counter-clockwise positive).
    """

    x: float
    y: float
    z: float
    yaw: float
    surge_mps: float
    yaw_rate_radps: float = 0.0


class PositionPathRegulator:
    """Channels 1 (surge), 2 (depth), 3 (yaw) and the mixer, stepped once per control period."""

    def __init__(self, cfg: RegulatorConfig) -> None:
        self.cfg = cfg
        tau = cfg.derivative_filter_s
        self.surge = DiscretePD(cfg.surge_kp, cfg.surge_kd, tau)
        self.depth = DiscretePD(cfg.depth_kp, cfg.depth_kd, tau)
        self.yaw = DiscretePD(cfg.yaw_kp, cfg.yaw_kd, tau, angular=True)
        self.depth_setpoint = DepthSetpoint(cfg.max_depth_rate_mps)
        self.hold_yaw: float | None = None
        self.settled = False          # holding with the horizontal thrusters off (see stop)

    def follow(self, fb: VehicleFeedback, path_xy: np.ndarray, depth_m: float,
               period_s: float) -> ThrusterCommand:
        """One step along a path (N, 2) [m] in ``map`` at ``depth_m`` (positive down)."""
        cfg = self.cfg
        target = lookahead_target(path_xy, fb.x, fb.y, cfg.lookahead_m)
        phi = wrap_angle(math.atan2(target[1] - fb.y, target[0] - fb.x) - fb.yaw)
        final = path_xy[-1]
        d_final = math.hypot(final[0] - fb.x, final[1] - fb.y)
        if d_final <= cfg.arrival_radius_m:
            return self.stop(fb, depth_m, period_s)
        self.hold_yaw, self.settled = None, False
        self.yaw.k_p, self.yaw.k_d = cfg.yaw_kp, cfg.yaw_kd
        if d_final <= cfg.lookahead_m:
            # The final point is the target: slow down on it, eq. (9).
            phi_final = wrap_angle(math.atan2(final[1] - fb.y, final[0] - fb.x) - fb.yaw)
            v_des = approach_speed(phi_final, d_final, cfg)
        else:
            v_des = max(desired_velocity(phi, cfg.v_max_mps)[0], 0.0)               # eq. (8)
        return self._channels(fb, v_des, phi, depth_m, period_s)

    def stop(self, fb: VehicleFeedback, depth_m: float, period_s: float) -> ThrusterCommand:
        """Brake to zero surge, hold the yaw the stop began with, and hold depth; once settled
        (surge speed, yaw error and yaw rate inside ``hold_speed_mps``, ``hold_yaw_rad``,
        ``hold_yaw_rate_radps``) the horizontal thrusters go off until one of them leaves twice
        its band.

        Why: at rest both horizontal thrusters run about zero rpm, where a yaw moment is
        ``b n|n|`` of two propellers turning opposite ways behind their lag, and each sign change
        of the moment reverses both.  With the following gains (``yaw_kp``, ``yaw_kd``) that loop
        is unstable on the 6-DOF model: the differential grows from 1e-5 to ±1 000 rpm within 40 s
        of holding, as seen at sea.  So once slow (``hold_gain_speed_mps``: braking from speed is
        as before) the stop steers the yaw with the softer ``hold_yaw_kp``, ``hold_yaw_kd`` (stable
        there, thruster lag 0.1–0.2 s) and, settled, turns the horizontal thrusters off; the
        channels still run, so braking again starts without a derivative kick.
        """
        cfg = self.cfg
        if self.hold_yaw is None:
            self.hold_yaw = fb.yaw
        if abs(fb.surge_mps) <= cfg.hold_gain_speed_mps:
            self.yaw.k_p, self.yaw.k_d = cfg.hold_yaw_kp, cfg.hold_yaw_kd
        yaw_error = wrap_angle(self.hold_yaw - fb.yaw)
        cmd = self._channels(fb, 0.0, yaw_error, depth_m, period_s)
        self.settled = self._settled(fb, yaw_error, 2.0 if self.settled else 1.0)
        if self.settled:
            return ThrusterCommand(0.0, cmd.vertical_rpm, 0.0, abs(cmd.vertical_rpm) >= cfg.max_rpm)
        return cmd

    def _settled(self, fb: VehicleFeedback, yaw_error_rad: float, widen: float) -> bool:
        """Surge speed, yaw error and yaw rate all within ``widen`` times their hold bands."""
        cfg = self.cfg
        return (abs(fb.surge_mps) <= widen * cfg.hold_speed_mps and abs(yaw_error_rad) <= widen * cfg.hold_yaw_rad
                and abs(fb.yaw_rate_radps) <= widen * cfg.hold_yaw_rate_radps)

    def _channels(self, fb: VehicleFeedback, v_des: float, yaw_error: float, depth_m: float,
                  period_s: float) -> ThrusterCommand:
        cfg = self.cfg
        b = cfg.thrust_coeff_n_per_rpm2
        f_x = cfg.surge_drag_n(v_des) + self.surge.update(v_des - fb.surge_mps, period_s)   # eq. 5
        depth_sp = self.depth_setpoint.step(depth_m, period_s)
        f_z = cfg.net_weight_n + self.depth.update(-depth_sp - fb.z, period_s)              # eq. 6
        m_z = self.yaw.update(yaw_error, period_s)                                          # eq. 7
        w_x, w_z = allocate(f_x, m_z, b, cfg.thruster_arm_m)
        w_y = thrust_to_rpm(f_z, b)
        return mix(w_x, w_y, w_z, cfg.max_rpm)                                              # eq. 4

    def hover_only(self, all_zero: bool) -> ThrusterCommand:
        """Stale inputs: horizontal thrusters off; vertical at the hover feed-forward or off."""
        self.surge.reset()
        self.depth.reset()
        self.yaw.reset()
        self.settled = False
        return ThrusterCommand(0.0, 0.0 if all_zero else self.cfg.hover_rpm(), 0.0, False)


def warm_kernels() -> None:
    """Compile (or load from numba's cache) the lookahead and path-depth kernels on a tiny path;
    the regulator node calls it when it starts, so no control tick waits on compilation.
    """
    path = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, -1.0]])
    path_depth_at(path, 0.0, 0.0, 0.5)
    lookahead_target(path[:, :2], 0.0, 0.0, 0.5)
