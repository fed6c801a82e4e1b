#!/usr/bin/env python3
"""Send a mission of waypoints to the planner through Nav2's ``/follow_waypoints`` action, print the
feedback, and cancel it on Ctrl-C (the vehicle stops and holds its depth).

    scripts/mission_client.py 12,0 12,12 0,12            # x,y [m] in map, visited in order
    scripts/mission_client.py 20,5,-6 40,5 --timeout-s 600   # x,y,z: z = -depth (z 0: keep the depth)

It is a plain rclpy ActionClient, so it talks to Nav2's own waypoint follower as well.  Exit codes:
0 the mission succeeded, 1 it failed, was canceled or no server answered, 2 bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
import time


def parse_point(text: str) -> tuple[float, float, float]:
    """``x,y`` or ``x,y,z`` [m] as finite numbers (z 0 when left out)."""
    parts = text.split(',')
    if len(parts) not in (2, 3):
        raise ValueError(f'waypoint {text!r}: want x,y or x,y,z')
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f'waypoint {text!r}: not numbers') from None
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f'waypoint {text!r}: not finite')
    return values[0], values[1], values[2] if len(values) == 3 else 0.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('waypoints', nargs='+', help='x,y or x,y,z [m] in map, in the order to visit')
    ap.add_argument('--action', default='/follow_waypoints', help='the action server (default %(default)s)')
    ap.add_argument('--timeout-s', type=float, default=900.0, help='give up (cancel) after this long [s]')
    ap.add_argument('--server-wait-s', type=float, default=10.0, help='wait this long for the server [s]')
    args = ap.parse_args(argv)
    try:
        points = [parse_point(p) for p in args.waypoints]
        if not (math.isfinite(args.timeout_s) and args.timeout_s > 0 and args.server_wait_s > 0):
            raise ValueError('--timeout-s and --server-wait-s must be positive')
    except ValueError as exc:
        print(f'mission_client: {exc}', file=sys.stderr)
        return 2

    import rclpy
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import PoseStamped
    from nav2_msgs.action import FollowWaypoints
    from rclpy.action import ActionClient
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)     # Ctrl-C is ours: it cancels
    node = rclpy.create_node('mission_client')
    client = ActionClient(node, FollowWaypoints, args.action)
    handle = None
    try:
        if not client.wait_for_server(timeout_sec=args.server_wait_s):
            print(f'mission_client: no {args.action} server after {args.server_wait_s:g} s', file=sys.stderr)
            return 1
        goal = FollowWaypoints.Goal()
        for x, y, z in points:
            p = PoseStamped()
            p.header.frame_id = 'map'
            p.header.stamp = node.get_clock().now().to_msg()
            p.pose.position.x, p.pose.position.y, p.pose.position.z = x, y, z
            p.pose.orientation.w = 1.0
            goal.poses.append(p)
        last = [-1]

        def on_feedback(msg) -> None:
            if msg.feedback.current_waypoint != last[0]:
                last[0] = msg.feedback.current_waypoint
                x, y, _ = points[min(last[0], len(points) - 1)]
                print(f'heading for waypoint {last[0]} of {len(points)}: ({x:g}, {y:g})', flush=True)

        # Sent again while unanswered: a response can be lost while the server's side of the services
        # is still being matched (DDS discovery); a second goal, if both arrive, preempts the first.
        deadline = time.monotonic() + args.server_wait_s
        while handle is None and time.monotonic() < deadline:
            sent = client.send_goal_async(goal, feedback_callback=on_feedback)
            rclpy.spin_until_future_complete(node, sent, timeout_sec=3.0)
            handle = sent.result() if sent.done() else None
        if handle is None or not handle.accepted:
            print('mission_client: the goal was not accepted', file=sys.stderr)
            return 1
        result = handle.get_result_async()
        deadline = time.monotonic() + args.timeout_s
        while not result.done() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if not result.done():
            print(f'mission_client: not done after {args.timeout_s:g} s: canceling', file=sys.stderr)
            _cancel(node, handle)
            return 1
        res = result.result()
        r = res.result
        if res.status == GoalStatus.STATUS_SUCCEEDED:
            print(f'mission succeeded: {len(points)} waypoint(s) reached')
            return 0
        word = {GoalStatus.STATUS_ABORTED: 'aborted', GoalStatus.STATUS_CANCELED: 'canceled'}.get(res.status, 'ended')
        missed = ', '.join(f'{m.waypoint_index} (code {m.error_code}: {m.error_msg})' for m in r.missed_waypoints)
        print(f'mission {word}: error code {r.error_code}: {r.error_msg}' + (f'; missed {missed}' if missed else ''))
        return 1
    except KeyboardInterrupt:
        if handle is not None and handle.accepted:
            print('mission_client: Ctrl-C: canceling the mission (the vehicle stops and holds its depth)')
            _cancel(node, handle)
        return 1
    finally:
        client.destroy()
        node.destroy_node()
        rclpy.try_shutdown()


def _cancel(node, handle) -> None:
    """Cancel the goal and wait (at most 5 s) for the server to say so."""
    import rclpy
    fut = handle.cancel_goal_async()
    rclpy.spin_until_future_complete(node, fut, timeout_sec=5.0)
    n = len(fut.result().goals_canceling) if fut.done() else 0
    print('canceled' if n else 'the server did not confirm the cancel')


if __name__ == '__main__':
    sys.exit(main())
