"""The simulator's behaviour without ROS: command timeout, collision where the geometry says,
``stop`` holding the vehicle, the sensors' schedule, following the node clock, the status.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_common.frames import Mount
from uv_common.status import Level
from uv_sim.dynamics import VehicleModel, VehicleParams
from uv_sim.radar import Radar, RadarConfig
from uv_sim.scene import parse_scene
from uv_sim.simulator import DIAGNOSTICS_PERIOD_S, Output, SimConfig, Simulator

WALL_X, THICKNESS, RADIUS = 1.0, 0.1, 0.3
FACE_X = WALL_X - THICKNESS / 2                 # the wall's west face [m]
TICK_S = 0.02


def simulator(behaviour: str = 'stop', **cfg) -> Simulator:
    scene = parse_scene({
        'name': 'wall_ahead', 'bounds': {'x_min': -5.0, 'y_min': -5.0, 'x_max': 5.0, 'y_max': 5.0},
        'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0, 'depth': 2.0}, 'goal': {'x': -3.0, 'y': 0.0},
        'obstacles': [{'type': 'polyline', 'points': [[WALL_X, -3.0], [WALL_X, 3.0]], 'thickness': THICKNESS}]})
    model = VehicleModel(VehicleParams())
    model.set_pose_enu(0.0, 0.0, -2.0, 0.0)
    kw = dict(tick_s=TICK_S, substeps=2, command_timeout_s=0.5, vehicle_radius_m=RADIUS,
              collision_behavior=behaviour, radar_rate_hz=10.0)
    kw.update(cfg)
    return Simulator(scene, model, Radar(RadarConfig(beams=36)), SimConfig(**kw), Mount('base_link', 'radar_link'))


def run(sim: Simulator, seconds: float) -> list:
    return [sim.step(sim.time_s) for _ in range(int(round(seconds / TICK_S)))]


def test_a_command_applies_until_the_timeout_then_zero():
    sim = simulator()
    sim.command(np.array([800.0, 0.0, 800.0]), 0.0)
    applied = []
    for _ in range(50):
        now = sim.time_s
        applied.append((now, sim.step(now).command_rpm))
    for now, rpm in applied:
        np.testing.assert_array_equal(rpm, [800.0, 0.0, 800.0] if now <= 0.5 else [0.0, 0.0, 0.0])
    assert applied[24][0] < 0.5 < applied[26][0] and sim.time_s == pytest.approx(1.0)


@pytest.mark.parametrize('behaviour', ['stop', 'continue'])
def test_collision_is_flagged_on_the_first_tick_inside_the_hull_radius(behaviour):
    sim = simulator(behaviour, command_timeout_s=60.0)
    sim.command(np.array([2500.0, 0.0, 2500.0]), 0.0)
    steps = run(sim, 6.0)
    hits = [i for i, s in enumerate(steps) if s.collision is not None]
    assert len(hits) == 1                                   # begins once
    i = hits[0]
    assert steps[i].pose[0] > FACE_X - RADIUS >= steps[i - 1].pose[0]       # geometry: the face minus the radius
    assert steps[i].collision.distance_m == pytest.approx(FACE_X - steps[i].pose[0], abs=1e-9)
    assert sim.collided and sim.status(np.zeros(3)).level is Level.ERROR
    after = steps[i:]
    if behaviour == 'stop':
        assert steps[i].twist == (0.0,) * 6
        assert all(s.pose[0] == steps[i].pose[0] for s in after)            # held there
    else:
        assert after[-1].pose[0] > steps[i].pose[0] + 0.5                   # no contact model


def test_the_sensors_schedule():
    sim = simulator(sonar_rate_hz=5.0, altimeter_rate_hz=4.0)      # no sonar object: no sonar pings
    steps = run(sim, 1.98)                                  # ticks ending at 0.02 ... 1.98 s
    count = {k: sum(k in s.due for s in steps) for k in Output}
    assert count == {Output.SCAN: 20, Output.SONAR: 0, Output.ALTITUDE: 8,
                     Output.DIAGNOSTICS: int(2.0 / DIAGNOSTICS_PERIOD_S)}
    assert Output.SCAN in steps[0].due and Output.DIAGNOSTICS in steps[0].due


def test_following_the_node_clock_starts_at_its_first_tick():
    sim = simulator(owns_time=False)
    first = sim.step(100.0)
    assert first.time_s == pytest.approx(100.0 + TICK_S) and Output.SCAN in first.due
    second = sim.step(100.02)
    assert Output.SCAN not in second.due


def test_status_saturation_and_time():
    sim = simulator()
    run(sim, 0.1)
    st = sim.status(np.array([3000.0, 0.0, 0.0]), callback_errors=2)
    assert st.saturated and st.level is Level.WARN and st.message == 'thruster command saturated'
    assert st.callback_errors == 2 and st.sim_time_s == pytest.approx(0.1) and not st.collision
    assert sim.status(np.zeros(3)).level is Level.OK


def test_the_level_radar_sees_the_wall_ahead():
    sim = simulator()
    r = sim.radar_ranges()
    ahead = int(np.argmin(np.abs(sim.radar.body_angles_rad)))
    assert r[ahead] == pytest.approx(FACE_X, abs=1e-9)
    assert math.isinf(r[int(np.argmin(np.abs(sim.radar.body_angles_rad - math.pi / 2)))])
