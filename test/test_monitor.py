"""The scenario monitor reads the nodes' statuses as their typed classes (no DDS: messages handed in)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from conftest import SCENES

from uv_common.status import Level, NavState, PlannerStatus, SimulatorStatus


class FakeNode:
    """What the monitor uses of a node: publishers, subscriptions, a logger that records."""

    def __init__(self) -> None:
        self.warnings: list[str] = []

    def create_publisher(self, *args, **kwargs):
        return SimpleNamespace(publish=lambda msg: None)

    def create_subscription(self, *args, **kwargs):
        return None

    def get_logger(self):
        return SimpleNamespace(warning=lambda text, **kw: self.warnings.append(text))


def status(cls, st, name=None):
    """A DiagnosticStatus-like object of a typed status (what a subscriber receives)."""
    kv = [SimpleNamespace(key=k, value=v) for k, v in st.to_key_values()]
    return SimpleNamespace(name=name or cls.NODE, level=bytes([int(st.level)]), message=st.message, values=kv)


def diagnostics(*statuses):
    return SimpleNamespace(status=list(statuses))


@pytest.fixture
def monitor():
    from uv_sim.scene import load_scene
    from uv_sim.tools.monitor import Monitor
    return Monitor(FakeNode(), load_scene(SCENES / 'fig3a.yaml'))


def test_planner_status_sets_tolerance_replans_and_reached(monitor):
    monitor.t = 12.5
    monitor.on_diagnostics(diagnostics(status(PlannerStatus, PlannerStatus(
        state=NavState.FOLLOWING, goal_tolerance_m=0.7, replans=3, planning_ms_median=4.0, planning_ms_max=9.5))))
    assert monitor.tol == 0.7 and monitor.planner_has_goal and monitor.result.replans == 3
    assert monitor.result.planning_ms == {'median': 4.0, 'max': 9.5} and not monitor.result.reached_goal
    monitor.on_diagnostics(diagnostics(status(PlannerStatus, PlannerStatus(state=NavState.REACHED,
                                                                          result='reached'))))
    assert monitor.result.reached_goal and monitor.result.time_to_goal_s == 12.5


def test_a_failed_planner_gives_its_result_as_the_failure(monitor):
    monitor.on_diagnostics(diagnostics(status(PlannerStatus, PlannerStatus(
        level=Level.ERROR, state=NavState.FAILED, result='goal_in_obstacle'))))
    assert monitor.failure == 'goal_in_obstacle'


def test_the_simulators_collision_flag(monitor):
    monitor.on_diagnostics(diagnostics(status(SimulatorStatus, SimulatorStatus(collision=False))))
    assert not monitor.result.collision
    monitor.on_diagnostics(diagnostics(status(SimulatorStatus, SimulatorStatus(level=Level.ERROR, collision=True))))
    assert monitor.result.collision and monitor.end_reason(100.0) == 'collision'


def test_a_status_that_does_not_parse_is_dropped_counted_and_warned_of(monitor):
    bad = status(SimulatorStatus, SimulatorStatus())
    bad.values = [SimpleNamespace(key='collision', value='maybe')]
    worse = status(PlannerStatus, PlannerStatus())
    worse.values = [SimpleNamespace(key='state', value='dancing')]
    monitor.on_diagnostics(diagnostics(bad, worse))
    assert monitor.dropped_statuses == 2 and not monitor.result.collision and not monitor.planner_has_goal
    assert len(monitor.node.warnings) == 2 and "'collision'" in monitor.node.warnings[0]


def test_other_nodes_statuses_are_not_read(monitor):
    other = status(SimulatorStatus, SimulatorStatus(collision=True), name='another_sim')
    monitor.on_diagnostics(diagnostics(other))
    assert not monitor.result.collision and monitor.dropped_statuses == 0
