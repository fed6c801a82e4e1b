"""rosbag2 bags: round trip in both storages, an independent MCAP reader, metadata, SIGINT while
recording, replay into fresh planning nodes, and the picture."""

import signal
import subprocess

import numpy as np
import pytest
import yaml
from conftest import SCENES

from uv_sim.tools.bag import BagWriter, deserialize, read_messages, read_topics
from uv_sim.tools.runner import run_scenario


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A closed-loop run of fig3d recorded into an MCAP bag."""
    bag = tmp_path_factory.mktemp('bags') / 'fig3d'
    # With the tracker on (the default): the replayed mapper rebuilds the same tracks from the stamps.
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
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    from test_bag_recovery import tool, tool_env
    bag = tmp_path / 'sig'
    proc = subprocess.Popen(tool('bag_record_node') + ['--ros-args', '-p', f'output:={bag}', '-p',
                                                       'topics:=[/probe]', '-p', 'discovery_period_s:=0.05'],
                            env=tool_env())
    try:
        node = ros.node('talker')
        # Reliable and keeping all 50: none is overwritten before the recorder acknowledged it.
        pub = node.create_publisher(Float64MultiArray, '/probe', QoSProfile(
            depth=50, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE))
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 30)
        for i in range(50):
            pub.publish(Float64MultiArray(data=[float(i)]))
        assert pub.wait_for_all_acked(Duration(seconds=20))     # bounded: False after 20 s
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    values = [deserialize(m).data[0] for m in read_messages(bag, ['/probe'])]
    assert values == [float(i) for i in range(50)]


def test_replay_into_fresh_mapper_and_planner_reproduces_the_plans(recorded):
    from uv_sim.tools.replay import replay_planning
    bag, _ = recorded
    report = replay_planning(bag, timeout_s=300.0)
    print(report.summary())
    assert report.costmaps_recorded > 50 and report.plans_recorded >= 2
    assert report.live_diagnostics > 0 and report.scans_in_bag > 100
    # The live mapper's record of what it integrated is in the bag, and the replay, fed straight
    # from the bag, integrated every one of those scans: it loses none itself.
    assert report.live_record and report.live_integrated > 100 and report.replay_missed == 0
    if report.inputs_complete:
        # Every recorded costmap, stamp for stamp and cell for cell ...
        assert report.costmaps_equal == report.costmaps_recorded, report.differing_costmaps[:5]
        # ... and the same plans in the same order (the replay may add the plans of scans
        # recorded after the recording's last /plan).
        assert report.plans_equal == report.plans_recorded <= report.plans_replayed, report.first_plan_difference
    else:
        # The recorder missed scans the live mapper integrated: the report names them, and
        # everything before the first still came back.
        assert report.recorder_missed and report.explanation()
        if report.first_difference_s is not None:
            assert report.first_difference_s >= report.first_gap_s, report.summary()


def test_replay_skips_the_scans_the_live_mapper_did_not_integrate(recorded, tmp_path):
    """A scan in the bag that the live mapper never integrated (as when it falls behind) is left out
    of the replay too, which stays exact; the report counts it."""
    from uv_sim.tools.replay import replay_planning
    bag, _ = recorded
    topics = read_topics(bag)
    out = tmp_path / 'extra'
    w = BagWriter(out, 'mcap')
    for topic, (msgtype, qos) in topics.items():
        w.add_topic(topic, msgtype, qos)
    extra_done = False
    for m in read_messages(bag):
        w.write(m.topic, m.stamp_ns, m.data)
        if m.topic == '/scan' and not extra_done and m.stamp_ns > 5_000_000_000:
            from uv_sim.tools.bag import typestore
            scan = deserialize(m)
            scan.header.stamp.nanosec += 1_000_000          # 1 ms later, a wall all round 1 m away
            scan.ranges = np.full_like(scan.ranges, 1.0)
            w.write(m.topic, m.stamp_ns, bytes(typestore().serialize_cdr(scan, m.msgtype)))
            extra_done = True
    w.close()
    report = replay_planning(out, timeout_s=300.0)
    assert extra_done and len(report.live_skipped) == 1 and report.scans_in_bag == report.live_integrated + 1
    assert report.replay_missed == 0
    if report.inputs_complete:
        assert report.costmaps_equal == report.costmaps_recorded, report.differing_costmaps[:5]
        assert report.plans_equal == report.plans_recorded, report.first_plan_difference


def test_live_scan_gaps_name_the_window_of_the_missed_scans():
    from uv_sim.tools.replay import live_scan_gaps
    stamps = [0.1 * i for i in range(1, 51)]               # 10 Hz for 5 s
    ok = [(1.0, 10, 0), (2.0, 20, 0), (3.0, 30, 0)]
    assert live_scan_gaps(stamps, ok) == []
    assert live_scan_gaps(stamps, [(1.0, 6, 20 - 20), (2.0, 20, 0)]) == []   # 4 were only pending
    assert live_scan_gaps(stamps, [(1.0, 6, 0)]) == []      # the last: COUNT_LAG_S of scans may pend
    # Three scans lost between the diagnostics at 2 s and 3 s, one of them counted as dropped.
    gaps = live_scan_gaps(stamps, [(1.0, 10, 0), (2.0, 20, 0), (3.0, 27, 1), (4.0, 37, 1)])
    assert [(g.after_s, g.until_s, g.missing, g.dropped) for g in gaps] == [(2.0, 3.0, 3, 1)]
    # The bag lacks scans the live mapper had: the recorder missed them.
    gaps = live_scan_gaps(stamps[:15] + stamps[17:], [(1.0, 10, 0), (2.0, 20, 0)])
    assert [(g.after_s, g.until_s, g.missing) for g in gaps] == [(1.0, 2.0, -2)]


def test_picture_of_a_recorded_run(recorded, tmp_path):
    from PIL import Image

    from uv_sim.tools.plot_run import plot_bag
    bag, result = recorded
    out = tmp_path / 'run.png'
    metrics = plot_bag(bag, out)                                 # geometry from /scene/markers
    assert Image.open(out).size == (700, 700)
    assert metrics['reached_goal'] and not metrics['collision']
    assert metrics['min_clearance_m'] == pytest.approx(result.min_clearance_m, abs=1e-3)
    assert metrics['path_length_m'] == pytest.approx(result.path_length_m, abs=1e-3)
    assert set(metrics) >= {'scene', 'time_to_goal_s', 'sim_time_s', 'replans', 'planning_ms'}


def test_replay_of_a_3d_bag_rebuilds_the_voxel_maps_and_plans(tmp_path):
    """A 3-D run (wall_over, in one process) recorded, then its /sonar/points, /odom, /goal_pose
    and /tf_static replayed into a fresh 3-D mapper and planner: every recorded /voxel_map comes
    back stamp for stamp and point for point, and the plans in the same order up to the first one
    the control loop forced (the dynamic window found no admissible rollout, or the depth fell
    behind: those come from the control timer, as in 2-D, and are not a function of the stamps)."""
    from conftest import CONFIG

    from uv_sim.tools.replay import replay_planning
    scene, bag = SCENES / '3d' / 'wall_over.yaml', tmp_path / 'bag3d'
    result = run_scenario(scene, params_dir=CONFIG / '3d', timeout_s=120.0, bag_dir=bag)
    assert result.reached_goal and not result.collision, result.to_json()
    report = replay_planning(bag, rate=2.0, timeout_s=300.0, scene_file=scene, params_dir=CONFIG / '3d')
    print(report.summary())
    assert report.map_topic == '/voxel_map' and report.costmaps_recorded > 50 and report.plans_recorded >= 2
    assert report.live_record and report.replay_missed == 0     # exactly the clouds the live mapper integrated
    if report.inputs_complete:
        assert report.costmaps_equal == report.costmaps_recorded, report.differing_costmaps[:5]
        assert report.plans_equal >= 2, report.first_plan_difference
    else:
        assert report.explanation()
        if report.replay_missed == 0 and report.first_difference_s is not None:
            first_gap = report.first_gap_s if report.first_gap_s is not None else -1.0
            assert report.first_difference_s >= first_gap, report.summary()
