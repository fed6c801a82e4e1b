"""A mission: places to visit in order (no rclpy).

A :class:`Mission` holds :class:`Waypoint` s and where the vehicle is in them: the index of the one
it is going to and how many it has reached.  Every waypoint but the last is passed through: it is
reached when the vehicle is within its tolerance, horizontally (in 3-D its depth is the target depth
on the way to it, not part of the test), and the mission moves on to the next one (a new goal, a new
plan).  The last is the goal: reached as the planner reaches a goal (within its tolerance and
nearly still).  A goal on ``/goal_pose`` or ``/navigate_to_pose`` is a mission of one waypoint.

The planner's start-up mission is the ``waypoints`` parameter (:func:`parse_waypoints`), e.g.
``"100 0; 100 100 6 2; 0 100"``: groups ``x y [depth [tolerance_m]]`` [m] separated by ``;``,
``nan`` for a default (depth: keep the vehicle's; tolerance: the planner's ``goal_tolerance_m``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


class MissionError(ValueError):
    """A mission that cannot be flown (names the waypoint and the field); ``index``: the waypoint's."""

    def __init__(self, message: str, index: int | None = None) -> None:
        super().__init__(message)
        self.index = index


@dataclass(frozen=True)
class Waypoint:
    """A place to visit: x, y [m] in ``map``; ``depth_m`` [m, positive down] (None: keep the depth
    the vehicle has when it heads for it); ``tolerance_m`` [m] (None: the planner's goal tolerance).
    """

    x: float
    y: float
    depth_m: float | None = None
    tolerance_m: float | None = None

    @property
    def z(self) -> float:
        """The goal's z [m] as ``/goal_pose`` has it: −depth, or exactly 0 (keep the depth)."""
        return -self.depth_m if self.depth_m is not None else 0.0

    def tolerance(self, default_m: float) -> float:
        """Its tolerance [m], or ``default_m``."""
        return self.tolerance_m if self.tolerance_m is not None else default_m


def check_waypoint(w: Waypoint, index: int) -> Waypoint:
    """``w`` if its numbers can be flown, else :class:`MissionError` naming ``index`` and the field."""
    for name in ('x', 'y'):
        v = getattr(w, name)
        if not math.isfinite(v):
            raise MissionError(f'waypoint {index}: {name} {v:g} is not finite', index)
    if w.depth_m is not None and not (math.isfinite(w.depth_m) and w.depth_m >= 0.0):
        raise MissionError(f'waypoint {index}: depth_m {w.depth_m:g} must be a finite depth >= 0 (positive down)',
                           index)
    if w.tolerance_m is not None and not (math.isfinite(w.tolerance_m) and w.tolerance_m > 0.0):
        raise MissionError(f'waypoint {index}: tolerance_m {w.tolerance_m:g} must be > 0', index)
    return w


def parse_waypoints(text: str) -> list[Waypoint]:
    """The ``waypoints`` parameter's text (see the module docstring) as waypoints; '' is none.

    Raises:
        MissionError: a group that is not 2 to 4 numbers, or numbers that cannot be flown.
    """
    out: list[Waypoint] = []
    for i, group in enumerate(g for g in text.split(';') if g.strip()):
        words = group.replace(',', ' ').split()
        if not 2 <= len(words) <= 4:
            raise MissionError(f'waypoint {i}: "{group.strip()}" is not "x y [depth [tolerance_m]]"')
        try:
            nums = [float(w) for w in words]
        except ValueError:
            raise MissionError(f'waypoint {i}: "{group.strip()}" has a word that is not a number') from None
        nums += [math.nan] * (4 - len(nums))
        out.append(check_waypoint(Waypoint(nums[0], nums[1], None if math.isnan(nums[2]) else nums[2],
                                           None if math.isnan(nums[3]) else nums[3]), i))
    return out


def format_waypoints(waypoints: Sequence[Waypoint]) -> str:
    """Waypoints as the ``waypoints`` parameter's text (:func:`parse_waypoints` reads it back)."""
    def num(v: float | None) -> str:
        return 'nan' if v is None else repr(float(v))
    return '; '.join(f'{num(w.x)} {num(w.y)} {num(w.depth_m)} {num(w.tolerance_m)}' for w in waypoints)


class Mission:
    """Waypoints in order and the progress through them (see the module docstring).

    State: :attr:`index` (the waypoint headed for; ``total`` once all are reached), :attr:`reached`
    (how many were reached, in order).
    """

    def __init__(self, waypoints: Sequence[Waypoint], start_index: int = 0) -> None:
        self.waypoints = tuple(check_waypoint(w, i) for i, w in enumerate(waypoints))
        if not self.waypoints:
            raise MissionError('a mission needs at least one waypoint')
        if not 0 <= start_index < len(self.waypoints):
            raise MissionError(f'start index {start_index} outside 0..{len(self.waypoints) - 1}')
        self.index = start_index
        self.reached = start_index

    @property
    def total(self) -> int:
        """How many waypoints."""
        return len(self.waypoints)

    @property
    def current(self) -> Waypoint | None:
        """The waypoint headed for (None: all reached)."""
        return self.waypoints[self.index] if self.index < self.total else None

    @property
    def on_last(self) -> bool:
        """Headed for the last waypoint (the goal)."""
        return self.index == self.total - 1

    @property
    def done(self) -> bool:
        """Every waypoint reached."""
        return self.reached == self.total

    def passed(self, x: float, y: float, default_tolerance_m: float) -> Waypoint | None:
        """The vehicle at (x, y) [m]: if it is within the tolerance of the waypoint headed for and
        that is not the last, that one is reached and the next is returned (the new goal); else None.
        """
        w = self.current
        if w is None or self.on_last:
            return None
        if math.hypot(x - w.x, y - w.y) > w.tolerance(default_tolerance_m):
            return None
        self.index += 1
        self.reached += 1
        return self.waypoints[self.index]

    def finish(self) -> None:
        """The last waypoint was reached (the planner reached its goal)."""
        if self.on_last:
            self.index = self.total
            self.reached = self.total

    def same_as(self, waypoints: Sequence[Waypoint]) -> bool:
        """Whether the mission has exactly these waypoints."""
        return self.waypoints == tuple(waypoints)
