"""Small pieces of the one-process speed-up (issue 27) against what they replace."""

from __future__ import annotations

import numpy as np

from uv_common import cdr
from uv_common.odometry import OdometryBytes, read_odometry


class _Log:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def warning(self, text: str, **_: object) -> None:
        self.lines.append(text)


def test_shared_odometry_bytes_read_once_as_plain_bytes():
    data = cdr.odometry_bytes(12, 500_000_000, 'map', 'base_link', (1.0, 2.0, -3.0, 0.0, 0.0, 0.3826834, 0.9238795),
                              (0.5, 0.0, 0.0, 0.0, 0.0, 0.1))
    shared = OdometryBytes(data)
    first = read_odometry(_Log(), shared)
    assert first == read_odometry(_Log(), data) and first.t_s == 12.5
    assert read_odometry(_Log(), shared) is first                # the next reader: the same sample
    assert shared == data and cdr.header_stamp_ns(shared) == 12_500_000_000


def test_shared_odometry_bytes_refused_once_warned_once():
    log = _Log()
    bad = OdometryBytes(cdr.odometry_bytes(1, 0, 'odom', 'base_link', (0.0,) * 6 + (1.0,), (0.0,) * 6))
    assert read_odometry(log, bad) is None and read_odometry(log, bad) is None
    assert len(log.lines) == 1 and 'frame' in log.lines[0]


def test_rk4_steps_equal_repeated_steps_with_noise():
    from uv_sim.dynamics import VehicleModel, VehicleParams
    a = VehicleModel(VehicleParams(), (0.1, 0.0, 0.0), 3.0, seed=9)
    b = VehicleModel(VehicleParams(), (0.1, 0.0, 0.0), 3.0, seed=9)
    for _ in range(10):
        for _ in range(5):
            a.step(np.array([2000.0, 100.0, 1500.0]), 0.004)
        b.step_many(np.array([2000.0, 100.0, 1500.0]), 0.004, 5)
    np.testing.assert_array_equal(a.state.vector(), b.state.vector())
