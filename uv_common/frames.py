"""Frames and geometry in one room (no rclpy): angles, rotations, the sensor mounts and the pose history.

Conventions (REP-103): ``map`` is ENU, ``base_link`` FLU; quaternions are (x, y, z, w) as in
geometry_msgs/Quaternion; roll, pitch, yaw [rad] are the angles of Rz(yaw) Ry(pitch) Rx(roll)
(tf2's setRPY).  The rotation matrices come from scipy's :class:`~scipy.spatial.transform.Rotation`;
the scalar conversions the 2-D runs feed on every message (quaternion from roll/pitch/yaw for
``/odom``, yaw from a quaternion for the regulator and the mapper) stay closed forms, so their
results are the bits they always were.

A mount is the transform parent ← child of TF (`base_link → radar_link`): a point p given in the
child frame is ``R @ p + t`` in the parent frame.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from scipy.spatial.transform import Rotation

A = TypeVar('A', float, np.ndarray)


def wrap_angle(a: A) -> A:
    """An angle [rad] (or an array of them) wrapped to [−π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation Rz(yaw) Ry(pitch) Rx(roll); angles [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a quaternion (the rotation about z of its Rz Ry Rx angles)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rotation_matrix_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """3×3 rotation Rz(yaw) Ry(pitch) Rx(roll); angles [rad] (e.g. ``base_link`` → ``map``).

    scipy's ``Rotation.from_euler('ZYX', [yaw, pitch, roll]).as_matrix()``, the same floats (the
    elementary quaternions composed, then the matrix, in its order of operations;
    ``test/test_mounts.py``), in plain float arithmetic: ~9× faster per call (the simulator builds
    one per ping, sweep and altitude reading).
    """
    def half(angle: float, axis: int) -> tuple[float, float, float, float]:
        q = [0.0, 0.0, 0.0, math.cos(angle / 2.0)]
        q[axis] = math.sin(angle / 2.0)
        return q[0], q[1], q[2], q[3]

    def compose(p: tuple[float, ...], q: tuple[float, ...]) -> tuple[float, float, float, float]:
        c0, c1, c2 = p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]
        return (p[3] * q[0] + q[3] * p[0] + c0, p[3] * q[1] + q[3] * p[1] + c1, p[3] * q[2] + q[3] * p[2] + c2,
                p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2])

    x, y, z, w = compose(compose(half(yaw, 2), half(pitch, 1)), half(roll, 0))
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]])


def rotation_matrix_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """3×3 rotation of the quaternion (x, y, z, w), normalised first.

    Raises ValueError for a quaternion that is zero or not finite (no rotation to take from it).
    """
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f'quaternion ({x}, {y}, {z}, {w}) has no rotation: zero or not finite')
    return Rotation.from_quat([x / n, y / n, z / n, w / n]).as_matrix()


def rpy_from_rotation_matrix(r: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] with Rz(yaw) Ry(pitch) Rx(roll) = ``r``; pitch in [-π/2, π/2].

    At pitch = ±π/2 only roll ∓ yaw is defined: roll is then 0 and yaw carries the rotation.
    (scipy's ``as_euler`` does the same but warns of the gimbal lock each time: a sensor pointing
    straight down is a mount, not a problem.)
    """
    sp = -float(r[2, 0])
    pitch = math.asin(max(-1.0, min(1.0, sp)))
    if abs(sp) < 1.0 - 1e-12:
        roll = math.atan2(float(r[2, 1]), float(r[2, 2]))
        yaw = math.atan2(float(r[1, 0]), float(r[0, 0]))
    else:
        roll = 0.0
        yaw = math.atan2(-float(r[0, 1]), float(r[1, 1]))
    return roll, pitch, yaw


@dataclass(frozen=True)
class Mount:
    """A child frame's pose in its parent frame: offsets x, y, z [m] and roll, pitch, yaw [rad]."""

    parent_frame: str
    child_frame: str
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if not self.parent_frame or not self.child_frame:
            raise ValueError(f'mount needs both frame ids, got {self.parent_frame!r} → {self.child_frame!r}')
        for name in ('x', 'y', 'z', 'roll', 'pitch', 'yaw'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'mount {self.parent_frame} → {self.child_frame}: {name} is not finite')

    @classmethod
    def from_transform(cls, parent_frame: str, child_frame: str, translation_xyz: Sequence[float],
                       quaternion_xyzw: Sequence[float]) -> Mount:
        """The mount of a TF transform parent → child: translation [m] and rotation (x, y, z, w)."""
        rpy = rpy_from_rotation_matrix(rotation_matrix_from_quaternion(*quaternion_xyzw))
        tx, ty, tz = (float(v) for v in translation_xyz)
        return cls(parent_frame, child_frame, tx, ty, tz, *rpy)

    def translation(self) -> np.ndarray:
        """Offset of the child origin in the parent frame, shape (3,) [m]."""
        return np.array([self.x, self.y, self.z])

    def rotation_matrix(self) -> np.ndarray:
        """3×3 rotation taking child-frame vectors to the parent frame."""
        return rotation_matrix_from_rpy(self.roll, self.pitch, self.yaw)

    def quaternion(self) -> tuple[float, float, float, float]:
        """The rotation as a quaternion (x, y, z, w), for geometry_msgs/Transform."""
        return quaternion_from_rpy(self.roll, self.pitch, self.yaw)

    def to_matrix(self) -> np.ndarray:
        """4×4 homogeneous transform parent ← child."""
        m = np.eye(4)
        m[:3, :3] = self.rotation_matrix()
        m[:3, 3] = self.translation()
        return m

    def transform_points(self, points: np.ndarray) -> np.ndarray:
        """Points (N, 3) in the child frame [m] → the same points (N, 3) in the parent frame [m]."""
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f'points must have shape (N, 3), got {p.shape}')
        return p @ self.rotation_matrix().T + self.translation()

    @classmethod
    def from_xyz_rpy(cls, parent_frame: str, child_frame: str, xyz: Sequence[float],
                     rpy: Sequence[float]) -> Mount:
        """The mount of offsets ``xyz`` [m] and angles ``rpy`` [rad] (three each, as parameters give them)."""
        xyz, rpy = list(xyz), list(rpy)
        if len(xyz) != 3 or len(rpy) != 3:
            raise ValueError(f'mount {parent_frame} → {child_frame}: want 3 offsets and 3 angles, '
                             f'got {xyz} and {rpy}')
        return cls(parent_frame, child_frame, *(float(v) for v in xyz), *(float(v) for v in rpy))

    def is_identity(self) -> bool:
        """True when the child frame is the parent frame (zero offset, no rotation)."""
        return (self.x, self.y, self.z, self.roll, self.pitch, self.yaw) == (0.0,) * 6

    def then(self, other: Mount) -> Mount:
        """The mount a → c of this one (a → b) followed by ``other`` (b → c)."""
        if other.parent_frame != self.child_frame:
            raise ValueError(f'cannot chain {self.parent_frame} → {self.child_frame} with '
                             f'{other.parent_frame} → {other.child_frame}')
        m = self.to_matrix() @ other.to_matrix()
        return Mount(self.parent_frame, other.child_frame, *(float(v) for v in m[:3, 3]),
                     *rpy_from_rotation_matrix(m[:3, :3]))

    def planar(self, max_tilt_rad: float) -> PlanarMount:
        """The mount of a 2-D scanner as the map sees it: x, y offsets, yaw, mirrored or not.

        A fan is horizontal when the child's z axis is within ``max_tilt_rad`` of the parent's z
        axis (or of −z: a scanner mounted upside down, whose beam angles then run clockwise).
        Raises MountError for a fan tilted more than that (not a horizontal scan).
        """
        r = self.rotation_matrix()
        tilt = math.acos(max(-1.0, min(1.0, abs(float(r[2, 2])))))
        if tilt > max_tilt_rad:
            raise MountError(f'mount {self.parent_frame} → {self.child_frame} tilts the fan '
                             f'{math.degrees(tilt):.1f}° out of the horizontal (roll {self.roll:.3g}, '
                             f'pitch {self.pitch:.3g} rad; at most {math.degrees(max_tilt_rad):.1f}°)')
        if (self.roll, self.pitch) == (0.0, 0.0):
            return PlanarMount(self.x, self.y, self.yaw, False)
        return PlanarMount(self.x, self.y, math.atan2(float(r[1, 0]), float(r[0, 0])), float(r[2, 2]) < 0.0)


class MountError(ValueError):
    """A mount that cannot be used the way it is asked for (e.g. a 2-D fan tilted out of level)."""


@dataclass(frozen=True)
class PlanarMount:
    """A horizontal scanner in its parent frame: offsets x, y [m], yaw [rad] of its x axis, and
    whether it is upside down (beam angle a then points at yaw − a instead of yaw + a).
    """

    x: float
    y: float
    yaw: float
    mirrored: bool = False

    def sensor_pose(self, x_m: float, y_m: float, yaw_rad: float) -> tuple[float, float, float]:
        """The sensor's pose (x, y [m], yaw [rad]) in ``map`` from the vehicle's: vehicle ∘ mount.

        The identity mount returns the vehicle's pose unchanged (bit for bit).
        """
        if (self.x, self.y, self.yaw) == (0.0, 0.0, 0.0):
            return x_m, y_m, yaw_rad
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        return x_m + c * self.x - s * self.y, y_m + s * self.x + c * self.y, yaw_rad + self.yaw

    def beam_angles(self, angles_rad: np.ndarray) -> np.ndarray:
        """Beam angles [rad] in the sensor frame → angles about the sensor's x axis as seen from above."""
        return -angles_rad if self.mirrored else angles_rad


class MountTable:
    """The mounts a node knows: parent → child transforms (from ``/tf_static``) and fallbacks.

    :meth:`lookup` gives a frame's mount in ``base_frame``, following parent links (``base_link →
    mast → radar_link``); a frame no chain reaches is taken from the fallbacks (parameters); the
    base frame itself is the identity.
    """

    def __init__(self, base_frame: str = 'base_link', fallbacks: Sequence[Mount] = ()) -> None:
        self.base_frame = base_frame
        self._by_child: dict[str, Mount] = {}
        self.fallbacks = {m.child_frame: m for m in fallbacks}
        for m in fallbacks:
            if m.parent_frame != base_frame:
                raise ValueError(f'fallback mount {m.parent_frame} → {m.child_frame}: parent must be {base_frame}')

    def add(self, mount: Mount) -> bool:
        """Store (or replace) the transform into ``mount.child_frame``; True when it is new or changed."""
        old = self._by_child.get(mount.child_frame)
        self._by_child[mount.child_frame] = mount
        return old != mount

    def from_tf(self, frame: str) -> Mount | None:
        """``frame``'s mount in the base frame through the stored transforms, or None."""
        chain: list[Mount] = []
        f = frame
        while f != self.base_frame:
            m = self._by_child.get(f)
            if m is None or len(chain) > len(self._by_child):      # no parent, or a cycle
                return None
            chain.append(m)
            f = m.parent_frame
        if not chain:
            return Mount(self.base_frame, self.base_frame)
        out = chain[-1]                                  # one link: the transform itself, exactly
        for m in reversed(chain[:-1]):
            out = out.then(m)
        return out

    def lookup(self, frame: str) -> Mount | None:
        """``frame``'s mount in the base frame: the identity for the base frame, else from the stored
        transforms, else the fallback, else None (a frame this table does not know).
        """
        return self.from_tf(frame) or self.fallbacks.get(frame)


# ------------------------------------------------------------------------------------------------
# Recent vehicle poses by stamp: the pose at a sensor message's stamp.  One history for 2-D and
# 3-D: each sample is a full Pose; `at` interpolates position linearly, yaw the shorter way round
# and the orientation by normalised linear quaternion interpolation.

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
        return rotation_matrix_from_quaternion(*self.quaternion)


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
