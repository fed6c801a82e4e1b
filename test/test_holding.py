"""Reached means holding: after an arrival the regulator's stop law settles on the 6-DOF model.

In process, no ROS: :class:`PositionPathRegulator` at 20 Hz drives :class:`VehicleModel` (Fossen
6-DOF, thrusters with first-order lag) to the end of a path and then holds (an empty
``/local_plan``: what the node does at the goal or after the mapper died).  The truth is the
physics of a vehicle at rest: the horizontal thrusters have nothing to push against, so once
the brake is done the differential rpm and the yaw rate decay to (near) zero and stay there, and
the differential does not keep changing sign.  Before, the stop steered the yaw with the
following gains and the differential grew to ±1 000 rpm, changing sign about every 2 s; the
last row keeps that law to show the check catches it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from uv_control.regulator import PositionPathRegulator, RegulatorConfig, VehicleFeedback
from uv_sim.dynamics import VehicleModel, VehicleParams

PERIOD_S = 0.05          # the regulator's 20 Hz
SUBSTEPS = 5             # RK4 steps per period (the simulator's 50 Hz tick, 0.01 s dt)
HOLD_S = 40.0            # holding after the arrival [s]
SETTLE_S = 15.0          # the brake and any disturbance are over after this [s]


@dataclass(frozen=True)
class Case:
    """A path (N, 2) [m] driven from (0, 0) heading east, then held for ``HOLD_S``."""

    path: tuple[tuple[float, float], ...]
    thruster_lag_s: float = 0.1
    yaw_rate_kick_radps: float = 0.0          # a yaw-rate disturbance 5 s into the hold
    regulator: dict = field(default_factory=dict)


CASES = {
    'straight': Case(((0.0, 0.0), (10.0, 0.0))),
    'after-a-turn': Case(((0.0, 0.0), (6.0, 0.0), (6.0, 6.0))),
    'yaw-kicked-while-holding': Case(((0.0, 0.0), (10.0, 0.0)), yaw_rate_kick_radps=0.5),
    'slow-thrusters': Case(((0.0, 0.0), (10.0, 0.0)), thruster_lag_s=0.2, yaw_rate_kick_radps=0.3),
}
OLD_LAW = Case(((0.0, 0.0), (10.0, 0.0)), regulator=dict(hold_yaw_kp=8.0, hold_yaw_kd=3.0, hold_speed_mps=0.0))


def drive_and_hold(case: Case) -> np.ndarray:
    """Rows (time since the arrival [s], differential rpm right − left, yaw rate [rad/s]) of the hold."""
    model = VehicleModel(VehicleParams(thruster_time_constant_s=case.thruster_lag_s))
    model.set_pose_enu(0.0, 0.0, -2.0, 0.0)
    reg = PositionPathRegulator(RegulatorConfig(**case.regulator))
    path = np.array(case.path)
    arrived_s: float | None = None
    rows = []
    for k in range(int(120.0 / PERIOD_S)):
        t = k * PERIOD_S
        pos, rpy = model.pose_enu()
        tw = model.twist_flu()
        fb = VehicleFeedback(pos[0], pos[1], pos[2], rpy[2], tw[0], tw[5])
        if arrived_s is None and math.hypot(*(path[-1] - pos[:2])) <= reg.cfg.arrival_radius_m * 2:
            arrived_s = t                     # the planner's goal tolerance: /local_plan goes empty
        if arrived_s is None:
            cmd = reg.follow(fb, path, 2.0, PERIOD_S)
        else:
            if case.yaw_rate_kick_radps and abs(t - arrived_s - 5.0) < PERIOD_S / 2:
                model.state.nu[5] += case.yaw_rate_kick_radps        # FRD r: a push from outside
            cmd = reg.stop(fb, 2.0, PERIOD_S)
            rows.append((t - arrived_s, cmd.right_rpm - cmd.left_rpm, tw[5]))
            if t - arrived_s >= HOLD_S:
                break
        model.step_many(np.array(cmd.as_list()), PERIOD_S / SUBSTEPS, SUBSTEPS)
    assert arrived_s is not None, 'never arrived'
    return np.array(rows)


def sign_changes(values: np.ndarray, floor: float) -> int:
    """How often ``values`` change sign, counting only values beyond ``floor`` in magnitude."""
    s = np.sign(values[np.abs(values) > floor])
    return int(np.count_nonzero(s[1:] != s[:-1]))


@pytest.mark.parametrize('name', list(CASES))
def test_holding_settles_without_oscillation(name):
    rows = drive_and_hold(CASES[name])
    late = rows[rows[:, 0] >= SETTLE_S]
    assert np.abs(late[:, 1]).max() <= 20.0, f'differential up to {np.abs(late[:, 1]).max():.0f} rpm'
    assert np.abs(late[:, 2]).max() <= 0.005, f'yaw rate up to {np.abs(late[:, 2]).max():.4f} rad/s'
    assert sign_changes(late[:, 1], 1.0) <= 2
    assert sign_changes(rows[:, 1], 20.0) <= 12           # the brake itself: a few swings, no cycle


def test_the_old_stop_law_is_caught():
    late = drive_and_hold(OLD_LAW)
    late = late[late[:, 0] >= SETTLE_S]
    assert np.abs(late[:, 1]).max() > 200.0 or sign_changes(late[:, 1], 1.0) > 5
