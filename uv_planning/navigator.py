"""The planner's behaviour without ROS: goal, costmaps, A* replanning, the dynamic window,
recovery and stale inputs (no rclpy).

The planner node feeds a :class:`Navigator` and publishes what it returns:

* :meth:`Navigator.set_goal` — a goal [m] in ``map`` (``/goal_pose``, or the start-up parameters);
* :meth:`Navigator.take_costmap` then :meth:`Navigator.replan` — a costmap, at the pose of its
  stamp, with the replanning clock read from the costmaps' stamps (see ``replanning``);
* :meth:`Navigator.step` — each control period: goal reached?, stale inputs, the static-map
  fallback, recovery, one DWA step.

Each returns a :class:`NavOutput`: a new ``/plan`` (if it changed), the ``/local_plan`` points (if
one is due; empty = stop), log events as values, and whether ``/diagnostics`` is due now.

State (:class:`NavState`, the ``state`` of the planner's diagnostics), by precedence: ``failed``
(the last plan failed: :attr:`Navigator.failure` holds the error's type name), ``reached`` (within
the goal tolerance and slower than the settle speed, until a new goal), ``recovering`` (no
admissible rollout, or turning in place), ``waiting`` (no goal yet), ``following``.

Stale inputs (checked in :meth:`Navigator.step`; the vehicle is told to stop while they last):

* odometry: no pose received for ``odom_timeout_s`` (or none since the first step);
* costmap: the costmap source was *publishing regularly* — two costmaps arrived less than
  ``costmap_timeout_s`` apart at least once — and none arrived for ``costmap_timeout_s``.  A map
  published once (or less often than the timeout: a static map server) never counts as regular:
  then the control step replans on the last map as before (the static-map fallback).  Once
  regular, the source stays so: a mapper that restarts is waited for with the vehicle stopped.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from uv_planning import astar as A
from uv_planning.dwa import Critics, DwaConfig, NoAdmissibleRollout, PathReference, dwa_step, stitch_to_path
from uv_planning.grid import LETHAL, GridSpec, ObstacleDistance
from uv_planning.replanning import ReplanPolicy, path_blocked

RECOVERY_TURN_RAD = 2.0 * math.pi / 3.0   # the recovery target's bearing left of the heading [rad]
WINDOW_MEMORY_S = 1.0                     # the window centres on the last command this long [s]
PLANNING_MS_KEPT = 1000                   # planning times kept for the statistics


class NavState(StrEnum):
    """The planner's state, as published in its diagnostics (key ``state``)."""

    WAITING = 'waiting'
    FOLLOWING = 'following'
    RECOVERING = 'recovering'
    REACHED = 'reached'
    FAILED = 'failed'


@dataclass(frozen=True)
class NavigatorConfig:
    """What the navigator needs besides A* and the dynamic window: replanning triggers, goal
    tolerance [m] and settle speed [m/s], the A* margin [m], timeouts [s].
    """

    astar: A.AStarConfig = field(default_factory=A.AStarConfig)
    dwa: DwaConfig = field(default_factory=DwaConfig)
    replan_rate_hz: float = 1.0
    replan_deviation_m: float = 1.0
    switch_margin: float = 0.1
    goal_tolerance_m: float = 0.5
    goal_settle_speed_mps: float = 0.1
    planning_margin_m: float = 0.3
    costmap_timeout_s: float = 2.0
    odom_timeout_s: float = 1.0
    stuck_timeout_s: float = 3.0
    recovery_duration_s: float = 6.0

    def __post_init__(self) -> None:
        """Refuse what would fail later, at planning time.

        Raises:
            ValueError: unknown A* heuristic.
        """
        if self.astar.heuristic not in A.HEURISTICS:
            raise ValueError(f'heuristic {self.astar.heuristic!r} is not one of {sorted(A.HEURISTICS)}')


@dataclass(frozen=True)
class Pose:
    """The vehicle as odometry gives it: position [m] and yaw [rad] in ``map``, surge [m/s] and yaw
    rate [rad/s], and the time it was received [s] (the clock of ``now_s``).
    """

    x: float
    y: float
    yaw: float
    v_mps: float
    w_radps: float
    received_s: float


@dataclass(frozen=True)
class LogEvent:
    """A line for the node's log: ``level`` is ``debug``, ``info``, ``warning`` or ``error``."""

    level: str
    text: str


@dataclass
class NavOutput:
    """What to publish after a call.

    ``plan``: the new ``/plan`` points (N, 2) [m] when it changed (empty: no path), else None.
    ``local``: the ``/local_plan`` points (N, 2) [m] when one is due (empty: stop), else None.
    """

    plan: np.ndarray | None = None
    local: np.ndarray | None = None
    events: list[LogEvent] = field(default_factory=list)
    diagnostics: bool = False

    def log(self, level: str, text: str) -> None:
        """Add a log event."""
        self.events.append(LogEvent(level, text))


STOP = np.zeros((0, 2))


class Navigator:
    """Goal, costmap, the A* path and the DWA state of one planner (see the module docstring)."""

    def __init__(self, cfg: NavigatorConfig) -> None:
        self.cfg = cfg
        self.policy = ReplanPolicy(cfg.replan_rate_hz, cfg.replan_deviation_m, cfg.switch_margin)
        self.astar_workspace = A.AStarWorkspace()
        # The goal and the costmap planned on.
        self.goal: np.ndarray | None = None
        self.goal_s = 0.0                      # its stamp [s]: planned on the first costmap not older
        self.goal_changed = False
        self.costmap: np.ndarray | None = None
        self.spec: GridSpec | None = None
        self.costmap_s = -math.inf             # stamp of the costmap planned on [s]
        self.costmap_received_s = -math.inf    # when it was taken (clock of now_s) [s]
        self.costmap_regular = False           # two costmaps came less than the timeout apart
        self.critics: Critics | None = None
        self.margin_mask: np.ndarray | None = None
        self.obstacle_field: ObstacleDistance | None = None   # kept from costmap to costmap
        # The A* path.
        self.cells = np.zeros((0, 2), np.int64)
        self.planned_values = np.zeros(0, np.int8)
        self.reference: PathReference | None = None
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

    # ---- configuration and state -------------------------------------------------------------

    def configure(self, cfg: NavigatorConfig) -> None:
        """New parameters: the replanning clock, the path and the distance field are kept."""
        last_plan_s = self.policy.last_plan_s
        self.cfg = cfg
        self.policy = ReplanPolicy(cfg.replan_rate_hz, cfg.replan_deviation_m, cfg.switch_margin)
        self.policy.last_plan_s = last_plan_s
        self.astar_workspace = A.AStarWorkspace()
        if self.critics is not None:
            self.critics = Critics(cfg.dwa, self.spec, self.critics.distance_m)
            self.margin_mask = self.critics.distance_m < cfg.dwa.passing_distance_m + cfg.planning_margin_m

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

    def status(self) -> tuple[str, str, dict[str, object]]:
        """(level ``ok``/``warn``/``error``, message, typed key/values) for ``/diagnostics``."""
        state = self.state
        if state is NavState.FAILED:
            level, text = 'error', f'no path: {self.failure}'
        elif state is NavState.REACHED:
            level, text = 'ok', 'goal reached'
        elif state is NavState.RECOVERING:
            level, text = 'warn', 'no admissible rollout'
        elif state is NavState.WAITING:
            level, text = 'ok', 'waiting for a goal'
        else:
            level, text = 'ok', 'following path'
        if self.stale is not None:
            level, text = 'error', f'stale {self.stale}: vehicle stopped'
        ms = self.planning_ms
        return level, text, {
            'state': state.value, 'goal_tolerance_m': self.cfg.goal_tolerance_m,
            'result': self.failure or ('reached' if self.reached else 'ok'),
            'replans': self.replans, 'planning_ms_median': float(np.median(ms)) if ms else 0.0,
            'planning_ms_max': max(ms) if ms else 0.0, 'plans': len(ms),
            'stale_input': self.stale or 'none'}

    # ---- inputs ------------------------------------------------------------------------------

    def set_goal(self, x: float, y: float, stamp_s: float = 0.0,
                 xy: tuple[float, float] | None = None) -> NavOutput:
        """A goal [m] in ``map`` stamped ``stamp_s`` [s]; the vehicle at ``xy`` [m] if known.

        The same goal again (not yet reached) changes nothing.  A goal stamped after the newest
        costmap (by more than the costmap timeout: another clock) is planned at once, like one
        stamped 0 or older than the costmap; one stamped in between, on the next costmap.
        """
        out = NavOutput()
        if self.goal is not None and not self.reached and (x, y) == tuple(self.goal):
            return out
        if stamp_s > self.costmap_s + self.cfg.costmap_timeout_s:
            stamp_s = 0.0
        self.goal = np.array([x, y])
        self.goal_s = stamp_s
        self.goal_changed = True
        self.reached = False
        self.failure = None
        out.log('info', f'goal ({x:.2f}, {y:.2f})')
        if self.costmap is not None and stamp_s <= self.costmap_s and xy is not None:
            self._replan(self.costmap_s, xy, out)
        return out

    def take_costmap(self, stamp_s: float, values: np.ndarray, spec: GridSpec, received_s: float) -> None:
        """Use this costmap (stamped ``stamp_s``, taken at ``received_s`` [s]): the obstacle distance
        field for the critics and the planning margin.  On a grid of another size, resolution or
        origin the path's cells mean nothing: the next :meth:`replan` plans anew.
        """
        if self.spec is not None and spec != self.spec:
            self.cells = np.zeros((0, 2), np.int64)
            self.planned_values = np.zeros(0, np.int8)
            self.force = True
        if received_s - self.costmap_received_s < self.cfg.costmap_timeout_s:
            self.costmap_regular = True
        self.costmap, self.spec, self.costmap_s = values, spec, stamp_s
        self.costmap_received_s = received_s
        if self.obstacle_field is None or self.obstacle_field.spec != spec:
            self.obstacle_field = ObstacleDistance(spec)
        dist = self.obstacle_field.distances(values == LETHAL)
        self.critics = Critics(self.cfg.dwa, spec, dist)
        self.margin_mask = dist < self.cfg.dwa.passing_distance_m + self.cfg.planning_margin_m

    # ---- A* ----------------------------------------------------------------------------------

    def replan(self, now_s: float, xy: tuple[float, float]) -> NavOutput:
        """Plan from ``xy`` [m] at time ``now_s`` [s] if a trigger says so (see ``replanning``);
        nothing to do within the goal tolerance, or for a goal meant for a later costmap.
        """
        out = NavOutput()
        self._replan(now_s, xy, out)
        return out

    def _replan(self, now_s: float, xy: tuple[float, float], out: NavOutput) -> None:
        if self.goal is None or self.costmap is None:
            return
        if math.hypot(self.goal[0] - xy[0], self.goal[1] - xy[1]) <= self.cfg.goal_tolerance_m:
            return
        if self.goal_changed and self.goal_s > now_s:
            return
        i, deviation = 0, 0.0
        if self.reference is not None:
            d, j = self.reference.tree.query(xy)            # nearest path point: progress, deviation
            i, deviation = int(j), float(d)
        blocked = path_blocked(self.costmap, self.cells, self.planned_values, i)
        forced = self.force or self.failure is not None or self.reference is None
        reasons = self.policy.reasons(now_s, self.goal_changed, blocked, deviation, forced)
        if not reasons:
            return
        self.policy.last_plan_s = now_s
        self.force = False
        start = tuple(int(v) for v in self.spec.world_to_cell(xy[0], xy[1]))
        goal = tuple(int(v) for v in self.spec.world_to_cell(self.goal[0], self.goal[1]))
        t0 = time.perf_counter()
        try:
            result = A.plan_on_costmap(self.costmap, start, goal, self.spec.resolution, self.cfg.astar,
                                       self.margin_mask, self.astar_workspace)
        except A.PlanningError as exc:
            self.planning_ms.append((time.perf_counter() - t0) * 1e3)
            self._fail(type(exc).__name__, str(exc), out)
            return
        self.planning_ms.append((time.perf_counter() - t0) * 1e3)
        self.planning_ms = self.planning_ms[-PLANNING_MS_KEPT:]
        mult = A.step_multipliers(self.costmap, self.cfg.astar)
        current = A.path_cost(mult, self.cells[i:]) if len(self.cells) and not blocked else math.inf
        self.goal_changed = False
        if not self.policy.accept(reasons, current, result.cost):
            return
        if self.failure is not None:
            out.log('info', 'path found again')
        self.failure = None
        self.cells = result.cells
        self.planned_values = self.costmap[result.cells[:, 0], result.cells[:, 1]]
        x, y = self.spec.cell_to_world(result.cells[:, 0], result.cells[:, 1])
        pts = np.stack([x, y], axis=1)
        pts[-1] = self.goal if result.goal_cell == goal else pts[-1]
        self.reference = PathReference(pts)
        self.replans += 1
        out.plan = pts
        out.log('debug', f'plan ({", ".join(reasons)}): {len(pts)} cells, cost {result.cost:.0f}, '
                         f'{result.expansions} expansions')

    def _fail(self, kind: str, text: str, out: NavOutput) -> None:
        """A typed planning failure: logged once per kind; empty /plan, stop, diagnostics now."""
        if self.failure != kind:
            out.log('error', f'no plan: {text}')
        self.failure = kind
        self.cells = np.zeros((0, 2), np.int64)
        self.planned_values = np.zeros(0, np.int8)
        self.reference = None
        out.plan = STOP
        out.local = STOP
        out.diagnostics = True

    def _goal_distance_m(self, x: float, y: float) -> float:
        """Distance [m] from the vehicle at (x, y) to the goal (the 3-D navigator adds depth)."""
        return math.hypot(self.goal[0] - x, self.goal[1] - y)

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
        Nothing is due (``local`` None) without a goal, or before the first pose and costmap.
        """
        out = NavOutput()
        if self.first_step_s is None:
            self.first_step_s = now_s
        if self.goal is None:
            return out
        if pose is None:                                    # no odometry yet: stop after the timeout
            self._check_stale(now_s, pose, out)
            return out
        if self.critics is None:
            return out
        x, y, yaw, v, w = pose.x, pose.y, pose.yaw, pose.v_mps, pose.w_radps
        previous, self.last_command = self.last_command, None   # kept only by a DWA step below
        if not self.reached and self._goal_distance_m(x, y) <= self.cfg.goal_tolerance_m \
                and abs(v) < self.cfg.goal_settle_speed_mps:
            self.reached = True
            out.log('info', f'goal reached at ({x:.2f}, {y:.2f})')
            out.diagnostics = True
        if self._check_stale(now_s, pose, out):
            return out
        if not self.reached and now_s - self.costmap_received_s >= self.cfg.costmap_timeout_s:
            self._replan(now_s, (x, y), out)                # no costmap events: a static map
        if self.reached or self.failure is not None or self.reference is None:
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
            self._replan(now_s, (x, y), out)
            if self.reference is None:                      # the replan failed: stop
                out.local = STOP
                return out
        # The window is centred on the (v, ω) chosen in the step before, not on the measured
        # velocity: the regulator tracks positions, not (v, ω), and a window that follows its yaw
        # swings makes the next local plan curl the same way (positive feedback).  After a stop,
        # a recovery or a second without a step, the measured velocity it is.
        if previous is not None and now_s - previous[2] <= WINDOW_MEMORY_S:
            v, w = previous[:2]
        try:
            res = dwa_step(x, y, yaw, v, w, self.reference, self.critics, self.goal)
        except NoAdmissibleRollout as exc:
            out.local = STOP
            self.force = True
            if self.stuck_since is None:
                self.stuck_since = now_s
                out.log('warning', f'no admissible rollout: {exc}')
                out.diagnostics = True
            elif now_s - self.stuck_since >= self.cfg.stuck_timeout_s:
                self.stuck_since = None
                self.recovery_until = now_s + self.cfg.recovery_duration_s
                out.log('warning', f'stuck for {self.cfg.stuck_timeout_s:g} s: recovery, turning in place '
                                   f'for {self.cfg.recovery_duration_s:g} s to look around')
            return out
        self.stuck_since = None
        self.last_command = (res.v_mps, res.w_radps, now_s)
        out.local = self._local_plan(res.trajectory[:, :2])
        return out

    def _local_plan(self, traj_xy: np.ndarray) -> np.ndarray:
        """The ``/local_plan`` from the chosen rollout: it, then the next part of the path."""
        return stitch_to_path(traj_xy, self.reference, self.goal)

