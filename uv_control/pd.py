"""The paper's discrete PD law with the D-component by the trapezoid rule (eqs. 5–7), no rclpy.

The paper (section III.A) computes each channel as ``w(i+1) = k_p e(i) + D(i)`` and says the
D-component is found "using the trapezoid formula".  For a derivative that is Tustin's substitution
``s ← (2/T)(z − 1)/(z + 1)``; with an optional first-order filter ``k_d s / (τ s + 1)`` it gives

    D(i) = ((2τ − T) D(i−1) + 2 k_d (e(i) − e(i−1))) / (2τ + T)

With τ = 0 this is the pure trapezoid differentiator ``D(i) = −D(i−1) + (2 k_d / T)(e(i) − e(i−1))``,
which is exact for a ramp but rings at the Nyquist frequency on noise; τ of a few sampling periods
tames it.  The first sample has no predecessor and gives D = 0 (no derivative kick).
"""

from __future__ import annotations

from uv_common.frames import wrap_angle


class DiscretePD:
    """One PD channel: ``u = k_p e + D`` with D by the trapezoid (Tustin) rule and filter τ."""

    def __init__(self, k_p: float, k_d: float, filter_time_constant_s: float = 0.0,
                 angular: bool = False) -> None:
        self.k_p = k_p
        self.k_d = k_d
        self.tau_s = filter_time_constant_s
        self.angular = angular
        self.reset()

    def reset(self) -> None:
        """Forget the previous error and D-component."""
        self._e_prev: float | None = None
        self.d_term = 0.0

    def update(self, error: float, period_s: float) -> float:
        """u(i+1) from e(i) and the sampling period T [s] since the previous call."""
        if self._e_prev is None or period_s <= 0.0:
            self.d_term = 0.0
        else:
            de = error - self._e_prev
            if self.angular:
                de = wrap_angle(de)
            two_tau = 2.0 * self.tau_s
            self.d_term = ((two_tau - period_s) * self.d_term + 2.0 * self.k_d * de) \
                / (two_tau + period_s)
        self._e_prev = error
        return self.k_p * error + self.d_term
