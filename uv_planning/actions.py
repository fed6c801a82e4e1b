"""The goals of the planner's Nav2 actions without ROS: which one is served, its feedback, how it ends.

The planner node serves ``/navigate_to_pose`` (``nav2_msgs/action/NavigateToPose``: a mission of one
waypoint) and ``/follow_waypoints`` (``nav2_msgs/action/FollowWaypoints``: the poses in order, from
``goal_index``).  :class:`MissionActions` keeps the goal being served and decides, from the
:class:`~uv_planning.planner.Planner`'s state, when and how it ends; the node only turns the
action's messages into these calls and the :class:`GoalEnd` s back into results.

As in Nav2: one goal at a time, a new goal (of either action, or a ``/goal_pose``) preempts the one
being served, which ends *aborted* (error code 0, "preempted"); a cancel stops the vehicle, which
holds its depth (:meth:`Navigator.stop`), and the goal ends *canceled*.  A goal that fails ends
*aborted* with Nav2 Jazzy's error codes: NavigateToPose passes up the planner's codes as Nav2's
navigator does (:data:`PLANNER_CODES`, ``nav2_msgs/action/ComputePathToPose``'s: a goal off the map
or not finite 204 GOAL_OUTSIDE_MAP, no path 208 NO_VALID_PATH, A* out of time 207 TIMEOUT, ...);
FollowWaypoints ends with 603 STOP_ON_MISSED_WAYPOINT and the waypoint missed (its index, pose, the
planner's code and reason) in ``missed_waypoints``, as Nav2's waypoint follower does with
``stop_on_failure`` (its default), or 602 NO_VALID_WAYPOINTS for an empty list.  A planning failure
ends the goal once it has lasted ``action_abort_after_s`` (the planner replans on every map, so a
path may be found again meanwhile).  Feedback (:class:`Feedback`) is sent at ``action_feedback_rate_hz``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from uv_common.config import setting
from uv_common.status import NavState
from uv_planning.mission import Mission, MissionError, Waypoint
from uv_planning.navigator import NavOutput

if TYPE_CHECKING:                       # planner_setup (which the planner imports) takes ActionConfig from here
    from uv_planning.planner import Planner

# nav2_msgs/action/ComputePathToPose result codes of Nav2 Jazzy, which Nav2's navigator passes up
# as NavigateToPose's error_code, by the planner's failure type (the navigator's ``failure``).
UNKNOWN_PLANNER_CODE = 200
PLANNER_CODES = {
    'GoalRefused': 204,        # GOAL_OUTSIDE_MAP (also: not finite, beyond the depth limits)
    'StartOccupied': 205,      # START_OCCUPIED
    'GoalOccupied': 206,       # GOAL_OCCUPIED
    'Timeout': 207,            # TIMEOUT
    'NoPath': 208,             # NO_VALID_PATH
}
GOAL_OUTSIDE_MAP = PLANNER_CODES['GoalRefused']
TF_ERROR = 202                 # ComputePathToPose TF_ERROR: a goal pose not in frame map
# nav2_msgs/action/FollowWaypoints result codes (Jazzy)
NO_VALID_WAYPOINTS = 602
STOP_ON_MISSED_WAYPOINT = 603
# nav2_msgs/msg/WaypointStatus.waypoint_status
WAYPOINT_MISSED = 2


class ActionKind(enum.StrEnum):
    """The two actions (the ``action`` key of the planner's diagnostics)."""

    NAVIGATE_TO_POSE = 'navigate_to_pose'
    FOLLOW_WAYPOINTS = 'follow_waypoints'


class Outcome(enum.StrEnum):
    """How a goal ends (the action's terminal state)."""

    SUCCEEDED = 'succeeded'
    ABORTED = 'aborted'
    CANCELED = 'canceled'


@dataclass(frozen=True)
class ActionConfig:
    """The actions' parameters."""

    action_feedback_rate_hz: float = setting(5.0, 'feedback of the action goal being served this often [Hz]',
                                             0.1, 100.0)
    action_abort_after_s: float = setting(5.0, 'an action goal whose plan fails this long ends aborted [s]',
                                          0.0, 3600.0)


@dataclass(frozen=True)
class Missed:
    """A waypoint a FollowWaypoints goal missed: its index in the goal's poses, the place (x, y, z) [m],
    Nav2's error code and the reason.
    """

    index: int
    x: float
    y: float
    z: float
    error_code: int
    error_msg: str


@dataclass(frozen=True)
class GoalEnd:
    """How a goal ended: outcome, Nav2's error code (0: none), the reason, the waypoints missed."""

    outcome: Outcome
    error_code: int = 0
    error_msg: str = ''
    missed: tuple[Missed, ...] = ()


@dataclass(frozen=True)
class Feedback:
    """The feedback of the goal served: the vehicle (x, y, z [m], yaw [rad]), the time since the goal
    was accepted [s], the horizontal distance left to the current waypoint along the path [m] (NaN:
    not known), the index of the current waypoint in the goal's poses, the recoveries since the goal,
    the vehicle's speed [m/s].
    """

    x: float
    y: float
    z: float
    yaw: float
    navigation_time_s: float
    distance_remaining_m: float
    current_waypoint: int
    recoveries: int

    speed_mps: float = 0.0

    @property
    def estimated_time_remaining_s(self) -> float:
        """The distance left at the speed now [s] (0 when nearly still or not known), as Nav2 gives it."""
        if not math.isfinite(self.distance_remaining_m) or abs(self.speed_mps) < 0.01:
            return 0.0
        return self.distance_remaining_m / abs(self.speed_mps)


@dataclass
class Served:
    """The goal being served."""

    key: Hashable
    kind: ActionKind
    mission: Mission
    first_index: int            # index of the mission's first waypoint in the goal's poses
    started_s: float
    recoveries_at_start: int
    failed_since: float | None = None


Ended = list[tuple[Hashable, GoalEnd]]


class MissionActions:
    """The action goal the planner serves (see the module docstring)."""

    def __init__(self, planner: Planner, cfg: ActionConfig | None = None) -> None:
        self.planner = planner
        self.cfg = cfg or ActionConfig()
        self.served: Served | None = None

    @property
    def kind(self) -> str:
        """The action of the goal served, or 'none'."""
        return str(self.served.kind) if self.served is not None else 'none'

    def start(self, key: Hashable, kind: ActionKind, waypoints: Sequence[Waypoint], now_s: float,
              goal_index: int = 0, problem: str | None = None) -> tuple[NavOutput, Ended]:
        """A new goal ``key`` (accepted): the goal served before ends aborted (preempted); the new
        one starts, or ends at once aborted when it cannot be flown (``problem``: the node's reason,
        e.g. a frame; an empty list; a waypoint the navigator refuses).
        """
        ended: Ended = []
        if self.served is not None:
            ended.append((self.served.key, GoalEnd(Outcome.ABORTED, 0, 'preempted by a new goal')))
            self.served = None
        out = NavOutput()
        if problem is not None:
            ended.append((key, self._failed(kind, TF_ERROR, problem, waypoints, goal_index)))
            return out, ended
        if not waypoints:
            ended.append((key, GoalEnd(Outcome.ABORTED, NO_VALID_WAYPOINTS if kind is ActionKind.FOLLOW_WAYPOINTS
                                       else GOAL_OUTSIDE_MAP, 'no waypoints')))
            return out, ended
        if not 0 <= goal_index < len(waypoints):
            ended.append((key, GoalEnd(Outcome.ABORTED, NO_VALID_WAYPOINTS,
                                       f'goal_index {goal_index} outside 0..{len(waypoints) - 1}')))
            return out, ended
        try:
            out = self.planner.start_mission(list(waypoints[goal_index:]))
        except MissionError as exc:
            reason = str(exc).split(': ', 1)[-1] if exc.index is not None else str(exc)
            ended.append((key, self._failed(kind, GOAL_OUTSIDE_MAP, reason, waypoints, goal_index, exc.index or 0)))
            return out, ended
        if self.planner.mission_failure is not None:
            ended.append((key, self._failed(kind, GOAL_OUTSIDE_MAP, f'goal refused: {self.planner.mission_failure}',
                                            waypoints, goal_index)))
            return out, ended
        assert self.planner.mission is not None
        self.served = Served(key, kind, self.planner.mission, goal_index, now_s, self.planner.nav.recoveries)
        return out, ended

    def cancel(self, key: Hashable) -> tuple[NavOutput, Ended]:
        """Cancel goal ``key``: if it is the one served, the vehicle stops and holds its depth."""
        if self.served is None or self.served.key != key:
            return NavOutput(), []
        self.served = None
        return self.planner.cancel(), [(key, GoalEnd(Outcome.CANCELED, 0, 'canceled'))]

    def drop(self, key: Hashable) -> None:
        """Forget goal ``key`` without touching the vehicle (its client went away, the node stops)."""
        if self.served is not None and self.served.key == key:
            self.served = None

    def tick(self, now_s: float) -> Ended:
        """Whether the goal served has ended: the mission done (succeeded), replaced by another (a
        ``/goal_pose``: aborted, preempted), a waypoint refused or a plan failing for
        ``action_abort_after_s`` (aborted with Nav2's codes).
        """
        s = self.served
        if s is None:
            return []
        p = self.planner
        end: GoalEnd | None = None
        if p.mission is not s.mission:
            end = GoalEnd(Outcome.ABORTED, 0, 'preempted by a new goal')
        elif s.mission.done:
            end = GoalEnd(Outcome.SUCCEEDED)
        elif p.mission_failure is not None:
            end = self._failed(s.kind, GOAL_OUTSIDE_MAP, f'goal refused: {p.mission_failure}',
                               s.mission.waypoints, 0, s.mission.index, s.first_index)
        elif p.nav.state is NavState.FAILED:
            s.failed_since = now_s if s.failed_since is None else s.failed_since
            if now_s - s.failed_since >= self.cfg.action_abort_after_s:
                kind = p.nav.failure or ''
                end = self._failed(s.kind, PLANNER_CODES.get(kind, UNKNOWN_PLANNER_CODE), f'no path: {kind}',
                                   s.mission.waypoints, 0, s.mission.index, s.first_index)
        else:
            s.failed_since = None
        if end is None:
            return []
        self.served = None
        return [(s.key, end)]

    def feedback(self, now_s: float) -> Feedback | None:
        """The feedback of the goal served (None: none served, or no pose yet)."""
        s, pose = self.served, self.planner.pose
        if s is None or pose is None:
            return None
        return Feedback(pose.x, pose.y, -pose.depth_m, pose.yaw, max(now_s - s.started_s, 0.0),
                        self.planner.nav.distance_remaining_m(pose.x, pose.y),
                        s.first_index + min(s.mission.index, s.mission.total - 1),
                        self.planner.nav.recoveries - s.recoveries_at_start, pose.v_mps)

    @staticmethod
    def _failed(kind: ActionKind, code: int, reason: str, waypoints: Sequence[Waypoint], goal_index: int,
                at: int = 0, offset: int | None = None) -> GoalEnd:
        """The end of a goal whose waypoint ``at`` (of ``waypoints[goal_index:]``) failed with ``code``."""
        if kind is ActionKind.NAVIGATE_TO_POSE:
            return GoalEnd(Outcome.ABORTED, code, reason)
        first = goal_index if offset is None else offset
        rest = list(waypoints[goal_index:])
        missed: tuple[Missed, ...] = ()
        if at < len(rest):
            w = rest[at]
            missed = (Missed(first + at, w.x, w.y, w.z, code, reason),)
        return GoalEnd(Outcome.ABORTED, STOP_ON_MISSED_WAYPOINT, f'waypoint {first + at}: {reason}', missed)


def waypoint_from_pose(x: float, y: float, z: float) -> Waypoint:
    """A goal pose's position [m] as a waypoint (z exactly 0: keep the depth; else depth −z)."""
    return Waypoint(float(x), float(y), None if z == 0.0 else -float(z))

