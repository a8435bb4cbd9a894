"""`bha gripper open|close|POSITION` and `bha rotate ANGLE`: the controller's end-effector actions
(control_msgs/action/GripperCommand `gripper_cmd`, bha_msgs/action/Rotate `rotate`) with progress.

Both check the target against the end effector's range (the model config's laws) before
anything is sent, print the feedback a few times a second, and exit 0 only when the channel
got there: the gripper also when it stalled on an object (control_msgs' convention:
reached_goal false, stalled true). Ctrl-C cancels the goal (the controller holds where it is).
"""
from __future__ import annotations

import math
import os
import sys
import time
from typing import Any

from bha_ros.errors import BhaError

_PRINT_PERIOD_S = 0.25


def register(subparsers) -> None:
    g = subparsers.add_parser(
        "gripper", help="open or close the gripper (GripperCommand action of the controller), printing progress",
        description="Send a control_msgs/action/GripperCommand goal to <namespace>/gripper_cmd and print the "
                    "opening until the gripper has got there or stalled on an object. Exit status 0 when "
                    "reached or stalled, 1 when aborted or cancelled (Ctrl-C).")
    g.add_argument("position", metavar="open|close|POSITION",
                   help="open (the widest opening), close (fingertips together) or an opening between the "
                        "fingertips in m")
    g.add_argument("--max-effort", type=float, default=0.0, metavar="N",
                   help="command.max_effort, N (default 0: no limit; checked, but not enforced: nothing "
                        "measures the fingers' force)")
    _common(g)
    g.set_defaults(handler=_gripper)
    r = subparsers.add_parser(
        "rotate", help="turn the rotation section to an angle (Rotate action of the controller), printing progress",
        description="Send a bha_msgs/action/Rotate goal to <namespace>/rotate and print the angle until it has "
                    "got there. Exit status 0 when reached, 1 when aborted or cancelled (Ctrl-C).")
    r.add_argument("angle", type=float, help="target joint angle, degrees")
    r.add_argument("--tolerance", type=float, default=0.0, metavar="DEG",
                   help="reached within this, degrees (default 0: the controller's rotation_tolerance)")
    _common(r)
    r.set_defaults(handler=_rotate)


def _common(p) -> None:
    p.add_argument("--namespace", default="bha")
    p.add_argument("--config", default="", metavar="YAML",
                   help="arm config whose end-effector range the target is checked against (default: the "
                        "installed config/arm.yaml, the controller's)")
    p.add_argument("--wait", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the controller's action server (default 10)")


def _params(args):
    from bha_ros.model.end_effector import load_end_effector
    from bha_ros.share import model_config_path

    if not math.isfinite(args.wait) or args.wait <= 0:
        raise BhaError(f"--wait: {args.wait} not allowed: must be a number of seconds > 0")
    return load_end_effector(model_config_path("full", args.config))


def _gripper_position(params, text: str) -> float:
    """open / close / a number of metres, as an opening (m)."""
    closed, opened = params.gripper_limits_m
    if text == "open":
        return opened
    if text == "close":
        return closed
    try:
        value = float(text)
    except ValueError:
        raise BhaError(f"POSITION: {text!r} not allowed: open, close or an opening in m "
                       f"({closed:g} to {opened:g})") from None
    return value


def _gripper(args) -> int:
    from bha_ros.control.end_effector_goal import gripper_goal

    params = _params(args)
    position = _gripper_position(params, args.position)
    try:
        gripper_goal(params, position, args.max_effort)
    except BhaError as exc:
        raise BhaError(str(exc).replace("command.position:", "POSITION:")
                       .replace("command.max_effort:", "--max-effort:")) from None
    from control_msgs.action import GripperCommand

    goal = GripperCommand.Goal()
    goal.command.position, goal.command.max_effort = position, args.max_effort

    def line(fb) -> str:
        return f"opening {fb.position * 1e3:7.1f} mm"

    outcome = _send(args, GripperCommand, "gripper_cmd", goal, line)
    r = outcome.result
    how = "stalled" if r.stalled else "reached" if r.reached_goal else "not reached"
    print(f"{_label(outcome.status)}: {how}, opening {r.position * 1e3:.1f} mm "
          f"(target {position * 1e3:.1f} mm)", flush=True)
    return 0 if _succeeded(outcome.status) else 1


def _rotate(args) -> int:
    from bha_ros.control.end_effector_goal import DEFAULT_ROTATION_TOLERANCE_RAD, rotation_goal

    params = _params(args)
    angle, tolerance = math.radians(args.angle), math.radians(args.tolerance)
    if not math.isfinite(args.tolerance) or args.tolerance < 0:
        raise BhaError(f"--tolerance: {args.tolerance} not allowed: 0 (the controller's) or degrees > 0")
    try:
        rotation_goal(params, angle, tolerance or DEFAULT_ROTATION_TOLERANCE_RAD)
    except BhaError as exc:
        lo, hi = (math.degrees(v) for v in params.rotation_limits_rad)
        raise BhaError(f"ANGLE: {args.angle:g} deg not allowed: must be {lo:g} to {hi:g} deg") from exc
    from bha_msgs.action import Rotate

    goal = Rotate.Goal(angle=angle, tolerance=tolerance)

    def line(fb) -> str:
        return (f"angle {math.degrees(fb.angle):7.2f} deg   error {math.degrees(fb.error):7.2f} deg   "
                f"t {fb.elapsed:6.2f} s")

    outcome = _send(args, Rotate, "rotate", goal, line)
    r = outcome.result
    print(f"{_label(outcome.status)}: angle {math.degrees(r.angle):.2f} deg after {r.elapsed:.2f} s "
          f"({r.message})", flush=True)
    return 0 if _succeeded(outcome.status) else 1


def _label(status: int) -> str:
    from action_msgs.msg import GoalStatus

    return {GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_CANCELED: "cancelled",
            GoalStatus.STATUS_ABORTED: "aborted"}.get(status, f"status {status}")


def _succeeded(status: int) -> bool:
    from action_msgs.msg import GoalStatus

    return status == GoalStatus.STATUS_SUCCEEDED


def _send(args, action_type, action: str, goal, line) -> Any:
    """Send `goal`, print its feedback with `line`, return the result (Ctrl-C cancels)."""
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    name = f"/{args.namespace.strip('/')}/{action}"
    last = -math.inf

    def on_feedback(msg) -> None:
        nonlocal last
        now = time.monotonic()
        if now - last >= _PRINT_PERIOD_S:
            last = now
            print(line(msg.feedback), flush=True)

    with rclpy.init():
        node = rclpy.create_node(f"bha_{action}")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        client: ActionClient[Any, Any, Any] = ActionClient(node, action_type, name)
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
    return outcome
