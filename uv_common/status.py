"""The nodes' statuses as types: one class per node owns the key/values of its ``/diagnostics``.

The node that publishes a status builds one of these classes and turns it into key/value pairs
(:meth:`Status.to_key_values`); every reader (the scenario monitor, the replay, ``plot_run``, the
tests) turns the pairs of a received ``DiagnosticStatus`` back into the same class
(:meth:`Status.from_diagnostic`), so a key is spelt, typed and defaulted in one place.  No rclpy
here: a ``DiagnosticStatus`` from rclpy or from a bag read by ``rosbags`` is read the same way
(anything with ``level``, ``message``, ``name`` and ``values`` of ``key``/``value``).
"""

from __future__ import annotations

import ast
import dataclasses
import enum
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

S = TypeVar('S', bound='Status')


class Level(enum.IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


class StatusError(ValueError):
    """A key/value pair that does not parse to its field's type (names the key and the value)."""


def format_value(v: Any) -> str:
    """A field value as published: floats to 6 significant digits, enums by value."""
    if isinstance(v, enum.Enum):
        return str(v.value)
    if isinstance(v, float):
        return f'{v:.6g}'
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(format_value(x) for x in v) + ']'
    return str(v)


def _parse(kind: Any, text: str) -> Any:
    origin = typing.get_origin(kind)
    if origin in (list, tuple):
        (item,) = typing.get_args(kind)[:1]
        seq = ast.literal_eval(text)
        if not isinstance(seq, (list, tuple)):
            raise ValueError(f'not a list: {text!r}')
        return [item(x) for x in seq]
    if kind is bool:
        if text not in ('True', 'False'):
            raise ValueError(f'not True/False: {text!r}')
        return text == 'True'
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        return kind(text)
    return kind(text)


@dataclass(frozen=True)
class Status:
    """Base of the nodes' statuses: ``level`` and ``message`` of the DiagnosticStatus, and the
    subclass's fields as its key/values (in field order).
    """

    NODE: ClassVar[str] = ''           # the node's default name (DiagnosticStatus.name)

    level: Level = Level.OK
    message: str = ''

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The key/value keys this status publishes, in order."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.name not in ('level', 'message'))

    def to_key_values(self) -> list[tuple[str, str]]:
        """(key, value) pairs of every field but ``level`` and ``message``."""
        return [(k, format_value(getattr(self, k))) for k in self.keys()]

    @classmethod
    def from_key_values(cls: type[S], values: Mapping[str, str] | Iterable[tuple[str, str]],
                        level: int = Level.OK, message: str = '') -> S:
        """The status from key/value pairs; keys it does not know are ignored, missing ones
        keep their defaults.  A value of the wrong type raises :class:`StatusError`.
        """
        pairs = dict(values.items() if isinstance(values, Mapping) else values)
        hints = typing.get_type_hints(cls)
        kwargs: dict[str, Any] = {}
        for k in cls.keys():
            if k in pairs:
                try:
                    kwargs[k] = _parse(hints[k], pairs[k])
                except (ValueError, TypeError, SyntaxError) as e:
                    raise StatusError(f'{cls.__name__}: key {k!r} has value {pairs[k]!r}: {e}') from None
        return cls(level=Level(int(level)), message=str(message), **kwargs)

    @classmethod
    def from_diagnostic(cls: type[S], st: Any) -> S:
        """The status from a ``diagnostic_msgs/DiagnosticStatus`` (rclpy's or a bag's)."""
        level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else st.level
        return cls.from_key_values([(kv.key, kv.value) for kv in st.values], int(level), st.message)

    @classmethod
    def is_from(cls, st: Any, node_name: str | None = None) -> bool:
        """Whether a DiagnosticStatus is this node's (by name; ``node_name`` when renamed)."""
        return st.name == (node_name or cls.NODE)


# --------------------------------------------------------------------------------------------
# The planner


class NavState(enum.StrEnum):
    """The planner's state, as published in its diagnostics (key ``state``)."""

    WAITING = 'waiting'
    FOLLOWING = 'following'
    RECOVERING = 'recovering'
    REACHED = 'reached'
    FAILED = 'failed'


@dataclass(frozen=True)
class PlannerStatus(Status):
    """The planner's ``/diagnostics``."""

    NODE: ClassVar[str] = 'planner'

    state: NavState = NavState.WAITING
    goal_tolerance_m: float = 0.0
    result: str = 'ok'                  # 'ok', 'reached' or the failure's kind
    replans: int = 0
    planning_ms_median: float = 0.0
    planning_ms_max: float = 0.0
    plans: int = 0
    stale_input: str = 'none'
    dropped_costmaps: int = 0
    dropped_goals: int = 0              # /goal_pose not in map (the node's check)
    callback_errors: int = 0
    refused_goals: int = 0              # goals the system cannot honour (not finite, off the map, depth)
    goal_refused: str = 'none'          # why the last goal was refused ('none' since a goal was taken)
    dropped_altitudes: int = 0          # /altitude readings that break REP-117 or come from another frame
    odom_queue_full: int = 0            # looks at /odom that found its queue full (older messages lost)
    tracks: int = 0                     # fresh tracks of moving obstacles the planner predicts
    stale_tracks: int = 0               # /obstacles messages ignored as older than track_timeout_s
    dropped_obstacles: int = 0          # /obstacles messages malformed (the node's check)
    avoiding: int = -1                  # track id of the safe action (no rollout keeps the passing distance), -1
    predicted_clearance_m: float = -1.0  # the safe action's least predicted clearance to it [m], -1 none
    waypoint_index: int = -1            # the mission's waypoint headed for (0-based; = total once all reached), -1 none
    waypoints_total: int = 0            # the mission's waypoints (a goal alone: 1)
    waypoints_reached: int = 0          # reached so far, in order
    action: str = 'none'                # the action goal being served: navigate_to_pose, follow_waypoints, none


# --------------------------------------------------------------------------------------------
# The mapper


@dataclass(frozen=True)
class MapperStatus(Status):
    """The mapper's ``/diagnostics``: the scan keys in 2-D, the ``cloud`` and voxel keys in 3-D
    (the others 0).  The readings integrated are on ``/mapper/integrated``, stamp by stamp.

    ``dropped_scans`` / ``dropped_clouds`` count every reading dropped; ``dropped_overload`` is the
    part lost to load (the middleware's queue overflowed before the mapper took them, counted from
    the publisher's sequence numbers), so that integrated + dropped (+ the few still waiting for
    odometry) is what was sent.  ``dropped_odom``: odometry messages lost to load or unusable;
    ``dropped_points``: non-finite points left out of clouds that were kept; ``pending``: readings
    waiting for odometry; ``tracks``: confirmed moving tracks now (``/obstacles``).
    """

    NODE: ClassVar[str] = 'mapper'

    scans: int = 0
    dropped_scans: int = 0
    callback_errors: int = 0
    update_ms_median: float = 0.0
    update_ms_max: float = 0.0
    occupied_cells: int = 0
    clouds: int = 0
    dropped_clouds: int = 0
    occupied_voxels: int = 0
    cloud_ms_median: float = 0.0
    cloud_ms_max: float = 0.0
    dropped_overload: int = 0
    dropped_odom: int = 0
    dropped_points: int = 0
    pending: int = 0
    tracks: int = 0


# --------------------------------------------------------------------------------------------
# The simulator


@dataclass(frozen=True)
class SimulatorStatus(Status):
    """The vehicle simulator's ``/diagnostics``."""

    NODE: ClassVar[str] = 'vehicle_sim'

    collision: bool = False
    saturated: bool = False
    callback_errors: int = 0
    sim_time_s: float = 0.0
    rpm: list[float] = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# The regulator


class RegulatorState(enum.StrEnum):
    """The regulator's supervision state (also its diagnostic ``message``)."""

    WAITING = 'waiting'
    FOLLOWING = 'following'
    HOLDING = 'holding'
    STALE_ODOMETRY = 'stale odometry'
    STALE_PLAN = 'stale plan'
    WATCHDOG = 'stale odometry (watchdog)'

    @property
    def stale(self) -> bool:
        """Thrusters held off for a missing input."""
        return self in (RegulatorState.STALE_ODOMETRY, RegulatorState.STALE_PLAN, RegulatorState.WATCHDOG)


@dataclass(frozen=True)
class RegulatorStatus(Status):
    """The regulator's ``/diagnostics``."""

    NODE: ClassVar[str] = 'regulator'

    state: RegulatorState = RegulatorState.WAITING
    saturated: bool = False
    callback_errors: int = 0
    rpm: list[float] = field(default_factory=list)
    depth_target_m: float = 0.0
    settled: bool = False             # holding, at rest: horizontal thrusters off
