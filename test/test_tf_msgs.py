"""tf2_msgs (built by scripts/build_msgs.sh tf2_msgs where no ROS install has it) is the real Jazzy type."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

# RIHS01 hashes of ROS 2 Jazzy's tf2_msgs, as `ros2 topic info -v /tf` prints them on a Jazzy system.
JAZZY_HASHES = {
    'tf2_msgs/msg/TFMessage': 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087',
    'tf2_msgs/msg/TF2Error': 'RIHS01_db2485e7d6a0ec75bf087e058ee45df682acc3a621ca7780503d10aac141809a',
}
MISSING = 'tf2_msgs is not importable: run `make setup` (it calls scripts/build_msgs.sh tf2_msgs)'

if importlib.util.find_spec('tf2_msgs') is None:
    if os.environ.get('CI'):
        raise RuntimeError(MISSING)
    pytest.skip(MISSING, allow_module_level=True)


def _transient_local_qos():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _transform(parent: str, child: str, xyz, xyzw, sec: int, nanosec: int):
    from geometry_msgs.msg import TransformStamped
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    t.header.stamp.sec, t.header.stamp.nanosec = sec, nanosec
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = xyzw
    return t


def test_type_hashes_on_the_wire_are_the_jazzy_ones(ros):
    from tf2_msgs.msg import TF2Error, TFMessage
    node = ros.node('tf_hash_probe')
    topics = {'/test_tf_msgs/tf': TFMessage, '/test_tf_msgs/error': TF2Error}
    for topic, msg_type in topics.items():
        node.create_publisher(msg_type, topic, 1)

    def hashes() -> dict[str, str]:
        out = {}
        for topic in topics:
            infos = node.get_publishers_info_by_topic(topic)
            if infos:
                out[infos[0].topic_type] = str(infos[0].topic_type_hash)
        return out

    assert ros.spin_until(lambda: len(hashes()) == len(topics), timeout_s=5.0)
    assert hashes() == JAZZY_HASHES


def test_definition_hashes_agree_with_an_independent_implementation():
    # rosbags computes RIHS01 from its own copy of the Jazzy message definitions.
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    for name, expected in JAZZY_HASHES.items():
        assert store.hash_rihs01(name) == expected


def test_latched_tfmessage_round_trips_between_two_nodes(ros):
    from tf2_msgs.msg import TFMessage
    topic = '/test_tf_msgs/tf_static'
    sent = TFMessage(transforms=[
        _transform('base_link', 'radar_link', (0.5, 0.0, 0.2), (0.0, 0.0, 0.0, 1.0), 12, 345),
        _transform('base_link', 'sonar_link', (0.3, -0.1, -0.15), (0.0, 0.2588190451, 0.0, 0.9659258263), 12, 345),
    ])
    pub_node = ros.node('tf_static_pub')
    pub_node.create_publisher(TFMessage, topic, _transient_local_qos()).publish(sent)

    # The subscriber joins after the message went out, as tf2 listeners do with /tf_static.
    sub_node = ros.node('tf_static_sub')
    got: list = []
    sub_node.create_subscription(TFMessage, topic, got.append, _transient_local_qos())
    assert ros.spin_until(lambda: bool(got), timeout_s=10.0)
    assert got[0] == sent
    assert [t.child_frame_id for t in got[0].transforms] == ['radar_link', 'sonar_link']
    assert got[0].transforms[1].transform.rotation.y == pytest.approx(0.2588190451)


def test_loads_with_only_the_venv_active():
    import tf2_msgs
    if not Path(tf2_msgs.__file__).resolve().is_relative_to(Path(sys.prefix).resolve()):
        pytest.skip('tf2_msgs comes from a ROS install, not from this venv')
    env = {k: v for k, v in os.environ.items()
           if k not in ('PYTHONPATH', 'LD_LIBRARY_PATH', 'AMENT_PREFIX_PATH', 'CMAKE_PREFIX_PATH',
                        '_ROS_WHEELS_BOOTSTRAP_COMPLETE')}
    code = ('from tf2_msgs.msg import TFMessage\n'
            'from rclpy.type_support import check_for_type_support\n'
            'check_for_type_support(TFMessage)\n'
            'print(TFMessage.__module__)')
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == 'tf2_msgs.msg._tf_message'
