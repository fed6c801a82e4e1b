"""``truth_tracks``: ``/obstacles`` from the scene's truth (``truth_tracks.truth_tracks``), for runs
that take the tracker out of the loop (the runner's ``truth_tracks`` option): every ``period_s`` of
sim time, the moving obstacles where they are then, as a perfect tracker would see them.
"""

from __future__ import annotations

from typing import Any

from nav2_dynamic_msgs.msg import ObstacleArray
from rclpy.node import Node

from uv_common import ros as rc
from uv_planning.track_messages import tracks_to_msg
from uv_sim.scene import load_scene
from uv_sim.tools.truth_tracks import truth_tracks


class TruthTracksNode(Node):
    """Publishes the scene's moving obstacles on ``/obstacles`` (frame ``map``) under sim time."""

    def __init__(self, scene_file: str, period_s: float = 0.1, **kwargs: Any) -> None:
        super().__init__('truth_tracks', **kwargs)
        self.scene = load_scene(scene_file)
        self.pub = self.create_publisher(ObstacleArray, '/obstacles', rc.RELIABLE_10)
        self.timer = self.create_timer(period_s, self.tick)

    def tick(self) -> None:
        """The tracks at the node's (sim) time, once the clock runs."""
        t = self.get_clock().now()
        if t.nanoseconds == 0 or not self.scene.has_moving:
            return
        self.pub.publish(tracks_to_msg(truth_tracks(self.scene, t.nanoseconds * 1e-9), stamp=t.to_msg()))


def main(args: list[str] | None = None) -> None:
    """``python -m uv_sim.tools.truth_tracks_node SCENE --ros-args ...`` (the runner's processes)."""
    import sys

    import rclpy
    argv = list(sys.argv[1:] if args is None else args)
    scene_file = argv.pop(0) if argv and not argv[0].startswith('--') else ''
    rclpy.init(args=argv)
    node = TruthTracksNode(scene_file, parameter_overrides=[rclpy.parameter.Parameter('use_sim_time', value=True)])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
