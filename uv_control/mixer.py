"""Thruster mixing, the paper's eq. (4), with saturation that keeps the yaw difference (no rclpy)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ThrusterCommand:
    """RPM of [left, vertical, right] and whether any channel was cut at the limit."""

    left_rpm: float
    vertical_rpm: float
    right_rpm: float
    saturated: bool

    def as_list(self) -> list[float]:
        """[left, vertical, right] [rev/min], the order of ``/thrusters/rpm``."""
        return [self.left_rpm, self.vertical_rpm, self.right_rpm]


def mix(w_x_rpm: float, w_y_rpm: float, w_z_rpm: float, max_rpm: float) -> ThrusterCommand:
    """Eq. (4): left = w_x − w_z/2, vertical = w_y, right = w_x + w_z/2 [rev/min].

    A positive yaw command w_z makes the right thruster faster, which turns the vehicle to port
    (yaw increases, REP-103).  Past ``max_rpm`` the common part w_x is reduced first so the
    difference, i.e. the turn, is kept; only a difference beyond 2·max_rpm is cut itself.
    """
    half = w_z_rpm / 2.0
    saturated = False
    if abs(half) > max_rpm:
        half = max_rpm if half > 0 else -max_rpm
        saturated = True
    room = max_rpm - abs(half)
    if abs(w_x_rpm) > room:
        w_x_rpm = room if w_x_rpm > 0 else -room
        saturated = True
    if abs(w_y_rpm) > max_rpm:
        w_y_rpm = max_rpm if w_y_rpm > 0 else -max_rpm
        saturated = True
    return ThrusterCommand(w_x_rpm - half, w_y_rpm, w_x_rpm + half, saturated)
