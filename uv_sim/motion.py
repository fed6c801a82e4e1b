"""Obstacle motion: a scene obstacle's pose as an exact function of time (no rclpy).

An obstacle that carries ``motion`` (``interfaces.md``, "Moving obstacles") moves rigidly: its
reference point (``center``, ``vertex`` or first point) translates, and with ``face_travel`` the
shape turns about that point by as much as its direction of travel has turned since its first leg.
:meth:`Motion.offsets` gives, for any array of times, the displacement of the reference point
(x, y [m], depth [m], positive down) and the turn [rad]; every user (sensors, markers, collision,
clearance, plots) applies that one function.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np


class Repeat(enum.Enum):
    """What a path obstacle does at the path's end."""

    STOP = 'stop'           # stays at the last point
    LOOP = 'loop'           # back to its first position, and round again
    REVERSE = 'reverse'     # back and forth along the path


_FIELDS = {'velocity', 'path', 'speed', 'repeat', 'start_s', 'face_travel'}


@dataclass(frozen=True)
class Motion:
    """A validated motion.

    ``origin`` (3,): the reference point at t = 0 (x, y [m], depth [m]); ``velocity`` (3,) [m/s]
    (vx, vy, v_depth, v_depth > 0 sinks) or None; ``points`` (K, 3): the path from ``origin``
    (first row) through every path point (depth kept where a point gives none), or None;
    ``speed_mps`` along the path; ``start_s`` [s] of sim time before which it stands still.
    """

    origin: np.ndarray
    velocity: np.ndarray | None = None
    points: np.ndarray | None = None
    speed_mps: float = 0.0
    repeat: Repeat = Repeat.STOP
    start_s: float = 0.0
    face_travel: bool = False

    @property
    def max_speed_mps(self) -> float:
        """The reference point's speed [m/s] while moving."""
        return float(np.linalg.norm(self.velocity)) if self.velocity is not None else self.speed_mps

    def _track(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The vertices walked (closed for ``loop``), their cumulative 3-D lengths [m], leg headings [rad]."""
        pts = self.points
        if self.repeat is Repeat.LOOP and not np.array_equal(pts[-1], pts[0]):
            pts = np.vstack([pts, pts[:1]])
        legs = np.diff(pts, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(legs, axis=1))])
        heading = np.arctan2(legs[:, 1], legs[:, 0])
        flat = np.hypot(legs[:, 0], legs[:, 1]) <= 1e-12          # a purely vertical leg keeps the heading
        valid = np.flatnonzero(~flat)
        if len(valid) == 0:
            heading[:] = 0.0
        else:
            last = heading[valid[0]]
            for i in range(len(heading)):
                if flat[i]:
                    heading[i] = last
                last = heading[i]
        return pts, cum, heading

    def offsets(self, t_s: np.ndarray | float) -> np.ndarray:
        """(N, 4): the reference point's displacement from ``origin`` (dx, dy [m], d_depth [m]) and the
        shape's turn [rad] at each time ``t_s`` [s] (0 before ``start_s``).
        """
        t = np.atleast_1d(np.asarray(t_s, float))
        moving_s = np.maximum(t - self.start_s, 0.0)
        out = np.zeros((len(t), 4))
        if self.velocity is not None:
            out[:, :3] = moving_s[:, None] * self.velocity[None, :]
            return out
        pts, cum, heading = self._track()
        total = cum[-1]
        walked = moving_s * self.speed_mps
        backwards = np.zeros(len(t), bool)
        if self.repeat is Repeat.STOP:
            s = np.minimum(walked, total)
        elif self.repeat is Repeat.LOOP:
            s = np.mod(walked, total)
        else:
            u = np.mod(walked, 2.0 * total)
            backwards = u > total
            s = np.where(backwards, 2.0 * total - u, u)
        for k in range(3):
            out[:, k] = np.interp(s, cum, pts[:, k]) - self.origin[k]
        if self.face_travel:
            # the leg being walked: forwards, the one s lies on (a vertex starts the next leg);
            # backwards, the one before s (a vertex starts the previous leg)
            fwd = np.clip(np.searchsorted(cum, s, side='right') - 1, 0, len(heading) - 1)
            bwd = np.clip(np.searchsorted(cum, s, side='left') - 1, 0, len(heading) - 1)
            leg = np.where(backwards, bwd, fwd)
            out[:, 3] = heading[leg] - heading[0] + np.where(backwards, math.pi, 0.0)
        return out


def parse_motion(raw: Any, where: str, origin: list[float],
                 fail: Callable[[str, str], Exception], number: Callable[[Any, str], float]) -> Motion:
    """Validate an obstacle's ``motion`` mapping (``where`` names it in messages).

    ``origin`` is the obstacle's reference point [x, y, depth]; ``fail(where, msg)`` builds the
    scene's error, ``number(value, where)`` reads a finite number.  Vectors of 3 values are checked
    against the scene's dimension by the caller (:func:`uses_depth`).
    """
    if not isinstance(raw, dict):
        raise fail(where, 'must be a mapping with "velocity" or "path"')
    extra = set(raw) - _FIELDS
    if extra:
        raise fail(where, f'unknown field(s) {sorted(map(str, extra))}; expected some of {sorted(_FIELDS)}')
    has_v, has_p = 'velocity' in raw, 'path' in raw
    if has_v and has_p:
        raise fail(where, 'give "velocity" or "path", not both')
    if not (has_v or has_p):
        raise fail(where, 'needs "velocity" (m/s) or "path" (points, with "speed")')
    start_s = number(raw.get('start_s', 0.0), f'{where}.start_s')
    if start_s < 0.0:
        raise fail(f'{where}.start_s', f'must be >= 0 s, got {start_s:g}')
    face = raw.get('face_travel', False)
    if not isinstance(face, bool):
        raise fail(f'{where}.face_travel', f'must be true or false, got {face!r}')
    o = np.array(origin, float)
    if has_v:
        for k in ('speed', 'repeat'):
            if k in raw:
                raise fail(f'{where}.{k}', 'belongs to a "path" motion, not a "velocity" one')
        v = _vector(raw['velocity'], f'{where}.velocity', fail, number, '[vx, vy] or [vx, vy, v_depth]')
        return Motion(origin=o, velocity=np.array([*v, 0.0][:3], float), start_s=start_s, face_travel=face)
    path = raw['path']
    if not isinstance(path, (list, tuple)) or len(path) == 0:
        raise fail(f'{where}.path', 'must be a non-empty list of points [x, y] or [x, y, depth]')
    pts = [o]
    for i, p in enumerate(path):
        xyd = _vector(p, f'{where}.path[{i}]', fail, number, '[x, y] or [x, y, depth]')
        q = np.array([xyd[0], xyd[1], xyd[2] if len(xyd) == 3 else pts[-1][2]], float)
        if np.array_equal(q, pts[-1]):
            raise fail(f'{where}.path[{i}]', 'repeats the previous position (the first is where the obstacle '
                       'is at t = 0)')
        pts.append(q)
    if 'speed' not in raw:
        raise fail(where, 'missing field "speed" (m/s) for a path')
    speed = number(raw['speed'], f'{where}.speed')
    if speed <= 0.0:
        raise fail(f'{where}.speed', f'must be > 0 m/s, got {speed:g}')
    rep = raw.get('repeat', 'stop')
    try:
        repeat = Repeat(rep)
    except ValueError:
        raise fail(f'{where}.repeat', f'unknown repeat {rep!r}; expected one of '
                   f'{[r.value for r in Repeat]}') from None
    return Motion(origin=o, points=np.array(pts), speed_mps=speed, repeat=repeat, start_s=start_s,
                  face_travel=face)


def uses_depth(raw: dict) -> bool:
    """True when a validated motion's source gives a depth component (3 values somewhere)."""
    if 'velocity' in raw:
        return len(raw['velocity']) == 3
    return any(len(p) == 3 for p in raw['path'])


def _vector(value: Any, where: str, fail: Callable[[str, str], Exception],
            number: Callable[[Any, str], float], shape: str) -> list[float]:
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
        raise fail(where, f'must be {shape}, got {value!r}')
    return [number(v, f'{where}[{i}]') for i, v in enumerate(value)]


def rotate_about(xy: np.ndarray, pivot: np.ndarray, turn_rad: float, shift: np.ndarray) -> np.ndarray:
    """Points (N, 2) [m] turned by ``turn_rad`` about ``pivot`` (2,), then moved by ``shift`` (2,)."""
    c, s = math.cos(turn_rad), math.sin(turn_rad)
    rel = np.asarray(xy, float) - pivot
    return np.column_stack([pivot[0] + c * rel[:, 0] - s * rel[:, 1] + shift[0],
                            pivot[1] + s * rel[:, 0] + c * rel[:, 1] + shift[1]])


def to_body(xy: np.ndarray, pivot: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Points (N, 2) [m] at times whose :meth:`Motion.offsets` are ``offsets`` (N, 4), carried back to
    where they lie relative to the obstacle as written (the inverse of its motion): distances to the
    obstacle at those times are distances to the written obstacle from these points.
    """
    c, s = np.cos(offsets[:, 3]), np.sin(offsets[:, 3])
    rel = np.asarray(xy, float) - pivot - offsets[:, :2]
    return np.column_stack([pivot[0] + c * rel[:, 0] + s * rel[:, 1], pivot[1] - s * rel[:, 0] + c * rel[:, 1]])
