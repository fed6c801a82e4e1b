"""Stamps: builtin_interfaces/Time to seconds and back (no rclpy).  Angles and rotations are in
:mod:`uv_common.frames`.
"""

from __future__ import annotations

from typing import Any


def stamp_to_sec(stamp: Any) -> float:
    """builtin_interfaces/Time to seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def sec_to_stamp(t_s: float, stamp: Any) -> Any:
    """Fill builtin_interfaces/Time ``stamp`` with ``t_s`` [s] (≥ 0); returns it."""
    ns = int(round(t_s * 1e9))
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    return stamp
