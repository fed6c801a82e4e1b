"""Recent vehicle poses by stamp, to find the pose at a sensor message's stamp (no rclpy).

One history for 2-D and 3-D: each sample is a full :class:`Pose` (position, yaw and the unit
quaternion of the orientation); :meth:`PoseHistory.at` interpolates position linearly, yaw along
the shorter way round and the orientation by normalised linear quaternion interpolation, so a 2-D
reader takes ``x``, ``y``, ``yaw`` and a 3-D one ``position`` and ``rotation()`` of the same pose.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

IDENTITY_Q = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Pose:
    """A vehicle pose in ``map``: position [m] (ENU, z up), yaw [rad] and unit quaternion (x, y, z, w)
    of the orientation body → map.
    """

    x: float
    y: float
    yaw: float
    z: float = 0.0
    quaternion: tuple[float, float, float, float] = IDENTITY_Q

    @property
    def position(self) -> np.ndarray:
        """(x, y, z) [m]."""
        return np.array([self.x, self.y, self.z])

    @property
    def depth_m(self) -> float:
        """Depth [m], positive down."""
        return -self.z

    def rotation(self) -> np.ndarray:
        """Rotation matrix (3, 3) body → map."""
        return Rotation.from_quat(self.quaternion).as_matrix()


def interpolate(a: float, p0: Pose, p1: Pose) -> Pose:
    """The pose a fraction ``a`` of the way from ``p0`` to ``p1``."""
    dw = (p1.yaw - p0.yaw + math.pi) % (2 * math.pi) - math.pi
    q0, q1 = np.asarray(p0.quaternion), np.asarray(p1.quaternion)
    if np.dot(q0, q1) < 0:
        q1 = -q1
    q = q0 + a * (q1 - q0)
    q = q / np.linalg.norm(q)
    return Pose(p0.x + a * (p1.x - p0.x), p0.y + a * (p1.y - p0.y), p0.yaw + a * dw,
                p0.z + a * (p1.z - p0.z), (float(q[0]), float(q[1]), float(q[2]), float(q[3])))


class PoseHistory:
    """Recent (t [s], :class:`Pose`) samples, in stamp order, kept for ``horizon_s``."""

    def __init__(self, horizon_s: float = 2.0) -> None:
        self.horizon_s = horizon_s
        self._t: list[float] = []
        self._pose: list[Pose] = []

    @property
    def latest_s(self) -> float | None:
        """Time [s] of the newest sample, None when empty."""
        return self._t[-1] if self._t else None

    def __len__(self) -> int:
        return len(self._t)

    def add(self, t_s: float, pose: Pose) -> None:
        """Append a sample (out-of-order samples are ignored) and forget old ones."""
        if self._t and t_s <= self._t[-1]:
            return
        self._t.append(t_s)
        self._pose.append(pose)
        while self._t and self._t[0] < t_s - self.horizon_s:
            self._t.pop(0)
            self._pose.pop(0)

    def at(self, t_s: float, tolerance_s: float) -> Pose | None:
        """The pose interpolated at ``t_s`` [s]; the nearest sample if within ``tolerance_s`` [s]
        outside the history; None when no sample is that close.
        """
        if not self._t:
            return None
        i = bisect.bisect_left(self._t, t_s)
        if 0 < i < len(self._t):
            t0, t1 = self._t[i - 1], self._t[i]
            return interpolate((t_s - t0) / (t1 - t0), self._pose[i - 1], self._pose[i])
        j = 0 if i == 0 else len(self._t) - 1
        return self._pose[j] if abs(self._t[j] - t_s) <= tolerance_s else None


# ---- the planner node's current calls (x, y, yaw tuples; position and rotation) --------------------

class PlanarPoseHistory(PoseHistory):
    """:class:`PoseHistory` fed and read as (x, y, yaw) [m, m, rad] (the planner node's 2-D calls)."""

    def add(self, t_s: float, x_m: float, y_m: float, yaw_rad: float) -> None:  # type: ignore[override]
        """Append a planar sample."""
        super().add(t_s, Pose(x_m, y_m, yaw_rad))

    def at(self, t_s: float, tolerance_s: float) -> tuple[float, float, float] | None:  # type: ignore[override]
        """(x, y, yaw) at ``t_s`` (see :meth:`PoseHistory.at`)."""
        p = super().at(t_s, tolerance_s)
        return None if p is None else (p.x, p.y, p.yaw)


class SpatialPoseHistory(PoseHistory):
    """:class:`PoseHistory` fed with (position (3,), quaternion (4,)) and read as (position (3,),
    rotation (3, 3)) (the planner node's 3-D calls).
    """

    def add(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> None:  # type: ignore[override]
        """Append a sample."""
        x, y, z = (float(v) for v in position)
        q = tuple(float(v) for v in quaternion)
        super().add(t_s, Pose(x, y, 0.0, z, q))  # type: ignore[arg-type]

    def at(self, t_s: float, tolerance_s: float) -> tuple[np.ndarray, np.ndarray] | None:  # type: ignore[override]
        """(position, rotation body → map) at ``t_s`` (see :meth:`PoseHistory.at`)."""
        p = super().at(t_s, tolerance_s)
        return None if p is None else (p.position, p.rotation())
