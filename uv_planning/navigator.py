"""The planner's behaviour without ROS: goal, map, replanning, the dynamic window, recovery and stale
inputs (no rclpy), written once for 2-D and 3-D.

A :class:`Navigator` is built from two parts, chosen once where the planner is assembled
(``planner_node.build_navigator``):

* a :class:`GlobalPlanner` — takes a map, plans from the vehicle to the goal, says whether the path
  it holds is blocked and what is left of it costs (the 2-D grid A* of ``grid_parts``, the 3-D
  voxel A* of ``voxel_parts``);
* a :class:`Clearance` — what the dynamic window's clearance check and critic sample (the 2-D
  distance field, or the 3-D one at the depths the rollouts are expected to have), the top speed it
  allows, and the vertical of the local plan.

The planner node feeds the navigator and publishes what it returns:

* :meth:`Navigator.set_goal` — a goal [m] in ``map`` (``/goal_pose``, or the start-up parameters);
* :meth:`Navigator.take_map` then :meth:`Navigator.replan` — a map, at the vehicle's place at its
  stamp, with the replanning clock read from the maps' stamps (see ``replanning``);
* :meth:`Navigator.step` — each control period: goal reached?, stale inputs, the static-map
  fallback, recovery, one DWA step.

Each returns a :class:`NavOutput`: a new ``/plan`` (if it changed), the ``/local_plan`` points (if
one is due; empty = stop), log events as values, and whether ``/diagnostics`` is due now.  Places
are ``(x, y)`` or ``(x, y, depth)`` [m] (depth positive down; ``(x, y)`` is at depth 0); a
:class:`Pose` carries its depth.

State (:class:`uv_common.status.NavState`, the ``state`` of the planner's diagnostics), by
precedence: ``failed`` (the last plan failed: :attr:`Navigator.failure` holds the error's type
name), ``reached`` (within the goal tolerance and slower than the settle speed, until a new goal),
``recovering`` (no admissible rollout, or turning in place), ``waiting`` (no goal yet),
``following``.

Goals: a goal's z exactly 0 keeps the depth the vehicle had when it was sent (interfaces.md); the
same goal again (not yet reached) changes nothing.  A goal the system cannot honour is refused,
never clamped: x, y or z not finite, outside the map (:meth:`GlobalPlanner.goal_problem`: in
metres, "outside the map"; 3-D also shallower than ``min_depth_m``, below the voxel grid or the
confirmed seabed bound).  Refused when it comes: the previous goal (if any) stays, a warning is
logged, ``goal_refused`` and ``refused_goals`` of the diagnostics say why and how often.  A goal
taken before the map could judge it (2-D: no costmap yet; 3-D: a seabed bound confirmed later) is
refused at its first plan: the ``GoalRefused`` failure (stop, empty ``/plan``), until a new goal.

Stale inputs (checked in :meth:`Navigator.step`; the vehicle is told to stop while they last):

* odometry: no pose received for ``odom_timeout_s`` (or none since the first step);
* map: the map source was *publishing regularly* — two maps arrived less than
  ``costmap_timeout_s`` apart at least once — and none arrived for ``costmap_timeout_s``.  A map
  published once (or less often than the timeout: a static map server) never counts as regular:
  then the control step replans on the last map as before (the static-map fallback).  Once
  regular, the source stays so: a mapper that restarts is waited for with the vehicle stopped.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from uv_common.config import setting
from uv_common.status import Level, NavState, PlannerStatus
from uv_planning.astar import GOAL_TOLERANCE_M, GoalRefused, PlanningError
from uv_planning.dwa import (
    Admissibility,
    BrakingClearance,
    ClearanceField,
    Critics,
    DwaConfig,
    NoAdmissibleRollout,
    PathReference,
    dwa_step,
    make_critics,
)
from uv_planning.moving import (
    ColregsCritic,
    MovingConfig,
    MovingObstacles,
    PredictedClearance,
    PredictedClearanceCritic,
    SafestRollout,
    tracks_now,
)
from uv_planning.replanning import ReplanPolicy
from uv_planning.tracks import TrackSet

RECOVERY_TURN_RAD = 2.0 * math.pi / 3.0   # the recovery target's bearing left of the heading [rad]
WINDOW_MEMORY_S = 1.0                     # the window centres on the last command this long [s]
PLANNING_MS_KEPT = 1000                   # planning times kept for the statistics

Place = tuple[float, float, float]        # x [m], y [m] in map, depth [m] positive down


@dataclass(frozen=True)
class NavigatorConfig:
    """What the navigator needs besides its parts: the dynamic window, replanning triggers, goal
    tolerance [m] and settle speed [m/s], the A* margin [m], timeouts [s].
    """

    dwa: DwaConfig = field(default_factory=DwaConfig)
    moving: MovingConfig = field(default_factory=MovingConfig)
    replan_rate_hz: float = setting(1.0, 'periodic replanning at most this often [Hz]; 0 = off', 0.0, 100.0)
    replan_deviation_m: float = setting(1.0, 'replan when farther than this from the path [m]', 0.01, 100.0)
    switch_margin: float = setting(0.1, 'a periodic plan must be this fraction cheaper to replace the path',
                                   0.0, 1.0)
    goal_tolerance_m: float = setting(GOAL_TOLERANCE_M, 'goal reached within this distance [m] ...', 0.01, 100.0)
    goal_settle_speed_mps: float = setting(0.1, '... and below this speed [m/s]', 0.0, 10.0)
    planning_margin_m: float = setting(0.3, 'A* also keeps this far beyond the passing distance from '
                                       'sensed obstacles [m]', 0.0, 10.0)
    costmap_timeout_s: float = setting(2.0, 'without a /costmap this long: stop if the mapper was '
                                       'publishing, else (a static map) replan on the control timer [s]',
                                       0.1, 3600.0)
    odom_timeout_s: float = setting(1.0, 'without /odom this long: stop [s]', 0.01, 3600.0)
    stuck_timeout_s: float = setting(3.0, 'no admissible rollout this long starts a recovery [s]', 0.1, 600.0)
    recovery_duration_s: float = setting(6.0, 'turn in place this long, then replan [s]', 0.1, 600.0)


@dataclass(frozen=True)
class Pose:
    """The vehicle as odometry gives it: position [m] and yaw [rad] in ``map``, surge [m/s] and yaw
    rate [rad/s], the time it was received [s] (the clock of ``now_s``), and its depth [m, positive
    down].
    """

    x: float
    y: float
    yaw: float
    v_mps: float
    w_radps: float
    received_s: float
    depth_m: float = 0.0


@dataclass(frozen=True)
class LogEvent:
    """A line for the node's log: ``level`` is ``debug``, ``info``, ``warning`` or ``error``;
    ``throttled``: a warning about an input that may come in a flood (the node logs it at most every 5 s).
    """

    level: str
    text: str
    throttled: bool = False


@dataclass
class NavOutput:
    """What to publish after a call.

    ``plan``: the new ``/plan`` points (N, 2) or (N, 3) [m] when it changed (empty: no path), else
    None.  ``local``: the ``/local_plan`` points when one is due (empty: stop), else None.  Points of
    two columns are at the node's planning depth; of three, (x, y, z = −depth).
    """

    plan: np.ndarray | None = None
    local: np.ndarray | None = None
    events: list[LogEvent] = field(default_factory=list)
    diagnostics: bool = False

    def log(self, level: str, text: str, throttled: bool = False) -> None:
        """Add a log event."""
        self.events.append(LogEvent(level, text, throttled))


STOP = np.zeros((0, 2))


@dataclass(frozen=True)
class Route:
    """The path followed: its horizontal reference for the critics, and the depth [m] wanted at each
    of its points (empty: the path has no depth of its own).
    """

    reference: PathReference
    depth_m: np.ndarray


@dataclass
class Candidate:
    """A plan a :class:`GlobalPlanner` found: ``/plan`` points, the route to follow, its cost, the
    cost of what is left of the path held (``inf``: none, or blocked), a summary for the log, and
    the part's own record of it (``cells``: what :meth:`GlobalPlanner.adopt` keeps).
    """

    points: np.ndarray
    route: Route
    cost: float
    held_cost: float
    summary: str
    cells: Any = None


class GlobalPlanner(Protocol):
    """The global planner part: a map, A* on it, and the path it holds (cells and their values when
    planned).
    """

    point_columns: int                    # columns of its /plan points: 2 (x, y) or 3 (x, y, z)

    def configure(self, cfg: NavigatorConfig, own: Any = None) -> None:
        """New navigator parameters (the passing distance, the planning margin, the goal tolerance),
        and the part's own configuration when given.
        """
        ...

    def observe_altitude(self, depth_m: float, altitude_m: float) -> None:
        """An altimeter reading [m] at the vehicle's depth [m]."""
        ...

    def goal_problem(self, goal: Place) -> str | None:
        """Why a goal (x, y, depth) [m] (depth NaN: not known yet) cannot be planned to on this part's
        map, or None (also when there is no map yet to judge it by).
        """
        ...

    def take_map(self, world_map: Any) -> bool:
        """Use this map; True when the path held means nothing on it (another grid) and was dropped."""
        ...

    @property
    def has_map(self) -> bool:
        """A map was taken."""
        ...

    @property
    def obstacle_distance(self) -> Any:
        """The map's distance to the nearest sensed obstacle, for the :class:`Clearance` part."""
        ...

    def goal_distance_m(self, at: Place, goal: Place) -> float:
        """Distance [m] from ``at`` to the goal, as the goal tolerance counts it."""
        ...

    def progress(self, at: Place, route: Route | None) -> tuple[int, float]:
        """(index of the held path's cell nearest to ``at``, distance [m] from the route)."""
        ...

    def blocked(self, from_index: int) -> bool:
        """A cell of the held path at or after ``from_index`` became impassable (or is off the map)."""
        ...

    def plan(self, at: Place, goal: Place, from_index: int, held_blocked: bool) -> Candidate:
        """A plan from ``at`` to ``goal`` on the map.

        Raises:
            PlanningError: its typed failures.
        """
        ...

    def adopt(self, candidate: Candidate) -> None:
        """Hold this plan's path."""
        ...

    def take_tracks(self, tracks: TrackSet) -> None:
        """The moving obstacles now: their bands are a soft cost for the next plans."""
        ...

    def band_crosses(self, from_index: int) -> bool:
        """A track's band crosses the held path at or after ``from_index``."""
        ...

    def drop(self) -> None:
        """Hold no path."""
        ...


class Clearance(Protocol):
    """The clearance part: the field the dynamic window samples, the checks it must pass, the top
    speed of the window, and the vertical of the local plan.
    """

    def configure(self, cfg: NavigatorConfig, own: Any = None) -> None:
        """New navigator parameters, and the part's own configuration when given."""
        ...

    def field(self, obstacle_distance: Any) -> ClearanceField:
        """The field of a new map's obstacle distance (:attr:`GlobalPlanner.obstacle_distance`)."""
        ...

    def checks(self) -> Sequence[Admissibility] | None:
        """The admissibility checks of the window (None: the dynamic window's default)."""
        ...

    def prepare(self, pose: Pose, route: Route | None) -> float | None:
        """Set the field for this control period; the window's top speed [m/s] (None: the configured one)."""
        ...

    def local_plan(self, traj_xy: np.ndarray, pose: Pose, route: Route, goal_xy: np.ndarray) -> np.ndarray:
        """The ``/local_plan`` from the chosen rollout (K, 2) [m]."""
        ...

    def with_vertical(self, points: np.ndarray, pose: Pose | None, route: Route | None) -> np.ndarray:
        """``/local_plan`` points as published (with their z, when the part gives one)."""
        ...


class Navigator:
    """Goal, map, the path and the DWA state of one planner (see the module docstring)."""

    def __init__(self, cfg: NavigatorConfig, planner: GlobalPlanner, clearance: Clearance,
                 vertical: bool = False) -> None:
        self.cfg = cfg
        self.planner = planner
        self.clearance = clearance
        # Moving obstacles: their predictions (in 3-D with the rollouts' depths).
        self.moving = MovingObstacles(cfg.moving, cfg.dwa.passing_distance_m, vertical)
        self.band_crossing = False             # a track's band crossed the held path at the last look
        self.avoiding_since: float | None = None
        self.policy = ReplanPolicy(cfg.replan_rate_hz, cfg.replan_deviation_m, cfg.switch_margin)
        # The goal and the map planned on.
        self.goal: np.ndarray | None = None    # (x, y) [m]
        self.goal_depth_m = math.nan           # NaN while a depth-keeping goal waits for a depth
        self.goal_keeps_depth = False          # the goal's z was 0: hold the depth it was sent at
        self.goal_s = 0.0                      # its stamp [s]: planned on the first map not older
        self.goal_changed = False
        self.goal_tolerance_m: float | None = None   # the goal's own tolerance [m] (None: the configured one)
        self.holding = False                   # a goal was cancelled: stop and hold depth until a new one
        self.depth_now_m: float | None = None  # the vehicle's, last seen [m]
        self.costmap_s = -math.inf             # stamp of the map planned on [s]
        self.costmap_received_s = -math.inf    # when it was taken (clock of now_s) [s]
        self.costmap_regular = False           # two maps came less than the timeout apart
        self.critics: Critics | None = None
        # The path.
        self.route: Route | None = None
        self.failure: str | None = None        # type name of the last PlanningError
        self.force = False                     # replan at the next chance, whatever the triggers
        # The dynamic window.
        self.reached = False
        self.stuck_since: float | None = None
        self.recovery_until: float | None = None
        self.last_command: tuple[float, float, float] | None = None   # v [m/s], ω [rad/s], t [s]
        self.stale: str | None = None          # 'odometry' or 'costmap' while the input is stale
        self.first_step_s: float | None = None
        # Statistics.
        self.replans = 0
        self.planning_ms: list[float] = []
        self.refused_goals = 0
        self.recoveries = 0                    # recoveries started (turning in place), ever
        self.goal_refused = 'none'             # why the last goal was refused
        self.planner.configure(cfg)
        self.clearance.configure(cfg)

    # ---- configuration and state -------------------------------------------------------------

    def configure(self, cfg: NavigatorConfig, planner_cfg: Any = None, clearance_cfg: Any = None) -> None:
        """New parameters (the parts' own too, when given): the replanning clock, the path and the
        map are kept.
        """
        last_plan_s = self.policy.last_plan_s
        self.cfg = cfg
        self.policy = ReplanPolicy(cfg.replan_rate_hz, cfg.replan_deviation_m, cfg.switch_margin)
        self.policy.last_plan_s = last_plan_s
        self.planner.configure(cfg, planner_cfg)
        self.clearance.configure(cfg, clearance_cfg)
        self.moving.configure(cfg.moving, cfg.dwa.passing_distance_m)
        if self.critics is not None:
            self._build_critics()

    def _build_critics(self) -> None:
        dwa, mc = self.cfg.dwa, self.cfg.moving
        checks = self.clearance.checks()
        checks = list(checks) if checks is not None else [BrakingClearance(dwa.accel_mps2, dwa.control_period_s)]
        parts = [*make_critics(dwa), PredictedClearanceCritic(mc.weight_predicted, self.moving,
                                                             mc.predicted_saturation_m)]
        if mc.colregs:
            parts.append(ColregsCritic(mc.weight_colregs, self.moving, dwa.max_yaw_rate_radps,
                                       2.0 * dwa.passing_distance_m + mc.predicted_saturation_m))
        self.critics = Critics(dwa, self.clearance.field(self.planner.obstacle_distance), parts=parts,
                               checks=[*checks, PredictedClearance(self.moving)],
                               fallback=SafestRollout(self.moving))

    @property
    def reference(self) -> PathReference | None:
        """The route's horizontal reference, None without a path."""
        return self.route.reference if self.route is not None else None

    @property
    def path_depth_m(self) -> np.ndarray:
        """The route's depth [m] per point (empty: none)."""
        return self.route.depth_m if self.route is not None else np.zeros(0)

    @property
    def has_map(self) -> bool:
        """A map was taken."""
        return self.planner.has_map

    def distance_remaining_m(self, x: float, y: float) -> float:
        """Horizontal distance [m] from (x, y) to the goal along the path held (from its point nearest
        to (x, y)), the straight line without a path; NaN without a goal.
        """
        if self.goal is None:
            return math.nan
        ref = self.reference
        if ref is None or len(ref.points) < 2:
            return float(math.hypot(self.goal[0] - x, self.goal[1] - y))
        i = ref.nearest_index(x, y)
        to_path = math.hypot(ref.points[i][0] - x, ref.points[i][1] - y)
        end = ref.points[-1]
        return float(to_path + ref.arc[-1] - ref.arc[i] + math.hypot(self.goal[0] - end[0], self.goal[1] - end[1]))

    @property
    def tolerance_m(self) -> float:
        """The goal's tolerance [m]: its own, else ``goal_tolerance_m``."""
        return self.goal_tolerance_m if self.goal_tolerance_m is not None else self.cfg.goal_tolerance_m

    def stop(self, reason: str = 'goal cancelled') -> NavOutput:
        """Drop the goal (a cancelled action, ``reason`` for the log): no path, the vehicle stops and holds its depth
        (an empty ``/plan``, and an empty ``/local_plan`` each control period); the state is ``waiting``
        until a new goal.
        """
        out = NavOutput()
        if self.goal is None:
            return out
        self.goal, self.route, self.failure, self.reached = None, None, None, False
        self.goal_tolerance_m = None
        self.holding = True
        self.stuck_since = self.recovery_until = None
        self.last_command = None
        self.planner.drop()
        out.plan = np.zeros((0, self.planner.point_columns))
        out.local = self.clearance.with_vertical(STOP, None, None)
        out.log('info', f'{reason}: stopping, holding depth')
        out.diagnostics = True
        return out

    @property
    def state(self) -> NavState:
        """The state (see the module docstring for the precedence)."""
        if self.failure is not None:
            return NavState.FAILED
        if self.reached:
            return NavState.REACHED
        if self.stuck_since is not None or self.recovery_until is not None:
            return NavState.RECOVERING
        if self.goal is None:
            return NavState.WAITING
        return NavState.FOLLOWING

    def status(self) -> PlannerStatus:
        """The planner's ``/diagnostics`` (the node adds its own counters)."""
        state = self.state
        if state is NavState.FAILED:
            level, text = Level.ERROR, f'no path: {self.failure}'
        elif state is NavState.REACHED:
            level, text = Level.OK, 'goal reached'
        elif state is NavState.RECOVERING:
            level, text = Level.WARN, 'no admissible rollout'
        elif state is NavState.WAITING and self.goal_refused != 'none':
            level, text = Level.WARN, f'goal refused: {self.goal_refused}'
        elif state is NavState.WAITING:
            level, text = Level.OK, 'waiting for a goal'
        else:
            level, text = Level.OK, 'following path'
        avoiding = self.moving.avoiding if self.avoiding_since is not None else None
        if avoiding is not None and state is NavState.FOLLOWING:
            level, text = Level.WARN, (f'avoiding track {avoiding.track_id}: no rollout keeps the passing '
                                       f'distance, predicted clearance {avoiding.predicted_clearance_m:.2f} m')
        if self.stale is not None:
            level, text = Level.ERROR, f'stale {self.stale}: vehicle stopped'
        ms = self.planning_ms
        return PlannerStatus(
            level=level, message=text, state=state, goal_tolerance_m=self.cfg.goal_tolerance_m,
            result=self.failure or ('reached' if self.reached else 'ok'), replans=self.replans,
            planning_ms_median=float(np.median(ms)) if ms else 0.0, planning_ms_max=max(ms) if ms else 0.0,
            plans=len(ms), stale_input=self.stale or 'none', refused_goals=self.refused_goals,
            goal_refused=self.goal_refused, tracks=len(self.moving.current(self.moving.now_s)),
            stale_tracks=self.moving.stale_tracks,
            avoiding=avoiding.track_id if avoiding is not None else -1,
            predicted_clearance_m=avoiding.predicted_clearance_m if avoiding is not None else -1.0)

    # ---- inputs ------------------------------------------------------------------------------

    def observe_altitude(self, depth_m: float, altitude_m: float) -> None:
        """An altimeter reading: the vehicle ``altitude_m`` [m] above the seabed at ``depth_m`` [m]."""
        self.planner.observe_altitude(depth_m, altitude_m)

    def _place(self, at: Sequence[float]) -> Place:
        """``(x, y)`` or ``(x, y, depth)`` [m] as a place; a depth-keeping goal learns its depth."""
        place = (float(at[0]), float(at[1]), float(at[2]) if len(at) > 2 else 0.0)
        if self.goal_keeps_depth and math.isnan(self.goal_depth_m):
            self.goal_depth_m = place[2]
        return place

    def _goal_place(self) -> Place:
        return float(self.goal[0]), float(self.goal[1]), self.goal_depth_m

    def set_goal(self, x: float, y: float, stamp_s: float = 0.0, at: Sequence[float] | None = None,
                 z: float = 0.0, tolerance_m: float | None = None) -> NavOutput:
        """A goal (x, y, z) [m] in ``map`` stamped ``stamp_s`` [s]; the vehicle ``at`` (x, y[, depth])
        [m] if known.  ``z`` exactly 0 keeps the vehicle's depth (at ``at``, else when known).
        ``tolerance_m``: the goal's own tolerance [m] (a mission's waypoint), None: ``goal_tolerance_m``.

        The same goal again (not yet reached) changes nothing.  A goal stamped after the newest
        map (by more than the map timeout: another clock) is planned at once, like one stamped 0
        or older than the map; one stamped in between, on the next map.
        """
        out = NavOutput()
        keeps = z == 0.0
        if at is not None:
            self.depth_now_m = float(at[2]) if len(at) > 2 else 0.0
        depth = -z if not keeps else (self.depth_now_m if self.depth_now_m is not None else math.nan)
        problem = self._goal_problem(x, y, z, depth)
        if problem is not None:
            self.refused_goals += 1
            self.goal_refused = problem
            out.log('warning', f'goal refused: {problem}' + (' (the previous goal stays)' if self.goal is not None
                                                             else ''), throttled=True)
            out.diagnostics = True
            return out
        if (self.goal is not None and not self.reached and (x, y) == tuple(self.goal)
                and keeps == self.goal_keeps_depth and (keeps or depth == self.goal_depth_m)
                and tolerance_m == self.goal_tolerance_m):
            return out
        if stamp_s > self.costmap_s + self.cfg.costmap_timeout_s:
            stamp_s = 0.0
        self.goal = np.array([x, y])
        self.goal_depth_m, self.goal_keeps_depth = depth, keeps
        self.goal_tolerance_m = tolerance_m
        self.holding = False
        self.goal_s = stamp_s
        self.goal_changed = True
        self.reached = False
        self.failure = None
        self.goal_refused = 'none'
        out.log('info', f'goal ({x:.2f}, {y:.2f})')
        if self.planner.has_map and stamp_s <= self.costmap_s and at is not None:
            self._replan(self.costmap_s, self._place(at), out)
        return out

    def _goal_problem(self, x: float, y: float, z: float, depth_m: float) -> str | None:
        """Why the goal (x, y, z) [m] (``depth_m`` [m] the depth it asks, NaN: not known yet) cannot be
        honoured, or None.
        """
        if not all(math.isfinite(v) for v in (x, y, z)):
            return f'position ({x:g}, {y:g}, {z:g}) is not finite'
        return self.planner.goal_problem((x, y, depth_m))

    def take_map(self, stamp_s: float, world_map: Any, received_s: float) -> None:
        """Use this map (the planner part's kind: a costmap or the occupied voxels), stamped
        ``stamp_s``, taken at ``received_s`` [s]: the planner's costmap, the clearance field and the
        critics.  On a grid of another size, resolution or origin the path's cells mean nothing:
        the next :meth:`replan` plans anew.
        """
        if self.planner.take_map(world_map):
            self.force = True
        if received_s - self.costmap_received_s < self.cfg.costmap_timeout_s:
            self.costmap_regular = True
        self.costmap_s = stamp_s
        self.costmap_received_s = received_s
        self._build_critics()

    def take_tracks(self, tracks: TrackSet, now_s: float, at: Sequence[float] | None) -> NavOutput:
        """The moving obstacles' tracks (stamped ``tracks.stamp_s``) at ``now_s`` [s], the vehicle ``at``
        (x, y[, depth]) [m] if known: ignored when stale (older than ``track_timeout_s``); else the
        dynamic window predicts them, A* takes their bands as a soft cost, and the next map replans
        when a band comes to cross the held path (not at every message).
        """
        out = NavOutput()
        if not self.moving.take(tracks, now_s):
            out.log('warning', f'tracks stamped {tracks.stamp_s:.2f} s are older than track_timeout_s '
                               f'{self.cfg.moving.track_timeout_s:g} s at {now_s:.2f} s: ignored', throttled=True)
            return out
        self.moving.now_s = now_s
        if not self.planner.has_map:
            return out
        self.planner.take_tracks(tracks_now(tracks, now_s))
        crossing = False
        if self.route is not None and at is not None:
            i, _ = self.planner.progress(self._place(at), self.route)
            crossing = self.planner.band_crosses(i)
        if crossing and not self.band_crossing:
            self.force = True
            out.log('debug', 'a track\'s band crosses the path: replanning on the next map')
        self.band_crossing = crossing
        return out

    # ---- the global plan ---------------------------------------------------------------------

    def replan(self, now_s: float, at: Sequence[float]) -> NavOutput:
        """Plan from ``at`` (x, y[, depth]) [m] at time ``now_s`` [s] if a trigger says so (see
        ``replanning``); nothing to do within the goal tolerance, or for a goal meant for a later map.
        """
        out = NavOutput()
        self._replan(now_s, self._place(at), out)
        return out

    def _replan(self, now_s: float, at: Place, out: NavOutput) -> None:
        if self.goal is None or not self.planner.has_map or math.isnan(self.goal_depth_m):
            return
        goal = self._goal_place()
        if self.planner.goal_distance_m(at, goal) <= self.tolerance_m:
            return
        if self.goal_changed and self.goal_s > now_s:
            return
        problem = self.planner.goal_problem(goal)
        if problem is not None:                             # judged only now (a map, a seabed bound)
            if self.failure != GoalRefused.__name__:
                self.refused_goals += 1
                self.goal_refused = problem
            self._fail(GoalRefused.__name__, f'goal refused: {problem}', out)
            return
        i, deviation = self.planner.progress(at, self.route)
        blocked = self.planner.blocked(i)
        forced = self.force or self.failure is not None or self.route is None
        reasons = self.policy.reasons(now_s, self.goal_changed, blocked, deviation, forced)
        if not reasons:
            return
        self.policy.last_plan_s = now_s
        self.force = False
        t0 = time.perf_counter()
        try:
            found = self.planner.plan(at, goal, i, blocked)
        except PlanningError as exc:
            self.planning_ms.append((time.perf_counter() - t0) * 1e3)
            self._fail(type(exc).__name__, str(exc), out)
            return
        self.planning_ms.append((time.perf_counter() - t0) * 1e3)
        self.planning_ms = self.planning_ms[-PLANNING_MS_KEPT:]
        self.goal_changed = False
        if not self.policy.accept(reasons, found.held_cost, found.cost):
            return
        if self.failure is not None:
            out.log('info', 'path found again')
        self.failure = None
        self.planner.adopt(found)
        self.route = found.route
        self.replans += 1
        out.plan = found.points
        out.log('debug', f'plan ({", ".join(reasons)}): {found.summary}')

    def _fail(self, kind: str, text: str, out: NavOutput) -> None:
        """A typed planning failure: logged once per kind; empty /plan, stop, diagnostics now."""
        if self.failure != kind:
            out.log('error', f'no plan: {text}')
        self.failure = kind
        self.planner.drop()
        self.route = None
        out.plan = np.zeros((0, self.planner.point_columns))
        out.local = STOP
        out.diagnostics = True

    # ---- the dynamic window ------------------------------------------------------------------

    def _stale_input(self, now_s: float, pose: Pose | None) -> str | None:
        """Which input is stale now, if any (see the module docstring)."""
        seen_s = pose.received_s if pose is not None else self.first_step_s
        if now_s - seen_s >= self.cfg.odom_timeout_s:
            return 'odometry'
        if self.costmap_regular and now_s - self.costmap_received_s >= self.cfg.costmap_timeout_s:
            return 'costmap'
        return None

    def _check_stale(self, now_s: float, pose: Pose | None, out: NavOutput) -> bool:
        """Track stale inputs; True (and a stop) while one is."""
        stale = self._stale_input(now_s, pose)
        if stale != self.stale:
            if stale is None:
                out.log('info', f'{self.stale} fresh again: moving on')
            elif stale == 'odometry':
                out.log('warning', f'no odometry for {self.cfg.odom_timeout_s:g} s: stopping')
            else:
                out.log('warning', f'no costmap for {self.cfg.costmap_timeout_s:g} s from a mapper that '
                                   'was publishing: stopping until it is back')
            self.stale = stale
            out.diagnostics = True
        if stale is not None:
            self.last_command = None
            out.local = STOP
        return stale is not None

    def step(self, now_s: float, pose: Pose | None) -> NavOutput:
        """One control period at ``now_s`` [s] with the latest ``pose``: goal reached?, stale
        inputs (stop), the static-map fallback, recovery, else one DWA step → ``local``.
        Nothing is due (``local`` None) without a goal, or before the first pose and map.
        """
        out = self._step(now_s, pose)
        if out.local is not None:
            out.local = self.clearance.with_vertical(out.local, pose, self._at_depth(self.route))
        return out

    def _at_depth(self, route: Route | None) -> Route | None:
        """``route`` with the depth change held to pass a track (3-D) added to its depths."""
        shift = self.moving.depth_shift_m
        return route if route is None or shift == 0.0 else replace(route, depth_m=route.depth_m + shift)

    def _choose_depth(self, now_s: float, pose: Pose, out: NavOutput) -> None:
        """3-D: the depth change to hold in this period to pass a track
        (:meth:`uv_planning.moving.MovingObstacles.choose_depth_shift`).
        """
        route = self.route
        if not self.moving.vertical or route is None or not len(route.depth_m) or self.critics is None:
            self.moving.depth_shift_m = 0.0
            return
        before = self.moving.depth_shift_m
        i = route.reference.nearest_index(pose.x, pose.y)
        shift = self.moving.choose_depth_shift(now_s, pose.x, pose.y, pose.yaw, pose.v_mps, pose.depth_m,
                                               float(route.depth_m[i]), self.critics.field)
        if shift != before:
            out.log('info', f'depth {shift:+.1f} m from the path\'s to pass a track' if shift else
                    'back to the path\'s depth')

    def _step(self, now_s: float, pose: Pose | None) -> NavOutput:
        out = NavOutput()
        if self.first_step_s is None:
            self.first_step_s = now_s
        if self.goal is None:
            if self.holding:                                # a cancelled goal: stop, hold depth
                out.local = STOP
            return out
        if pose is None:                                    # no odometry yet: stop after the timeout
            self._check_stale(now_s, pose, out)
            return out
        self.depth_now_m = pose.depth_m
        here = self._place((pose.x, pose.y, pose.depth_m))
        if self.critics is None:
            return out
        self._choose_depth(now_s, pose, out)
        top_mps = self.clearance.prepare(pose, self._at_depth(self.route))
        x, y, yaw, v, w = pose.x, pose.y, pose.yaw, pose.v_mps, pose.w_radps
        previous, self.last_command = self.last_command, None   # kept only by a DWA step below
        if not self.reached and self.planner.goal_distance_m(here, self._goal_place()) <= self.tolerance_m \
                and abs(v) < self.cfg.goal_settle_speed_mps:
            self.reached = True
            out.log('info', f'goal reached at ({x:.2f}, {y:.2f})')
            out.diagnostics = True
        if self._check_stale(now_s, pose, out):
            return out
        if not self.reached and now_s - self.costmap_received_s >= self.cfg.costmap_timeout_s:
            self._replan(now_s, here, out)                  # no map events: a static map
        if self.reached or self.failure is not None or self.route is None:
            out.local = STOP
            return out
        if self.recovery_until is not None:
            if now_s < self.recovery_until:
                # Turn in place: a target 1 m away, 120° to the left, pulled round every period.
                a = yaw + RECOVERY_TURN_RAD
                out.local = np.array([[x, y], [x + math.cos(a), y + math.sin(a)]])
                return out
            self.recovery_until = None
            self.force = True
            out.log('info', 'recovery done, replanning')
            self._replan(now_s, here, out)
            if self.route is None:                          # the replan failed: stop
                out.local = STOP
                return out
        # The window is centred on the (v, ω) chosen in the step before, not on the measured
        # velocity: the regulator tracks positions, not (v, ω), and a window that follows its yaw
        # swings makes the next local plan curl the same way (positive feedback).  After a stop,
        # a recovery or a second without a step, the measured velocity it is.
        if previous is not None and now_s - previous[2] <= WINDOW_MEMORY_S:
            v, w = previous[:2]
        self.moving.begin(now_s, (x, y, pose.depth_m), self.critics.field)
        try:
            res = dwa_step(x, y, yaw, v, w, self.route.reference, self.critics, self.goal, max_speed_mps=top_mps)
        except NoAdmissibleRollout as exc:
            self.avoiding_since = None
            out.local = STOP
            self.force = True
            if self.stuck_since is None:
                self.stuck_since = now_s
                out.log('warning', f'no admissible rollout: {exc}')
                out.diagnostics = True
            elif now_s - self.stuck_since >= self.cfg.stuck_timeout_s:
                self.stuck_since = None
                self.recovery_until = now_s + self.cfg.recovery_duration_s
                self.recoveries += 1
                out.log('warning', f'stuck for {self.cfg.stuck_timeout_s:g} s: recovery, turning in place '
                                   f'for {self.cfg.recovery_duration_s:g} s to look around')
            return out
        self.stuck_since = None
        if res.fallback and self.avoiding_since is None:
            self.avoiding_since = now_s
            a = self.moving.avoiding
            out.log('warning', f'avoiding track {a.track_id}: no rollout keeps the passing distance; the safest '
                               f'(predicted clearance {a.predicted_clearance_m:.2f} m)', throttled=True)
            out.diagnostics = True
        elif not res.fallback and self.avoiding_since is not None:
            self.avoiding_since = None
            out.diagnostics = True
        self.last_command = (res.v_mps, res.w_radps, now_s)
        slower = res.v_mps < 0.9 * (top_mps or self.cfg.dwa.max_speed_mps)
        if res.fallback or (slower and self.moving.close_call(res.best)):
            # Near a predicted track a slower rollout's speed matters (slow down, let it pass): the
            # local plan is the rollout alone, so the regulator slows toward its end.
            out.local = res.trajectory[:, :2]
        else:
            out.local = self.clearance.local_plan(res.trajectory[:, :2], pose, self._at_depth(self.route), self.goal)
        return out
