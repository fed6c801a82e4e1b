"""6-DOF vehicle dynamics in Fossen's form, three thrusters with first-order lag (no rclpy).

The paper (section II) writes the model as kinematics (1), rigid-body dynamics with added mass (2)
and actuator dynamics (3).  Here they are, in Fossen's notation (Handbook of Marine Craft
Hydrodynamics and Motion Control, 2011):

* kinematics, eq. (1):  η̇ = J(η) ν, with η = [x, y, z, φ, θ, ψ] in NED and ν = [u, v, w, p, q, r]
  in the body frame FRD;
* dynamics, eq. (2):    M_RB ν̇ + C_RB(ν) ν + M_A ν̇_r + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η)
  = τ + τ_dist, with ν_r = ν − ν_c the velocity relative to a constant, irrotational current;
* thrusters, eq. (3):   T ṅ + n = sat(n_cmd), thrust = b · n · |n| with n in rev/min.

Internally everything is NED/FRD as Fossen writes it; :func:`ned_to_enu_pose` and
:func:`frd_to_flu_twist` give the REP-103 (ENU/FLU) values every message carries.

Thruster layout (the paper's eq. 4): left and right horizontal thrusters at ``±arm_m`` from the
centre line push along +x (surge, yaw by their difference); one vertical thruster at the origin
pushes up (−z in FRD) for positive RPM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from uv_common.frames import wrap_angle
from uv_common.vehicle import THRUSTERS


@dataclass
class VehicleParams:
    """Mass, inertia, hydrodynamic and thruster parameters (SI units; RPM for thrusters).

    Defaults: a BlueROV2-class vehicle after von Benzon et al., "An Open-Source Benchmark Simulator:
    Control of a BlueROV2 Underwater Robot", JMSE 10(12):1898, 2022 (table of rigid-body, added-mass
    and damping values), reduced to three thrusters; see ``config/vehicle_sim.yaml``.
    """

    mass_kg: float = 11.5
    inertia_kgm2: tuple[float, float, float] = (0.16, 0.16, 0.16)
    r_g_m: tuple[float, float, float] = (0.0, 0.0, 0.02)       # centre of gravity, FRD
    r_b_m: tuple[float, float, float] = (0.0, 0.0, -0.2)       # centre of buoyancy, FRD
    buoyancy_n: float = 114.8
    gravity_mps2: float = 9.81
    added_mass: tuple[float, ...] = (5.5, 12.7, 14.57, 0.12, 0.12, 0.12)   # −X_u̇ … −N_ṙ
    linear_damping: tuple[float, ...] = (4.03, 6.22, 5.18, 0.07, 0.07, 0.07)  # −X_u … −N_r
    quadratic_damping: tuple[float, ...] = (18.18, 21.66, 36.99, 1.55, 1.55, 1.55)  # −X_u|u| …
    thrust_coeff_n_per_rpm2: float = THRUSTERS.thrust_coeff_n_per_rpm2      # b in thrust = b n |n|
    max_rpm: float = THRUSTERS.max_rpm
    thruster_time_constant_s: float = 0.1
    arm_m: float = THRUSTERS.thruster_arm_m      # lateral offset of each horizontal thruster

    @property
    def weight_n(self) -> float:
        """W = m g [N]."""
        return self.mass_kg * self.gravity_mps2

    def hover_rpm(self) -> float:
        """Vertical-thruster RPM that cancels the net weight W − B (positive RPM pushes up)."""
        net = self.weight_n - self.buoyancy_n
        return math.copysign(math.sqrt(abs(net) / self.thrust_coeff_n_per_rpm2), net)

    def terminal_surge_mps(self, rpm: float) -> float:
        """Steady surge speed [m/s] with both horizontal thrusters at ``rpm`` (thrust = drag)."""
        thrust = 2.0 * self.thrust_coeff_n_per_rpm2 * rpm * abs(rpm)
        lin, quad = self.linear_damping[0], self.quadratic_damping[0]
        u = (-lin + math.sqrt(lin * lin + 4.0 * quad * abs(thrust))) / (2.0 * quad)
        return math.copysign(u, thrust)


@njit(cache=True)
def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix S(a) with S(a) b = a × b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@njit(cache=True)
def rotation_ned(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_b^n(Θ) = Rz(ψ) Ry(θ) Rx(φ): body FRD to NED."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
        [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
        [-st, ct * sf, ct * cf]])


@njit(cache=True)
def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """T_Θ(Θ): body angular velocity to Euler-angle rates (singular at θ = ±90°)."""
    cf, sf, ct, tt = math.cos(phi), math.sin(phi), math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


@njit(cache=True)
def coriolis_force(mass_matrix: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(ν) ν for a symmetric 6×6 inertia matrix, in Kirchhoff's form (Fossen 2011, eq. 6.43):
    with momentum p = M ν = [p₁; p₂], C(ν) ν = [ω × p₁; v × p₁ + ω × p₂].
    """
    p = mass_matrix @ nu
    v, w = nu[:3].copy(), nu[3:].copy()
    p1, p2 = p[:3].copy(), p[3:].copy()
    return np.concatenate((np.cross(w, p1), np.cross(v, p1) + np.cross(w, p2)))


@njit(cache=True)
def restoring_force(weight_n: float, buoyancy_n: float, r_g: np.ndarray, r_b: np.ndarray,
                    phi: float, theta: float) -> np.ndarray:
    """g(η): weight W against buoyancy B (Fossen 2011, eq. 4.6), NED/FRD."""
    W, B = weight_n, buoyancy_n
    xg, yg, zg = r_g[0], r_g[1], r_g[2]
    xb, yb, zb = r_b[0], r_b[1], r_b[2]
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([
        (W - B) * st,
        -(W - B) * ct * sf,
        -(W - B) * ct * cf,
        -(yg * W - yb * B) * ct * cf + (zg * W - zb * B) * ct * sf,
        (zg * W - zb * B) * st + (xg * W - xb * B) * ct * cf,
        -(xg * W - xb * B) * ct * sf - (yg * W - yb * B) * st])


@njit(cache=True)
def thruster_wrench(b: float, arm_m: float, rpm: np.ndarray) -> np.ndarray:
    """τ [N, N·m] in FRD from thruster speeds [left, vertical, right] [rev/min]; thrust b n |n|.

    Left sits at y = −arm (FRD, y to starboard), right at +arm, so N = arm (F_left − F_right):
    the right thruster faster turns the vehicle to port (yaw increases in ENU).
    """
    f = b * rpm * np.abs(rpm)
    return np.array([f[0] + f[2], 0.0, -f[1], 0.0, 0.0, arm_m * (f[0] - f[2])])


@njit(cache=True)
def fossen_derivative(x: np.ndarray, rpm_cmd: np.ndarray, tau_dist: np.ndarray,
                      m_rb: np.ndarray, m_a: np.ndarray, m_inv: np.ndarray,
                      d_lin: np.ndarray, d_quad: np.ndarray, current_ned: np.ndarray,
                      r_g: np.ndarray, r_b: np.ndarray, scalars: np.ndarray) -> np.ndarray:
    """ẋ of the 15 states [η, ν, n] for the paper's eqs. (1)–(3) in Fossen's form.

    ``scalars`` = [W (N), B (N), b (N/rpm²), arm (m), thruster time constant (s)].
    """
    eta, nu, rpm = x[:6], x[6:12], x[12:15]
    phi, theta, psi = eta[3], eta[4], eta[5]
    r = rotation_ned(phi, theta, psi)
    v_c = r.T @ current_ned                               # current in body axes
    nu_r = nu.copy()
    nu_r[:3] -= v_c
    # A constant NED current seen from the turning body: d/dt v_c = −ω × v_c.
    nu_c_dot = np.zeros(6)
    nu_c_dot[:3] = -np.cross(nu[3:].copy(), v_c)
    damping = (d_lin + d_quad * np.abs(nu_r)) * nu_r
    tau = thruster_wrench(scalars[2], scalars[3], rpm) + tau_dist
    rhs = (tau - coriolis_force(m_rb, nu) - coriolis_force(m_a, nu_r) - damping
           - restoring_force(scalars[0], scalars[1], r_g, r_b, phi, theta) + m_a @ nu_c_dot)
    out = np.empty(15)
    out[:3] = r @ nu[:3].copy()
    out[3:6] = euler_rate_matrix(phi, theta) @ nu[3:].copy()
    out[6:12] = m_inv @ rhs
    out[12:15] = (rpm_cmd - rpm) / scalars[4]
    return out


@njit(cache=True)
def rk4_step(x: np.ndarray, rpm_cmd: np.ndarray, tau_dist: np.ndarray, dt_s: float,
             m_rb: np.ndarray, m_a: np.ndarray, m_inv: np.ndarray, d_lin: np.ndarray,
             d_quad: np.ndarray, current_ned: np.ndarray, r_g: np.ndarray, r_b: np.ndarray,
             scalars: np.ndarray) -> np.ndarray:
    """One classical Runge–Kutta step of :func:`fossen_derivative`; Euler angles wrapped."""
    a = (tau_dist, m_rb, m_a, m_inv, d_lin, d_quad, current_ned, r_g, r_b, scalars)
    k1 = fossen_derivative(x, rpm_cmd, *a)
    k2 = fossen_derivative(x + 0.5 * dt_s * k1, rpm_cmd, *a)
    k3 = fossen_derivative(x + 0.5 * dt_s * k2, rpm_cmd, *a)
    k4 = fossen_derivative(x + dt_s * k3, rpm_cmd, *a)
    y = x + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    for i in range(3, 6):
        y[i] = (y[i] + math.pi) % (2.0 * math.pi) - math.pi
    return y


@njit(cache=True)
def rk4_steps(x: np.ndarray, rpm_cmd: np.ndarray, tau_dist: np.ndarray, dt_s: float,
              m_rb: np.ndarray, m_a: np.ndarray, m_inv: np.ndarray, d_lin: np.ndarray,
              d_quad: np.ndarray, current_ned: np.ndarray, r_g: np.ndarray, r_b: np.ndarray,
              scalars: np.ndarray) -> np.ndarray:
    """One :func:`rk4_step` per row of ``tau_dist`` (steps, 6), the same command: one call for a tick."""
    for i in range(tau_dist.shape[0]):
        x = rk4_step(x, rpm_cmd, tau_dist[i], dt_s, m_rb, m_a, m_inv, d_lin, d_quad, current_ned, r_g, r_b,
                     scalars)
    return x


@dataclass
class VehicleState:
    """The one place the simulated state lives: η (NED), ν (FRD), thruster speeds [rpm]."""

    eta: np.ndarray = field(default_factory=lambda: np.zeros(6))
    nu: np.ndarray = field(default_factory=lambda: np.zeros(6))
    rpm: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def vector(self) -> np.ndarray:
        """All 15 states in one vector."""
        return np.concatenate([self.eta, self.nu, self.rpm])


class VehicleModel:
    """Fossen 6-DOF model with current, force noise and thruster lag, integrated by RK4."""

    def __init__(self, params: VehicleParams, current_ned_mps: tuple[float, float, float] = (0, 0, 0),
                 force_noise_sigma_n: float = 0.0, seed: int = 0) -> None:
        self.params = params
        m = params.mass_kg
        rg = np.asarray(params.r_g_m, float)
        m_rb = np.zeros((6, 6))
        m_rb[:3, :3] = m * np.eye(3)
        m_rb[:3, 3:] = -m * skew(rg)
        m_rb[3:, :3] = m * skew(rg)
        m_rb[3:, 3:] = np.diag(params.inertia_kgm2) - m * skew(rg) @ skew(rg)
        m_a = np.diag(np.asarray(params.added_mass, float))
        self.m_rb, self.m_a = m_rb, m_a
        self._args = (m_rb, m_a, np.linalg.inv(m_rb + m_a),
                      np.asarray(params.linear_damping, float),
                      np.asarray(params.quadratic_damping, float),
                      np.asarray(current_ned_mps, float), rg, np.asarray(params.r_b_m, float),
                      np.array([params.weight_n, params.buoyancy_n, params.thrust_coeff_n_per_rpm2,
                                params.arm_m, params.thruster_time_constant_s]))
        self.force_noise_sigma_n = force_noise_sigma_n
        self._rng = np.random.default_rng(seed)
        self.state = VehicleState()

    def step(self, rpm_cmd: np.ndarray, dt_s: float) -> None:
        """Advance the state by ``dt_s`` with one RK4 step; the command is saturated first.

        Force noise (σ per linear axis [N]) is drawn once per step and held over it.
        """
        cmd = np.clip(np.asarray(rpm_cmd, float), -self.params.max_rpm, self.params.max_rpm)
        tau_dist = np.zeros(6)
        if self.force_noise_sigma_n > 0.0:
            tau_dist[:3] = self._rng.normal(0.0, self.force_noise_sigma_n, 3)
        x = rk4_step(self.state.vector(), cmd, tau_dist, dt_s, *self._args)
        self.state = VehicleState(eta=x[:6], nu=x[6:12], rpm=x[12:15])

    def step_many(self, rpm_cmd: np.ndarray, dt_s: float, steps: int) -> None:
        """``steps`` calls of :meth:`step` with the same command (the same floats, the noise drawn
        in the same order), in one compiled call (:func:`rk4_steps`).
        """
        if steps <= 0:
            return
        cmd = np.clip(np.asarray(rpm_cmd, float), -self.params.max_rpm, self.params.max_rpm)
        tau_dist = np.zeros((steps, 6))
        if self.force_noise_sigma_n > 0.0:       # drawn in one call: the same stream as 3 per step
            tau_dist[:, :3] = self._rng.normal(0.0, self.force_noise_sigma_n, (steps, 3))
        x = rk4_steps(self.state.vector(), cmd, tau_dist, dt_s, *self._args)
        self.state = VehicleState(eta=x[:6], nu=x[6:12], rpm=x[12:15])

    def kinetic_energy_j(self) -> float:
        """½ νᵀ (M_RB + M_A) ν [J] (no current)."""
        nu = self.state.nu
        return 0.5 * float(nu @ (self.m_rb + self.m_a) @ nu)

    def potential_energy_j(self) -> float:
        """Restoring potential [J] relative to upright at depth 0: (W−B)(−z_up) + pendulum term."""
        p = self.params
        eta = self.state.eta
        bg = p.weight_n * np.asarray(p.r_g_m) - p.buoyancy_n * np.asarray(p.r_b_m)
        # Moments of g(η) derive from V = bg_z (1 − cosφ cosθ) for bg_x = bg_y = 0.
        return float((p.weight_n - p.buoyancy_n) * eta[2]
                     + bg[2] * (1.0 - math.cos(eta[3]) * math.cos(eta[4])))

    # ---- REP-103 views of the state -----------------------------------------------------------

    def pose_enu(self) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and roll/pitch/yaw [rad] of ``base_link`` (FLU) in ``map`` (ENU)."""
        return ned_to_enu_pose(self.state.eta)

    def twist_flu(self) -> np.ndarray:
        """Body twist [m/s, rad/s] in FLU."""
        return frd_to_flu_twist(self.state.nu)

    def set_pose_enu(self, x: float, y: float, z: float, yaw: float) -> None:
        """Place the vehicle at rest at an ENU position [m] and yaw [rad] (level)."""
        self.state = VehicleState(eta=np.array([y, x, -z, 0.0, 0.0,
                                                float(wrap_angle(np.pi / 2 - yaw))]))


def ned_to_enu_pose(eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """η (NED, FRD attitude) to ENU position [m] and FLU roll, pitch, yaw [rad]."""
    pos = np.array([eta[1], eta[0], -eta[2]])
    rpy = np.array([eta[3], -eta[4], float(wrap_angle(np.pi / 2 - eta[5]))])
    return pos, rpy


def frd_to_flu_twist(nu: np.ndarray) -> np.ndarray:
    """Body twist FRD to FLU: y and z axes flip."""
    return nu * np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
