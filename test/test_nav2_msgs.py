"""nav2_msgs (built by scripts/build_msgs.sh nav2_msgs where no ROS install has it) has Nav2 Jazzy's
types: the RIHS01 type hashes rosidl computed from the definitions are the published ones, and the
action's feedback topic carries them on the wire.

References: NavigateToPose, every one of its 13 types: the ``type_hashes`` of
``share/nav2_msgs/action/NavigateToPose.json`` of ros-jazzy-nav2-msgs 1.3.14.  FollowWaypoints and
WaypointStatus: no hash published for a Jazzy release was found; the values are those of a colcon
build of navigation2's nav2_msgs (its generated ``follow_waypoints__description.c``), whose
FollowWaypoints.action and WaypointStatus.msg have the fields of Jazzy's, so the hashes (which cover
fields, not constants or comments) are the same.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

import pytest

NAVIGATE_TO_POSE = {
    'NavigateToPose': 'a56dba8a3234a1215e610180dc703ae25bbf406dded8b54887891c9732857eab',
    'NavigateToPose_Goal': '22a9dffbd6733011220460bd52edbc7843c8fc86282d40bc7ad3ca176a9dec10',
    'NavigateToPose_Result': 'ddbff7fc6d1e51d774d5defdb8398a57cb23fa8709355002d676408bb4860b85',
    'NavigateToPose_Feedback': '9ebc544c7d41bd8c6060b191bf9f5e4ddca6c2f61ee9e04fcb62ed5d67218a33',
    'NavigateToPose_FeedbackMessage': '9d1f6fa2eb975ce733b419ac2e97b134d8ff92b6478b6559feed9a50bdfd82b3',
    'NavigateToPose_SendGoal': 'a4fcb3bee1bf32e21a0e541a943b221aa0826996e2c98f079b47022b256f48b5',
    'NavigateToPose_SendGoal_Event': 'bdc94ccf5fcb7263afa245871959c3df011b278ce34242a2a4eef05819aeb84e',
    'NavigateToPose_SendGoal_Request': 'e9381f2acfe9fa8c4838a277d0cde28a93c483564827b9f13496b9c2092e4f09',
    'NavigateToPose_SendGoal_Response': '99f97fcbb07daf024df4b8c3f02f19ce7fa3183fcedfb76b8772a61a371a55fa',
    'NavigateToPose_GetResult': 'c407920357d566771e8882b4ef4d1f1a84ee922d609920ccd57faa6d6e391dc5',
    'NavigateToPose_GetResult_Event': 'a6afa5991dfffdcc45a1be7fe6d8996fbf3d209fafca2fa361039e4e0b0295db',
    'NavigateToPose_GetResult_Request': '106d3457cf0db4c4a8d3373bab3ff6aa8ba8ad99ae6392ce9784830a7d04ac93',
    'NavigateToPose_GetResult_Response': 'c59f178c377de5318919c00bdbf7884cb3b185acfdffceba6c9f161e0aa3cc81',
}
FOLLOW_WAYPOINTS = {
    'FollowWaypoints': '667c9e9d426ede27da21dd3cdd3a34e4fc5cc6405b35bc9d5c0b084479920f54',
    'FollowWaypoints_Goal': 'ff501ac35193ef65c68aa766e1296b45ae003df94c85a9675679a09738317bd4',
    'FollowWaypoints_Result': '58f76203b5766c271beec3de33b1218ac1c3d46ada01ae755b4987cfb5754fe4',
    'FollowWaypoints_Feedback': '4e41856e123034fefdbad24b78bccfb1be3d2c6adfa01fdd5c4027ab67337836',
    'FollowWaypoints_FeedbackMessage': '467071c0ede294cafe6be7251e6e85716a6e19b8ed46db18952ac0c05597abcf',
    'FollowWaypoints_SendGoal': '20cdb80c508af436914a6da2e812289d93c6b06b4cc0670ce6530c94797bb356',
    'FollowWaypoints_SendGoal_Event': '98feb99a0a31764e64b07e18ba9baebf3ab64451f8b0a9152561b919ac638ef7',
    'FollowWaypoints_SendGoal_Request': '9fa0988dacd6ca16e16c3d6f854a19aa413ba354d9ff55f8d93395ab2f525c23',
    'FollowWaypoints_SendGoal_Response': '4d8837e9c4373289cf2a57738b7b55b98dc15b8ecedaac331932b1173c4c2b1f',
    'FollowWaypoints_GetResult': '7bc8b2d136804efa78de434256aa5274b0bd8af0fa8b8abee04c6617a4293fb7',
    'FollowWaypoints_GetResult_Event': '74fdfc151d7d18a631a5b54937766c8b743783707c08fc33587b7e0ffc8d19ed',
    'FollowWaypoints_GetResult_Request': '2d19684031b7073b05099befc49a6c78c1bbc30900a6bcd0a4071406fa8bbf45',
    'FollowWaypoints_GetResult_Response': 'f9d3d51214c0957ef5c6689a3af7dc90711a2de9b9c622cfb4b60a048c0058fd',
}
WAYPOINT_STATUS = '4ac489f0a5a77648dcecf79b070c1ce5b126cd8fe4ed6ff0d316f87089b8f028'
MISSING = 'nav2_msgs is not importable: run `make setup` (it calls scripts/build_msgs.sh nav2_msgs)'

if importlib.util.find_spec('nav2_msgs') is None:
    if os.environ.get('CI'):
        raise RuntimeError(MISSING)
    pytest.skip(MISSING, allow_module_level=True)


def share() -> Path:
    """``share/nav2_msgs`` of the prefix the imported package is installed in (venv or /opt/ros/jazzy)."""
    import nav2_msgs
    site = Path(nav2_msgs.__file__).resolve().parent.parent          # .../lib/pythonX.Y/site-packages
    return site.parents[2] / 'share' / 'nav2_msgs'


def built_hashes(kind: str, name: str) -> dict[str, str]:
    """The type hashes rosidl wrote for ``kind/name`` (its type description JSON), by type name."""
    d = json.loads((share() / kind / f'{name}.json').read_text())
    return {h['type_name']: h['hash_string'] for h in d['type_hashes']}


@pytest.mark.parametrize('name, want', [('NavigateToPose', NAVIGATE_TO_POSE), ('FollowWaypoints', FOLLOW_WAYPOINTS)])
def test_every_type_of_the_actions_has_jazzys_hash(name, want):
    got = built_hashes('action', name)
    for type_name, h in want.items():
        assert got[f'nav2_msgs/action/{type_name}'] == f'RIHS01_{h}', type_name
    assert built_hashes('msg', 'WaypointStatus')['nav2_msgs/msg/WaypointStatus'] == f'RIHS01_{WAYPOINT_STATUS}'


def test_the_feedback_topic_carries_the_jazzy_hash(ros):
    from nav2_msgs.action import FollowWaypoints, NavigateToPose
    from rclpy.action import ActionServer

    node = ros.node('nav2_hash_probe')
    servers = [ActionServer(node, NavigateToPose, '/hash_probe/navigate', lambda g: None),
               ActionServer(node, FollowWaypoints, '/hash_probe/follow', lambda g: None)]
    want = {'/hash_probe/navigate/_action/feedback': NAVIGATE_TO_POSE['NavigateToPose_FeedbackMessage'],
            '/hash_probe/follow/_action/feedback': FOLLOW_WAYPOINTS['FollowWaypoints_FeedbackMessage']}

    def hashes() -> dict[str, str]:
        out = {}
        for topic in want:
            infos = node.get_publishers_info_by_topic(topic)
            if infos:
                out[topic] = str(infos[0].topic_type_hash)
        return out

    assert ros.spin_until(lambda: len(hashes()) == len(want), timeout_s=5.0)
    assert hashes() == {t: f'RIHS01_{h}' for t, h in want.items()}
    for s in servers:
        s.destroy()
