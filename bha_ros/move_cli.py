"""`bha move X Y Z`: send the controller a MoveTip goal and print its feedback (Ctrl-C cancels)."""
from __future__ import annotations

import math
import os
import sys
import time
from typing import Any

from bha_ros.errors import BhaError

# Feedback comes at the control rate (50 Hz); a terminal needs a few lines a second.
_PRINT_PERIOD_S = 0.25


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "move", help="move the tip to a point (MoveTip action of the controller), printing progress",
        description="Send a bha_msgs/action/MoveTip goal to <namespace>/move_tip and print its feedback "
                    "until the tip has settled within the tolerance. Ctrl-C cancels the goal: the "
                    "controller holds the shape it has reached. Exit status 0 when settled, 1 when the "
                    "goal was aborted (unreachable, preempted, not settled) or cancelled.")
    p.add_argument("x", type=float, help="target tip x, m")
    p.add_argument("y", type=float, help="target tip y, m")
    p.add_argument("z", type=float, help="target tip z, m")
    p.add_argument("--frame", default="bha_base",
                   help="frame of the point (default bha_base, the arm's base; other frames need tf2_ros)")
    p.add_argument("--tolerance", type=float, default=0.002, metavar="M",
                   help="settled within this distance, m (default 0.002)")
    p.add_argument("--duration", type=float, default=0.0, metavar="S",
                   help="time for the move, s (default 0: the controller's transition time)")
    p.add_argument("--namespace", default="bha")
    p.add_argument("--wait", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the controller's action server (default 10)")
    p.set_defaults(handler=_move)


def _check(args) -> None:
    from bha_ros.control.move_tip import MIN_DURATION_S, check_goal
    from bha_ros.frames import check_frame_name

    # --duration 0 takes the controller's transition, which only the controller checks.
    check_goal([args.x, args.y, args.z], args.tolerance, args.duration, default_duration_s=MIN_DURATION_S)
    check_frame_name("--frame", args.frame)
    if not math.isfinite(args.wait) or args.wait <= 0:
        raise BhaError(f"--wait: {args.wait} not allowed: must be a number of seconds > 0")


def _move(args) -> int:
    try:
        _check(args)
    except BhaError as exc:
        # The pure check names the goal's field; the user typed the option.
        raise BhaError(str(exc).replace("tolerance:", "--tolerance:").replace("duration:", "--duration:")
                       .replace("target:", "X Y Z:")) from None
    import rclpy
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    from bha_msgs.action import MoveTip

    name = f"/{args.namespace.strip('/')}/move_tip"
    goal = MoveTip.Goal(tolerance=args.tolerance, duration=args.duration)
    goal.target.header.frame_id = args.frame
    goal.target.point.x, goal.target.point.y, goal.target.point.z = args.x, args.y, args.z
    last_time, last_phase = -math.inf, ""  # of the last feedback line printed

    def on_feedback(msg) -> None:
        nonlocal last_time, last_phase
        fb = msg.feedback
        now = time.monotonic()
        if fb.phase != last_phase or now - last_time >= _PRINT_PERIOD_S:
            last_time, last_phase = now, fb.phase
            print(f"{fb.phase:<9} error {fb.error * 1e3:8.2f} mm   t {fb.elapsed:6.2f} s", flush=True)

    with rclpy.init():
        node = rclpy.create_node("bha_move")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        client: ActionClient[Any, Any, Any] = ActionClient(node, MoveTip, name)
        if not client.wait_for_server(timeout_sec=args.wait):
            raise BhaError(f"no action server {name} after {args.wait} s: is the controller running "
                           f"(in ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')})?")
        sent = client.send_goal_async(goal, feedback_callback=on_feedback)
        executor.spin_until_future_complete(sent)
        handle = sent.result()
        if handle is None or not handle.accepted:
            raise BhaError(f"{name} rejected the goal")
        result = handle.get_result_async()
        try:
            while not result.done():
                executor.spin_once(timeout_sec=0.1)
        except KeyboardInterrupt:
            print("cancelling the goal ...", file=sys.stderr)
            executor.spin_until_future_complete(handle.cancel_goal_async(), timeout_sec=5.0)
            executor.spin_until_future_complete(result, timeout_sec=5.0)
            if not result.done():
                raise BhaError(f"{name} did not confirm the cancel within 5 s") from None
        outcome = result.result()
        node.destroy_node()
    if outcome is None:
        raise BhaError(f"{name} gave no result")
    r = outcome.result
    label = {GoalStatus.STATUS_SUCCEEDED: "settled", GoalStatus.STATUS_CANCELED: "cancelled",
             GoalStatus.STATUS_ABORTED: "aborted"}.get(outcome.status, f"status {outcome.status}")
    error = "" if math.isnan(r.error) else f": error {r.error * 1e3:.2f} mm after {r.elapsed:.2f} s"
    print(f"{label}{error} ({r.message})", flush=True)
    return 0 if outcome.status == GoalStatus.STATUS_SUCCEEDED else 1
