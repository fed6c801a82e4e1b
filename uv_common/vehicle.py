"""The vehicle's thrusters, one home for the constants that the simulator (the vehicle as it is) and
the regulator (its model of it) must share (no rclpy).
"""

from __future__ import annotations

from dataclasses import dataclass

from uv_common.config import setting


@dataclass(frozen=True)
class ThrusterConfig:
    """Three thrusters, left, vertical, right: thrust = b n |n| [N] at n [rev/min], cut at ``max_rpm``."""

    thrust_coeff_n_per_rpm2: float = setting(3.5e-6, 'b in thrust = b n |n| [N/rpm²]', 1e-12, 1.0)
    max_rpm: float = setting(2500.0, 'thruster limit (saturation) [rev/min]', 1.0, 1e5)
    thruster_arm_m: float = setting(0.2, 'lateral offset of each horizontal thruster [m]', 0.01, 10.0)


THRUSTERS = ThrusterConfig()          # the defaults, for configs that hold the same fields
