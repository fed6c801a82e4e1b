"""The adapter around rclpy's private API (:mod:`uv_common.rclpy_take`): an rclpy that changes what
it uses fails here by name, and the public fallback gives the same messages."""

from __future__ import annotations

import pytest

from uv_common import rclpy_take


@pytest.fixture
def fresh_check():
    rclpy_take.private_api_problem.cache_clear()
    yield
    rclpy_take.private_api_problem.cache_clear()


def test_the_installed_rclpy_is_the_one_the_adapter_was_written_for(fresh_check):
    version = rclpy_take.rclpy_version()
    assert version is not None and version[:2] in rclpy_take.SUPPORTED, (
        f'rclpy {version}: check uv_common/rclpy_take.py against it, then add it to SUPPORTED')
    assert rclpy_take.private_api_problem() is None


@pytest.mark.parametrize('dotted', rclpy_take.PRIVATE_NAMES)
def test_every_private_name_used_is_there(dotted):
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    obj = _rclpy
    for part in dotted.split('.'):
        assert hasattr(obj, part), f'rclpy_implementation.{dotted} is gone ({part}): see uv_common/rclpy_take.py'
        obj = getattr(obj, part)
    assert callable(obj), dotted


def test_the_version_check_and_the_name_check():
    from uv_common.library_versions import first_missing, unsupported
    assert unsupported('lib', (7, 1, 5), ((7, 1),)) is None
    assert unsupported('lib', (7, 2, 0), ((7, 1),)) == 'lib 7.2.0 is not one of 7.1.x'
    assert unsupported('lib', None, ((7, 1), (7, 2))) == 'lib unknown is not one of 7.1.x, 7.2.x'
    assert first_missing(rclpy_take, ('PrivateTake.take_all', 'PrivateTake.gone')) == 'PrivateTake.gone'


def _publish(ros, topic: str, values: list[float], take_source) -> list:
    from std_msgs.msg import Float64MultiArray

    from uv_common.ros import RELIABLE_10
    pub = ros.node('writer').create_publisher(Float64MultiArray, topic, RELIABLE_10)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1, 10)
    for v in values:
        pub.publish(Float64MultiArray(data=[v]))
    got: list = []
    assert ros.spin_until(lambda: got.extend(take_source()) or len(got) >= len(values), 10)
    return got


@pytest.mark.parametrize('raw', [False, True])
def test_private_take_gives_every_message_in_order(ros, raw):
    from rclpy.qos import QoSProfile
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    node = ros.node('reader')
    take = rclpy_take.PrivateTake(node, Float64MultiArray, '/take_test', QoSProfile(depth=50))
    got = _publish(ros, '/take_test', [1.0, 2.0, 3.0], lambda: take.take_all(raw))
    if raw:
        assert all(isinstance(m, bytes) for m in got)
        got = [deserialize_message(m, Float64MultiArray) for m in got]
    assert [m.data[0] for m in got] == [1.0, 2.0, 3.0]
    assert take.take_all(raw) == []
    take.destroy()
    take.destroy()


def test_the_fallback_gives_the_same_messages(ros):
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64MultiArray
    node = ros.node('reader')
    take = rclpy_take.CallbackTake(node, Float64MultiArray, '/take_test_cb', QoSProfile(depth=50), raw=False)
    got = _publish(ros, '/take_test_cb', [1.0, 2.0, 3.0], lambda: take.take_all(False))
    assert [m.data[0] for m in got] == [1.0, 2.0, 3.0]
    take.destroy()
    take.destroy()


def test_an_rclpy_it_was_not_written_for_gets_the_fallback(ros, fresh_check, monkeypatch):
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64MultiArray
    monkeypatch.setattr(rclpy_take, 'rclpy_version', lambda: (8, 0, 0))
    assert 'rclpy 8.0.0 is not one of 7.1.x' in rclpy_take.private_api_problem()
    take = rclpy_take.make_take(ros.node('reader'), Float64MultiArray, '/t', QoSProfile(depth=5), raw=True)
    assert isinstance(take, rclpy_take.CallbackTake)
    take.destroy()
