"""rosbag2 bags: round trip in both storages, an independent MCAP reader, metadata, SIGINT while
recording, replay into fresh planning nodes, and the picture."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import SCENES
from rclpy.parameter import Parameter

from uv_sim.bag import BagWriter, deserialize, read_messages, read_topics
from uv_sim.scenario import run_scenario


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A closed-loop run of fig3d recorded into an MCAP bag."""
    bag = tmp_path_factory.mktemp('bags') / 'fig3d'
    result = run_scenario(SCENES / 'fig3d.yaml', timeout_s=200.0, bag_dir=bag)
    assert result.reached_goal
    return bag, result


def test_round_trip_in_both_storages(recorded, tmp_path):
    bag, _ = recorded
    original = list(read_messages(bag))
    topics = read_topics(bag)
    assert {'/odom', '/scan', '/plan', '/costmap', '/local_plan', '/thrusters/rpm', '/clock'} <= set(topics)
    for storage in ('sqlite3', 'mcap'):
        out = tmp_path / storage
        w = BagWriter(out, storage)
        for topic, (msgtype, qos) in topics.items():
            w.add_topic(topic, msgtype, qos)
        for m in original:
            w.write(m.topic, m.stamp_ns, m.data)
        w.close()
        back = list(read_messages(out))
        assert back == original                                 # every message, byte for byte
        assert read_topics(out) == topics                       # types and QoS too


def test_mcap_decodes_independently_and_metadata_is_jazzy_shaped(recorded):
    from mcap_ros2.reader import read_ros2_messages
    bag, _ = recorded
    mcap_file = next(bag.glob('*.mcap'))
    odom = [m.ros_msg for m in read_ros2_messages(str(mcap_file), topics=['/odom'])]
    ours = [deserialize(m) for m in read_messages(bag, ['/odom'])]
    assert len(odom) == len(ours) > 100
    assert odom[-1].pose.pose.position.x == pytest.approx(ours[-1].pose.pose.position.x)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    for key in ('duration', 'starting_time', 'message_count', 'topics_with_message_count',
                'relative_file_paths', 'files', 'compression_format', 'compression_mode'):
        assert key in meta
    by_topic = {t['topic_metadata']['name']: t['topic_metadata'] for t in meta['topics_with_message_count']}
    assert by_topic['/costmap']['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert by_topic['/scan']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert by_topic['/odom']['type'] == 'nav_msgs/msg/Odometry'


def test_sigint_mid_record_keeps_every_message(ros, tmp_path):
    from std_msgs.msg import Float64MultiArray

    from uv_sim.ros_common import RELIABLE_10
    bag = tmp_path / 'sig'
    exe = Path(sys.executable).parent / 'bag_record'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-c', 'from uv_sim.bag_record_node import main; main()']
    proc = subprocess.Popen(cmd + ['--ros-args', '-p', f'output:={bag}', '-p', 'topics:=[/probe]',
                                   '-p', 'discovery_period_s:=0.05'], env=dict(os.environ))
    try:
        node = ros.node('talker')
        pub = node.create_publisher(Float64MultiArray, '/probe', RELIABLE_10)
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 20)
        for i in range(50):
            pub.publish(Float64MultiArray(data=[float(i)]))
            ros.executor.spin_once(timeout_sec=0.001)
        assert ros.spin_until(lambda: pub.wait_for_all_acked(), 10) if hasattr(pub, 'wait_for_all_acked') else True
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    values = [deserialize(m).data[0] for m in read_messages(bag, ['/probe'])]
    assert values == [float(i) for i in range(50)]


def path_points(msg):
    return np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]).reshape(-1, 2)


def test_replay_into_fresh_mapper_and_planner_reproduces_the_plans(recorded, ros):
    from nav_msgs.msg import OccupancyGrid
    from nav_msgs.msg import Path as PathMsg

    from uv_planning.mapper_node import MapperNode
    from uv_planning.planner_node import PlannerNode
    from uv_sim.bag_play_node import BagPlayNode
    from uv_sim.ros_common import LATCHED
    bag, _ = recorded
    recorded_plans = [path_points(deserialize(m)) for m in read_messages(bag, ['/plan'])]
    sim_time = [Parameter('use_sim_time', value=True)]
    ros.add(MapperNode(context=ros.context, parameter_overrides=sim_time))
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=sim_time))
    probe = ros.node('probe')
    replayed = []
    probe.create_subscription(PathMsg, '/plan', lambda m: replayed.append(path_points(m)), LATCHED)
    maps = {}
    probe.create_subscription(OccupancyGrid, '/costmap', lambda m: maps.setdefault(
        (m.header.stamp.sec, m.header.stamp.nanosec), bytes(np.asarray(m.data, np.int8))), 1000)
    assert ros.spin_until(lambda: planner.count_publishers('/costmap') > 0, 5)
    play = ros.add(BagPlayNode(context=ros.context, parameter_overrides=[
        Parameter('bag', value=str(bag)), Parameter('clock', value=True), Parameter('rate', value=2.0),
        Parameter('topics', value=['/scan', '/odom', '/goal_pose'])]))
    assert ros.spin_until(lambda: play.done, 120)
    ros.spin_until(lambda: planner.reached, 5)
    # The mapper rebuilds every recorded costmap, stamp for stamp and cell for cell ...
    recorded_maps = [deserialize(m) for m in read_messages(bag, ['/costmap'])]
    assert len(recorded_maps) > 50
    for m in recorded_maps:
        key = (m.header.stamp.sec, m.header.stamp.nanosec)
        assert maps.get(key) == bytes(np.asarray(m.data, np.int8)), f'costmap at {key}'
    # ... and the planner makes the same plans in the same order (the replay may add the plans of
    # scans recorded after the recording's last /plan).
    print(f'{len(recorded_maps)} costmaps, {len(recorded_plans)} recorded plans, {len(replayed)} replayed')
    assert len(recorded_plans) >= 2
    assert len(replayed) >= len(recorded_plans), (len(replayed), len(recorded_plans))
    for k, (rec, rep) in enumerate(zip(recorded_plans, replayed)):
        assert rec.shape == rep.shape and np.array_equal(rec, rep), f'plan {k} of {len(recorded_plans)} differs'


def test_picture_of_a_recorded_run(recorded, tmp_path):
    from PIL import Image

    from uv_sim.plot_run import plot_bag
    bag, result = recorded
    out = tmp_path / 'run.png'
    metrics = plot_bag(bag, out)                                 # geometry from /scene/markers
    assert Image.open(out).size == (700, 700)
    assert metrics['reached_goal'] and not metrics['collision']
    assert metrics['min_clearance_m'] == pytest.approx(result.min_clearance_m, abs=1e-3)
    assert metrics['path_length_m'] == pytest.approx(result.path_length_m, abs=1e-3)
    assert set(metrics) >= {'scene', 'time_to_goal_s', 'sim_time_s', 'replans', 'planning_ms'}
