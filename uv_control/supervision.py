"""The regulator's supervision: which command a control tick gives, from how fresh its inputs are (no rclpy).

The regulator node feeds a :class:`Supervisor` its inputs as they arrive (times in s: node time,
which is sim time under ``use_sim_time``, and the steady wall clock for the watchdog) and asks it
at each control tick and each watchdog look what to do; it answers with a :class:`Decision`:

* no ``/odom`` yet: ``WAITING``, horizontal thrusters off (hover only);
* no ``/odom`` for ``odom_timeout_s`` of node time: ``STALE_ODOMETRY``, hover only;
* a path to follow but no ``/local_plan`` for ``plan_timeout_s``: ``STALE_PLAN``, hover only;
* an empty ``/local_plan`` (or none yet): ``HOLDING``, stop and hold depth;
* else ``FOLLOWING``.

Under sim time a dead clock owner stops the node's timers with the last command standing, so a
steady-clock watchdog looks too: no ``/odom`` for ``watchdog_timeout_s`` of wall time trips it
(``WATCHDOG``, hover only, an error once; the node looks every
:meth:`SupervisionConfig.watchdog_look_s`, so the thrusters go off within one look of the timeout;
diagnostics at most once a wall second since the
diagnostics timer is stopped too); ``/odom`` again clears it, and control ticks give no command
while it is tripped.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Generic, TypeVar

from uv_common.config import setting
from uv_common.status import Level, RegulatorState

F = TypeVar('F')          # the feedback the node keeps (VehicleFeedback)
P = TypeVar('P')          # a path (an array of points)

WATCHDOG_DIAGNOSTICS_S = 1.0      # while tripped, diagnostics at most this often [s of wall time]
WATCHDOG_LOOKS = 20               # watchdog looks per watchdog_timeout_s ...
WATCHDOG_LOOK_MAX_S = 0.05        # ... at most this far apart [s of wall time]


@dataclass(frozen=True)
class SupervisionConfig:
    """The regulator's input timeouts and what a stale input stops."""

    odom_timeout_s: float = setting(0.5, 'stop the thrusters after this long without /odom [s]', 0.01, 60.0)
    plan_timeout_s: float = setting(1.0, 'stop the thrusters after this long without /local_plan [s]',
                                    0.01, 60.0)
    watchdog_timeout_s: float = setting(
        1.0, 'under sim time: stop the horizontal thrusters after this long of wall time without /odom '
        '(a dead clock owner stops sim-time timers; on the system clock odom_timeout_s does it) [s]',
        0.05, 60.0)
    stale_stop_all: bool = setting(False, 'on stale inputs stop the vertical thruster too')

    def watchdog_look_s(self) -> float:
        """How often the watchdog looks [s of wall time]: the thrusters go off at most one look
        after ``watchdog_timeout_s`` (a twentieth of it, at most 0.05 s).
        """
        return min(WATCHDOG_LOOK_MAX_S, self.watchdog_timeout_s / WATCHDOG_LOOKS)


class Command(enum.Enum):
    """Which thruster command to compute and publish now."""

    NONE = 'none'                 # publish nothing (a tick while the watchdog holds, a quiet watchdog look)
    FOLLOW = 'follow'             # follow the path
    HOLD = 'hold'                 # stop and hold depth
    HOVER_ONLY = 'hover only'     # horizontal thrusters off (vertical too with stale_stop_all)


@dataclass(frozen=True)
class Decision:
    """What one tick or watchdog look decided: the command, the state, what to log, whether the
    diagnostics go out now (the watchdog's; the node's diagnostics timer does the rest).
    """

    command: Command
    state: RegulatorState
    warning: str | None = None          # log now as a (throttled) warning
    error: str | None = None            # log now as an error
    publish_diagnostics: bool = False


class Supervisor(Generic[F, P]):
    """The supervision state machine of the regulator: inputs with their times in, decisions out."""

    def __init__(self, cfg: SupervisionConfig) -> None:
        self.cfg = cfg
        self.state = RegulatorState.WAITING
        self.feedback: F | None = None            # the last odometry
        self.path: P | None = None                # the path to follow; None = hold
        self.odom_s = -math.inf                   # node time of the last /odom [s]
        self.odom_wall_s = -math.inf              # wall time of the last /odom [s]
        self.plan_s = -math.inf                   # node time of the last /local_plan [s]
        self.watchdog_tripped = False
        self._watchdog_diag_wall_s = -math.inf

    # ---- inputs ------------------------------------------------------------------------------

    def odometry(self, feedback: F, now_s: float, wall_s: float) -> None:
        """An ``/odom`` at node time ``now_s`` and wall time ``wall_s`` [s]: clears the watchdog."""
        self.feedback = feedback
        self.odom_s, self.odom_wall_s = now_s, wall_s
        self.watchdog_tripped = False

    def plan(self, path: P | None, now_s: float) -> None:
        """A ``/local_plan`` at node time ``now_s`` [s]; None (an empty plan) = stop and hold depth."""
        self.path = path
        self.plan_s = now_s

    # ---- decisions ---------------------------------------------------------------------------

    def tick(self, now_s: float) -> Decision:
        """A control tick at node time ``now_s`` [s]."""
        if self.watchdog_tripped:
            return Decision(Command.NONE, self.state)
        odom_stale = now_s - self.odom_s > self.cfg.odom_timeout_s
        plan_stale = now_s - self.plan_s > self.cfg.plan_timeout_s
        if self.feedback is None:
            state, command = RegulatorState.WAITING, Command.HOVER_ONLY
        elif odom_stale or (plan_stale and self.path is not None):
            state = RegulatorState.STALE_ODOMETRY if odom_stale else RegulatorState.STALE_PLAN
            command = Command.HOVER_ONLY
        elif self.path is None:
            state, command = RegulatorState.HOLDING, Command.HOLD
        else:
            state, command = RegulatorState.FOLLOWING, Command.FOLLOW
        warning = f'{state}: horizontal thrusters off' if state.stale and state != self.state else None
        self.state = state
        return Decision(command, state, warning=warning)

    def watchdog(self, wall_s: float) -> Decision:
        """A watchdog look at wall time ``wall_s`` [s] (steady clock, under sim time)."""
        silent_s = wall_s - self.odom_wall_s
        if self.feedback is None or silent_s < self.cfg.watchdog_timeout_s:
            self.watchdog_tripped = False
            return Decision(Command.NONE, self.state)
        first = not self.watchdog_tripped
        self.watchdog_tripped = True
        self.state = RegulatorState.WATCHDOG
        publish = first or wall_s - self._watchdog_diag_wall_s >= WATCHDOG_DIAGNOSTICS_S
        if publish:
            self._watchdog_diag_wall_s = wall_s
        error = f'no /odom for {silent_s:.1f} s of wall time: horizontal thrusters off' if first else None
        return Decision(Command.HOVER_ONLY, self.state, error=error, publish_diagnostics=publish)

    def level(self, saturated: bool) -> Level:
        """The diagnostics level: ERROR while the watchdog holds, WARN for a stale input or a
        saturated command, else OK.
        """
        if self.watchdog_tripped:
            return Level.ERROR
        return Level.WARN if self.state.stale or saturated else Level.OK
