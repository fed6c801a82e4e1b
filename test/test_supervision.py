"""The regulator's supervision without ROS: each transition against the timeouts, the watchdog
tripping and clearing, the diagnostics level and what gets logged.
"""

from __future__ import annotations

import pytest

from uv_common.status import Level, RegulatorState
from uv_control.supervision import WATCHDOG_DIAGNOSTICS_S, Command, SupervisionConfig, Supervisor

CFG = SupervisionConfig(odom_timeout_s=0.5, plan_timeout_s=1.0, watchdog_timeout_s=0.3)
PATH = object()        # the supervisor never looks inside a path
FB = object()


def fed(t_s: float = 10.0, wall_s: float = 100.0, path=PATH) -> Supervisor:
    """A supervisor with odometry and a plan at node time ``t_s``, wall time ``wall_s``."""
    s = Supervisor(CFG)
    s.odometry(FB, t_s, wall_s)
    s.plan(path, t_s)
    return s


def test_the_defaults_are_the_nodes_parameter_defaults():
    from uv_control.regulator_node import PARAMS
    rows = {p.name: p for p in PARAMS}
    cfg = SupervisionConfig()
    for name in ('odom_timeout_s', 'plan_timeout_s', 'watchdog_timeout_s', 'stale_stop_all'):
        assert rows[name].default == getattr(cfg, name)


def test_waiting_until_the_first_odometry_with_the_horizontal_thrusters_off():
    s = Supervisor(CFG)
    assert s.state is RegulatorState.WAITING
    d = s.tick(0.0)
    assert (d.command, d.state, d.warning) == (Command.HOVER_ONLY, RegulatorState.WAITING, None)
    s.plan(PATH, 0.0)
    assert s.tick(0.1).command is Command.HOVER_ONLY            # a plan alone is not enough
    assert s.level(saturated=False) is Level.OK


def test_following_then_holding_on_an_empty_plan():
    s = fed()
    assert s.tick(10.05).command is Command.FOLLOW and s.state is RegulatorState.FOLLOWING
    s.plan(None, 10.1)
    d = s.tick(10.15)
    assert (d.command, d.state) == (Command.HOLD, RegulatorState.HOLDING)
    assert s.level(saturated=False) is Level.OK and s.level(saturated=True) is Level.WARN


def test_odometry_goes_stale_just_after_odom_timeout():
    s = fed(t_s=10.0)
    s.plan(PATH, 10.4)
    assert s.tick(10.0 + CFG.odom_timeout_s).command is Command.FOLLOW      # at the timeout: still fresh
    d = s.tick(10.0 + CFG.odom_timeout_s + 1e-6)
    assert (d.command, d.state) == (Command.HOVER_ONLY, RegulatorState.STALE_ODOMETRY)
    assert d.warning == 'stale odometry: horizontal thrusters off'
    assert s.tick(10.6).warning is None                        # said once per entry into the state
    assert s.level(saturated=False) is Level.WARN
    s.odometry(FB, 10.7, 100.7)
    s.plan(PATH, 10.7)
    assert s.tick(10.71).command is Command.FOLLOW             # fresh again: back to following


def test_stale_odometry_holds_even_with_an_empty_plan():
    s = fed(path=None)
    assert s.tick(10.6).state is RegulatorState.STALE_ODOMETRY


def test_the_plan_goes_stale_after_plan_timeout_only_while_there_is_a_path():
    s = fed(t_s=10.0)
    for k in range(1, 21):                                      # odometry keeps coming, plans do not
        s.odometry(FB, 10.0 + 0.1 * k, 100.0 + 0.1 * k)
    assert s.tick(10.0 + CFG.plan_timeout_s).command is Command.FOLLOW
    d = s.tick(10.0 + CFG.plan_timeout_s + 1e-6)
    assert (d.command, d.state) == (Command.HOVER_ONLY, RegulatorState.STALE_PLAN)
    assert d.warning == 'stale plan: horizontal thrusters off'
    held = fed(t_s=10.0, path=None)                             # an empty plan is kept for good
    held.odometry(FB, 15.0, 105.0)
    assert held.tick(15.0).command is Command.HOLD


def test_stale_plan_then_stale_odometry_warns_for_each():
    s = fed(t_s=10.0)
    s.odometry(FB, 11.2, 101.2)
    assert s.tick(11.2).state is RegulatorState.STALE_PLAN
    d = s.tick(11.8)
    assert d.state is RegulatorState.STALE_ODOMETRY and d.warning is not None


def test_the_watchdog_trips_after_watchdog_timeout_of_wall_time_and_clears_on_odometry():
    s = fed(t_s=10.0, wall_s=0.0)
    assert s.tick(10.05).command is Command.FOLLOW
    quiet = s.watchdog(CFG.watchdog_timeout_s - 1e-6)
    assert quiet.command is Command.NONE and not s.watchdog_tripped
    d = s.watchdog(CFG.watchdog_timeout_s)
    assert (d.command, d.state) == (Command.HOVER_ONLY, RegulatorState.WATCHDOG)
    assert d.error == 'no /odom for 0.3 s of wall time: horizontal thrusters off' and d.publish_diagnostics
    assert s.level(saturated=False) is Level.ERROR
    # Still silent: the thrusters stay off, no second error, diagnostics once a wall second.
    again = s.watchdog(0.5)
    assert again.command is Command.HOVER_ONLY and again.error is None and not again.publish_diagnostics
    assert s.watchdog(0.3 + WATCHDOG_DIAGNOSTICS_S).publish_diagnostics
    # A control tick while it holds gives no command of its own.
    t = s.tick(10.1)
    assert t.command is Command.NONE and t.state is RegulatorState.WATCHDOG
    # /odom again clears it; the next tick decides afresh.
    s.odometry(FB, 10.2, 1.5)
    assert not s.watchdog_tripped and s.level(saturated=False) is Level.WARN     # still "stale" until the tick
    assert s.watchdog(1.6).command is Command.NONE
    assert s.tick(10.25).state is RegulatorState.FOLLOWING


def test_the_watchdog_needs_odometry_to_have_come_once():
    s = Supervisor(CFG)
    assert s.watchdog(1e6).command is Command.NONE and not s.watchdog_tripped


@pytest.mark.parametrize('state, stale', [(RegulatorState.WAITING, False), (RegulatorState.HOLDING, False),
                                          (RegulatorState.FOLLOWING, False), (RegulatorState.STALE_PLAN, True),
                                          (RegulatorState.STALE_ODOMETRY, True), (RegulatorState.WATCHDOG, True)])
def test_stale_states(state, stale):
    assert state.stale is stale
