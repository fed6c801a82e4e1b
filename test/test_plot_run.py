"""plot_run, one row a case: where it writes (a directory or a missing folder as ``-o``: exit 2, one
line, before the work; ``run_scenario --plot DIR`` too), what it says of a run it cannot judge (a
bag without ``/odom``: valid JSON, not reached; a 3-D bag without ``--scene``: no 2-D clearance),
and a moving obstacle's track and clearance (exact with ``--scene``, from the 5 Hz markers without).
"""

from __future__ import annotations

import json
import types

import numpy as np
import pytest

from uv_common.status import Level, NavState, PlannerStatus
from uv_sim.scene import parse_scene
from uv_sim.tools.bag import BagWriter, TopicQos
from uv_sim.tools.plot_run import main, plot_bag
from uv_sim.tools.run_config import BadInput, check_run_inputs

pytest.importorskip('matplotlib')

MOVING = {'name': 'crossing', 'bounds': {'x_min': -5.0, 'y_min': -15.0, 'x_max': 30.0, 'y_max': 15.0},
          'start': {'x': 0.0, 'y': 0.0}, 'goal': {'x': 25.0, 'y': 0.0},
          'obstacles': [{'type': 'circle', 'center': [12.0, -10.0], 'radius': 1.0, 'motion': {'velocity': [0.0, 1.0]}},
                        {'type': 'polygon', 'points': [[5.0, 4.0], [8.0, 4.0], [8.0, 6.0]]}]}
BOX_3D = {'name': 'box3d', 'bounds': {'x_min': -5.0, 'y_min': -10.0, 'x_max': 30.0, 'y_max': 10.0},
          'start': {'x': 0.0, 'y': 0.0, 'depth': 2.0}, 'goal': {'x': 25.0, 'y': 0.0, 'depth': 2.0},
          'seabed': {'depth': 20.0},
          'obstacles': [{'type': 'box', 'center': [12.0, 0.0, 10.0], 'size': [4.0, 4.0, 4.0]}]}   # 6 m under the path


def write_bag(path, scene_dict: dict, times: np.ndarray, xy: np.ndarray, z: float = 0.0, odom: bool = True,
              reached: bool = True):
    """A bag as vehicle_sim and the planner would record it: /scene/markers (then every 0.2 s while
    obstacles move), /odom along ``xy`` at ``times``, and the planner's status.
    """
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from uv_sim.vehicle_sim_node import VehicleSimNode

    scene = parse_scene(scene_dict)
    w = BagWriter(path, 'mcap')
    for topic, kind in (('/odom', 'nav_msgs/msg/Odometry'), ('/scene/markers', 'visualization_msgs/msg/MarkerArray'),
                        ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')):
        w.add_topic(topic, kind, TopicQos())

    def stamp(t: float) -> Time:
        return Time(sec=int(t), nanosec=int(round((t % 1.0) * 1e9)))

    def markers(t: float, first: bool):
        fake = types.SimpleNamespace(scene=scene, stamp=lambda: stamp(t))
        return VehicleSimNode.scene_markers(fake, scene.at(t), with_seabed=first)

    w.write('/scene/markers', 0, serialize_message(markers(0.0, True)))
    next_markers = 0.2
    for t, (x, y) in zip(times, xy):
        if scene.has_moving and t >= next_markers:
            w.write('/scene/markers', int(t * 1e9), serialize_message(markers(float(t), False)))
            next_markers = t + 0.2
        if odom:
            m = Odometry()
            m.header.stamp, m.header.frame_id = stamp(float(t)), 'map'
            m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = float(x), float(y), z
            m.pose.pose.orientation.w = 1.0
            m.twist.twist.linear.x = 1.0 if t < times[-1] else 0.0
            w.write('/odom', int(t * 1e9), serialize_message(m))
    st = PlannerStatus(level=Level.OK, state=NavState.REACHED if reached else NavState.FOLLOWING,
                       goal_tolerance_m=0.5)
    arr = DiagnosticArray()
    arr.header.stamp = stamp(float(times[-1]))
    arr.status = [DiagnosticStatus(level=bytes([0]), name='planner', message='',
                                   values=[KeyValue(key=k, value=v) for k, v in st.to_key_values()])]
    w.write('/diagnostics', int(times[-1] * 1e9), serialize_message(arr))
    w.close()
    return scene


def straight(n: int = 251, speed: float = 1.0):
    t = np.linspace(0.0, 25.0 / speed, n)
    return t, np.column_stack([t * speed, np.zeros_like(t)])


def run_main(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


# --------------------------------------------------------------------------------------------
# Where it writes: refused before the work, one line, exit 2
# --------------------------------------------------------------------------------------------

OUTPUTS = [
    ('a directory', lambda tmp: tmp / 'pictures', 'is a directory'),
    ('a missing folder', lambda tmp: tmp / 'no' / 'such' / 'run.png', 'does not exist'),
]


@pytest.mark.parametrize('output, what', [r[1:] for r in OUTPUTS], ids=[r[0] for r in OUTPUTS])
def test_plot_run_refuses_an_output_it_cannot_write_before_the_work(tmp_path, capsys, output, what):
    (tmp_path / 'pictures').mkdir()
    out = output(tmp_path)
    code, stdout, stderr = run_main([str(tmp_path / 'no_such_bag'), '-o', str(out)], capsys)   # the bag never read
    assert code == 2 and stdout == '' and len(stderr.strip().splitlines()) == 1
    assert stderr.startswith('plot_run: -o ') and what in stderr, stderr
    assert not (tmp_path / 'pictures.png').exists() and list((tmp_path / 'pictures').iterdir()) == []


@pytest.mark.parametrize('output, what', [r[1:] for r in OUTPUTS], ids=[r[0] for r in OUTPUTS])
def test_run_scenario_refuses_such_a_plot_file(tmp_path, output, what):
    (tmp_path / 'pictures').mkdir()
    with pytest.raises(BadInput, match=what):
        check_run_inputs(10.0, tmp_path / 'bag', output(tmp_path))


# --------------------------------------------------------------------------------------------
# What it says of a run it cannot judge
# --------------------------------------------------------------------------------------------

def test_a_bag_without_odometry_is_not_reached_and_prints_valid_json(tmp_path, capsys):
    t, xy = straight()
    write_bag(tmp_path / 'bag', BOX_3D, t, xy, z=-2.0, odom=False)
    stdout, _ = _print_main([str(tmp_path / 'bag'), '-o', str(tmp_path / 'r.png')], capsys)
    metrics = json.loads(stdout, parse_constant=lambda c: pytest.fail(f'not JSON: {c}'))
    assert metrics['reached_goal'] is False and metrics['min_clearance_m'] is None
    assert metrics['time_to_goal_s'] is None and (tmp_path / 'r.png').exists()


def _print_main(argv, capsys):
    main(argv)
    out = capsys.readouterr()
    return out.out, out.err


def test_a_3d_bag_without_scene_has_no_2d_clearance(tmp_path, caplog):
    t, xy = straight()
    scene = write_bag(tmp_path / 'bag', BOX_3D, t, xy, z=-2.0)           # over the box, 6 m above its top
    m = plot_bag(tmp_path / 'bag', tmp_path / 'r.png')
    assert m['min_clearance_m'] is None and 'pass --scene' in caplog.text   # not the footprint's −2 m
    assert m['reached_goal'] is True
    with_scene = tmp_path / 'box3d.yaml'
    with_scene.write_text(json.dumps(BOX_3D))
    m = plot_bag(tmp_path / 'bag', tmp_path / 'r2.png', with_scene)
    assert m['min_clearance_m'] == pytest.approx(6.0, abs=1e-3) and m['min_clearance_moving_m'] is None
    assert scene.is_3d


# --------------------------------------------------------------------------------------------
# A moving obstacle: its track, and the clearance at the same instant
# --------------------------------------------------------------------------------------------

def test_a_moving_obstacle_track_and_clearance_with_and_without_the_scene(tmp_path):
    from PIL import Image
    t, xy = straight(n=1001)
    write_bag(tmp_path / 'bag', MOVING, t, xy)
    f = tmp_path / 'crossing.yaml'
    f.write_text(json.dumps(MOVING))
    # truth: vehicle (t, 0), circle (12, −10 + t): distance sqrt((t−12)² + (t−10)²) − 1, least at t = 11
    truth = np.sqrt(2.0) - 1.0
    exact = plot_bag(tmp_path / 'bag', tmp_path / 'exact.png', f)
    assert exact['min_clearance_moving_m'] == pytest.approx(truth, abs=1e-3)
    assert exact['min_clearance_static_m'] == pytest.approx(4.0, abs=1e-3)     # under the triangle's edge
    assert exact['min_clearance_m'] == pytest.approx(truth, abs=1e-3)
    markers = plot_bag(tmp_path / 'bag', tmp_path / 'markers.png')            # obstacle up to 0.2 s stale
    assert markers['min_clearance_moving_m'] == pytest.approx(truth, abs=0.2 * 1.0 + 1e-3)
    assert markers['min_clearance_static_m'] == pytest.approx(4.0, abs=1e-3)
    assert Image.open(tmp_path / 'exact.png').size == Image.open(tmp_path / 'markers.png').size == (700, 700)
