"""Tracks of moving obstacles, as the tracker estimates them and the planner predicts them (no rclpy).

One type for the mapper's tracker (which makes them and publishes them on ``/obstacles``), the planner
(which reads them back and predicts them over its rollouts' times) and every test and tool that reads
them. Positions are in ``map`` (ENU, z up, as :class:`uv_common.frames.Pose`: depth = -z), velocities
in ``map`` too, constant over a prediction (the constant-velocity model of the tracker's filter).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Track:
    """One tracked moving obstacle at the instant ``stamp_s`` [s].

    ``position_m``/``velocity_mps``: (x, y, z) [m], [m/s] in ``map`` (z = 0 in 2-D);
    ``size_m``: the extent of its returns along x, y, z [m]; ``radius_m``: the radius of the circle
    (sphere in 3-D) about ``position_m`` that holds them [m]; ``position_cov``/``velocity_cov``: 3×3
    covariances [m²], [m²/s²] (row-major tuples of 9); ``hits``: readings that confirmed it.
    """

    id: int
    stamp_s: float
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    radius_m: float
    size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    position_cov: tuple[float, ...] = (0.0,) * 9
    velocity_cov: tuple[float, ...] = (0.0,) * 9
    hits: int = 1

    def position_at(self, t_s: float) -> np.ndarray:
        """(x, y, z) [m] predicted at sim time ``t_s`` [s] (constant velocity)."""
        dt = t_s - self.stamp_s
        return np.asarray(self.position_m) + dt * np.asarray(self.velocity_mps)

    @property
    def speed_mps(self) -> float:
        """Horizontal and vertical speed together [m/s]."""
        return float(np.linalg.norm(self.velocity_mps))


@dataclass(frozen=True)
class TrackSet:
    """The tracks of one estimate made at ``stamp_s`` [s] (each track carries its own stamp too),
    as arrays for vectorised prediction.
    """

    stamp_s: float
    tracks: tuple[Track, ...] = field(default_factory=tuple)

    @staticmethod
    def of(stamp_s: float, tracks: Sequence[Track]) -> TrackSet:
        """A set from a sequence of tracks."""
        return TrackSet(stamp_s, tuple(tracks))

    def __len__(self) -> int:
        return len(self.tracks)

    @property
    def positions_m(self) -> np.ndarray:
        """(n, 3) positions [m] at ``stamp_s``."""
        return np.array([t.position_m for t in self.tracks], dtype=float).reshape(-1, 3)

    @property
    def velocities_mps(self) -> np.ndarray:
        """(n, 3) velocities [m/s]."""
        return np.array([t.velocity_mps for t in self.tracks], dtype=float).reshape(-1, 3)

    @property
    def radii_m(self) -> np.ndarray:
        """(n,) radii [m]."""
        return np.array([t.radius_m for t in self.tracks], dtype=float)

    @property
    def stamps_s(self) -> np.ndarray:
        """(n,) the instants [s] of each track's estimate (``stamp_s`` for a tracker's set)."""
        return np.array([t.stamp_s for t in self.tracks], dtype=float)

    def predict(self, times_s: np.ndarray) -> np.ndarray:
        """(n, len(times_s), 3) positions [m] at sim times ``times_s`` [s] (constant velocity from
        each track's own stamp).
        """
        dt = np.asarray(times_s, dtype=float)[None, :] - self.stamps_s[:, None]
        return self.positions_m[:, None, :] + dt[:, :, None] * self.velocities_mps[:, None, :]
