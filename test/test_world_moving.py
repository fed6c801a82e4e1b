"""The simulator's world with moving obstacles: the radar and the sonar see an obstacle where its
motion puts it at the instant of the sweep (every beam of a sweep is cast at the tick's time), and a
collision begins when the geometry at that instant says so.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_common.frames import Mount
from uv_sim.dynamics import VehicleModel, VehicleParams
from uv_sim.radar import Radar, RadarConfig
from uv_sim.scene import parse_scene
from uv_sim.simulator import Output, SimConfig, Simulator
from uv_sim.sonar import Sonar, SonarConfig

TICK_S, HULL_M = 0.02, 0.3
X0, V, R = 12.0, -0.8, 1.0                          # a circle 12 m ahead closing at 0.8 m/s


def simulator(scene: dict, sonar: Sonar | None = None, depth: float = 2.0) -> Simulator:
    model = VehicleModel(VehicleParams())
    model.set_pose_enu(0.0, 0.0, -depth, 0.0)
    cfg = SimConfig(tick_s=TICK_S, substeps=2, command_timeout_s=0.5, vehicle_radius_m=HULL_M,
                    collision_behavior='stop', radar_rate_hz=10.0, sonar_rate_hz=5.0 if sonar is not None else None)
    return Simulator(parse_scene(scene), model, Radar(RadarConfig(beams=360, range_max_m=20.0)), cfg,
                     Mount('base_link', 'radar_link'), sonar, Mount('base_link', 'sonar_link'))


def head_on(**extra) -> dict:
    return {'name': 'head_on', 'bounds': {'x_min': -5.0, 'y_min': -10.0, 'x_max': 20.0, 'y_max': 10.0},
            'start': {'x': 0.0, 'y': 0.0, 'depth': 2.0}, 'goal': {'x': -3.0, 'y': 0.0},
            'obstacles': [{'type': 'circle', 'center': [X0, 0.0], 'radius': R, 'motion': {'velocity': [V, 0.0]}},
                          {'type': 'circle', 'center': [0.0, 6.0], 'radius': 1.0}], **extra}


def test_the_radar_sees_a_moving_obstacle_where_it_is_at_each_sweep():
    sim = simulator(head_on())
    ahead = 180                                                  # beam at 0 rad: angle_min −π, 1° apart
    north = 270
    seen = 0
    while sim.time_s < 8.0:
        step = sim.step(sim.time_s)
        if Output.SCAN in step.due:
            r = sim.radar_ranges()
            x = float(sim.model.pose_enu()[0][0])
            assert r[ahead] == pytest.approx(X0 + V * step.time_s - R - x, abs=1e-9)
            assert r[north] == pytest.approx(6.0 - 1.0, abs=1e-6)            # the static one stays
            seen += 1
    assert seen >= 79                                            # 10 Hz for 8 s


def test_a_collision_begins_when_the_moving_geometry_reaches_the_hull():
    sim = simulator(head_on())
    t_contact = (X0 - R - HULL_M) / -V                            # the gap closes at 0.8 m/s
    steps = []
    while not sim.collided and sim.time_s < 20.0:
        steps.append(sim.step(sim.time_s))
    hit = steps[-1]
    assert hit.collision is not None
    assert hit.time_s - TICK_S < t_contact <= hit.time_s + 1e-9
    assert hit.collision.distance_m == pytest.approx(X0 + V * hit.time_s - R, abs=1e-9)


def test_the_sonar_and_the_3d_radar_see_a_moving_box_where_it_is():
    box = {'type': 'box', 'center': [10.0, 0.0, 5.0], 'size': [2.0, 6.0, 9.0],        # the hull rises: a tall box
           'motion': {'path': [[4.0, 0.0, 5.0]], 'speed': 0.5, 'start_s': 1.0}}
    scene = {'name': 'box', 'bounds': {'x_min': -5.0, 'y_min': -10.0, 'x_max': 20.0, 'y_max': 10.0},
             'start': {'x': 0.0, 'y': 0.0, 'depth': 5.0}, 'goal': {'x': -3.0, 'y': 0.0, 'depth': 5.0},
             'seabed': {'depth': 20.0}, 'obstacles': [box]}
    sonar = Sonar(SonarConfig(h_beams=9, v_beams=5, h_fov_rad=math.radians(40), v_fov_rad=math.radians(20)))
    sim = simulator(scene, sonar, depth=5.0)
    pings = 0
    while sim.time_s < 14.0:
        step = sim.step(sim.time_s)
        face = max(10.0 - 0.5 * max(step.time_s - 1.0, 0.0), 4.0) - 1.0 - float(sim.model.pose_enu()[0][0])
        if Output.SONAR in step.due:
            pts = sim.sonar_points()
            front = pts[np.abs(pts[:, 1]) < 2.5]
            assert len(front) > 0
            np.testing.assert_allclose(front[:, 0], face, atol=1e-4)       # the face where it is now
            pings += 1
        if Output.SCAN in step.due:
            assert sim.radar_ranges()[180] == pytest.approx(face, abs=1e-6)
    assert pings >= 69                                           # 5 Hz for 14 s


def test_a_shipped_scene_head_on_the_radar_sees_it_closing():
    from pathlib import Path

    from uv_sim.scene import load_scene
    scene = load_scene(Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'moving' / 'head_on.yaml')
    model = VehicleModel(VehicleParams())
    model.set_pose_enu(0.0, 0.0, -2.0, 0.0)
    cfg = SimConfig(tick_s=TICK_S, substeps=2, command_timeout_s=0.5, vehicle_radius_m=HULL_M,
                    collision_behavior='stop', radar_rate_hz=10.0)
    sim = Simulator(scene, model, Radar(RadarConfig(beams=360, range_max_m=50.0)), cfg,
                    Mount('base_link', 'radar_link'))
    c = scene.obstacles[0]
    x0, r, vx = c['center'][0], c['radius'], c['motion']['velocity'][0]
    ranges = []
    while sim.time_s < 20.0:
        step = sim.step(sim.time_s)
        if Output.SCAN in step.due:
            x = float(sim.model.pose_enu()[0][0])
            ranges.append((sim.radar_ranges()[180], x0 + vx * step.time_s - r - x))
    got, truth = np.array(ranges).T
    np.testing.assert_allclose(got, truth, atol=1e-9)
    assert truth[-1] < truth[0] - 10.0                         # it did close in


def test_scene_markers_follow_the_moving_obstacles_at_5_hz(ros, tmp_path):
    import yaml
    from conftest import CONFIG
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import MarkerArray

    from uv_common.ros import LATCHED
    from uv_sim.vehicle_sim_node import VehicleSimNode
    scene = tmp_path / 'head_on.yaml'
    scene.write_text(yaml.safe_dump(head_on()))
    over = [Parameter('scene_file', value=str(scene)), Parameter('publish_clock', value=True),
            Parameter('real_time_factor', value=1.0)]
    ros.add(VehicleSimNode(context=ros.context, parameter_overrides=over,
                           cli_args=['--ros-args', '--params-file', str(CONFIG / 'vehicle_sim.yaml')]))
    got = []
    ros.node('probe').create_subscription(MarkerArray, '/scene/markers', got.append, LATCHED)
    assert ros.spin_until(lambda: len(got) >= 12, 20.0)
    stamps = []
    for arr in got[1:]:                                       # the first may be the latched one of t = 0
        m = {(k.ns, k.id): k for k in arr.markers}
        t = m['obstacles', 0].header.stamp.sec + m['obstacles', 0].header.stamp.nanosec * 1e-9
        assert m['obstacles', 0].pose.position.x == pytest.approx(X0 + V * t, abs=1e-6)    # where it is then
        assert (m['obstacles', 1].pose.position.x, m['obstacles', 1].pose.position.y) == (0.0, 6.0)
        assert m['obstacles', 0].header.frame_id == 'map' and {'start', 'goal'} <= {k.ns for k in arr.markers}
        stamps.append(t)
    gaps = np.diff(stamps)
    assert np.all(gaps > 0.0) and np.median(gaps) <= 0.2 + TICK_S + 1e-6       # at least 5 Hz of sim time
