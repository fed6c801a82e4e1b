"""Tracks: constant-velocity prediction (analytic) and the /obstacles message round trip."""

from __future__ import annotations

import numpy as np
import pytest

from uv_planning.tracks import Track, TrackSet

pytest.importorskip('nav2_dynamic_msgs.msg', reason='nav2_dynamic_msgs: run `make setup`')
from uv_planning.track_messages import tracks_from_msg, tracks_to_msg  # noqa: E402


def _track(i: int, stamp_s: float = 10.0) -> Track:
    return Track(id=i, stamp_s=stamp_s, position_m=(1.0 + i, -2.0, -3.0), velocity_mps=(0.5, -0.25, 0.1),
                 radius_m=0.75, size_m=(1.5, 1.5, 0.8), position_cov=tuple(float(k) for k in range(9)),
                 velocity_cov=(0.1,) * 9, hits=7)


def test_prediction_is_constant_velocity():
    tracks = TrackSet.of(10.0, [_track(0), _track(1, stamp_s=9.0)])
    times = np.array([10.0, 12.0])
    got = tracks.predict(times)
    assert got.shape == (2, 2, 3)
    np.testing.assert_allclose(got[0, 1], [1.0 + 1.0, -2.0 - 0.5, -3.0 + 0.2])
    np.testing.assert_allclose(got[1, 0], [2.0 + 0.5, -2.25, -2.9])     # from its own stamp, 1 s before
    np.testing.assert_allclose(tracks.tracks[0].position_at(12.0), got[0, 1])


def test_message_round_trip_keeps_every_field():
    tracks = TrackSet.of(10.0, [_track(0), _track(2**40 + 3)])
    back = tracks_from_msg(tracks_to_msg(tracks))
    assert isinstance(back, TrackSet)
    assert back.stamp_s == pytest.approx(10.0)
    for a, b in zip(tracks.tracks, back.tracks):
        assert b.id == a.id and b.hits == a.hits
        np.testing.assert_allclose(b.position_m, a.position_m)
        np.testing.assert_allclose(b.velocity_mps, a.velocity_mps)
        assert b.radius_m == pytest.approx(a.radius_m)
        np.testing.assert_allclose(b.position_cov, a.position_cov)
        np.testing.assert_allclose(b.velocity_cov, a.velocity_cov)


def test_bad_messages_are_refused_with_the_reason():
    msg = tracks_to_msg(TrackSet.of(1.0, [_track(0)]))
    msg.obstacles[0].velocity.x = float('nan')
    assert 'non-finite' in tracks_from_msg(msg)
    msg = tracks_to_msg(TrackSet.of(1.0, [_track(0)]), frame_id='odom')
    assert 'frame' in tracks_from_msg(msg)
    msg = tracks_to_msg(TrackSet.of(1.0, [_track(0)]))
    msg.obstacles[0].size.x = -1.0
    assert 'negative' in tracks_from_msg(msg)


def test_a_bag_stores_and_reads_obstacle_arrays(tmp_path):
    """/obstacles' type is not in rosbags' Jazzy store: the bag learns it from the installed package."""
    from rclpy.serialization import serialize_message

    from uv_sim.tools.bag import BagWriter, TopicQos, deserialize, known_type, read_messages

    assert known_type('nav2_dynamic_msgs/msg/ObstacleArray') is None
    assert 'no definition' in known_type('no_such_msgs/msg/Nothing')
    msg = tracks_to_msg(TrackSet.of(2.5, [_track(4)]))
    writer = BagWriter(tmp_path / 'bag', 'mcap')
    writer.add_topic('/obstacles', 'nav2_dynamic_msgs/msg/ObstacleArray', TopicQos(reliable=True))
    writer.write('/obstacles', 2_500_000_000, serialize_message(msg))
    writer.close()
    (got,) = list(read_messages(tmp_path / 'bag'))
    back = deserialize(got)
    assert back.obstacles[0].position.x == pytest.approx(5.0)
    assert int.from_bytes(bytes(back.obstacles[0].id.uuid), 'big') == 4
