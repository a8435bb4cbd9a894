"""`bha send` and `bha record`: the two everyday ROS actions, without ros2cli."""
from __future__ import annotations

import os
import sys
import time

from bha_ros.errors import BhaError
from bha_ros.model.interface import BELLOWS_NAMES
from bha_ros.units import HARDWARE_MAX_PRESSURE_BAR, bar_to_pa


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "send", help="publish one pressure set-point to pressure_setpoint",
        description="Publish one bha_msgs/BellowsPressures set-point (bar in, Pa on the wire) to "
                    "<namespace>/pressure_setpoint, the gateway's input, after it is matched by a "
                    "subscriber. Order without --names: " + " ".join(BELLOWS_NAMES) + ".")
    p.add_argument("--bar", type=float, nargs="+", required=True, metavar="P",
                   help=f"gauge pressures in bar, 0 to {HARDWARE_MAX_PRESSURE_BAR:g}")
    p.add_argument("--names", nargs="+", metavar="NAME", help="channel names of the values (default: full order)")
    p.add_argument("--namespace", default="bha")
    p.add_argument("--wait", type=float, default=5.0, metavar="S",
                   help="seconds to wait for a subscriber (default 5)")
    p.set_defaults(handler=_send)

    r = subparsers.add_parser(
        "record", help="record topics to a rosbag2 MCAP bag (the recorder node, in the foreground)",
        description="Run the recorder node until Ctrl-C: every topic under the namespace (or --topics) "
                    "into a new bag directory. Same as `ros2 run bha_ros recorder`.")
    r.add_argument("output", help="bag directory to create (must not exist)")
    r.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to record (default: all under the namespace)")
    r.add_argument("--namespace", default="bha")
    r.set_defaults(handler=_record)


def _check_bar(values: list[float], names: list[str] | None) -> list[float]:
    """The set-point in Pa, checked by the gateway's own validation before anything is sent."""
    from bha_ros.command.validate import Rejection, validate_setpoint
    from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

    pressures = [bar_to_pa(v) for v in values]
    result = validate_setpoint(names or [], pressures, BELLOWS_NAMES, HARDWARE_MAX_PRESSURE_PA)
    if isinstance(result, Rejection):
        raise BhaError(f"--bar/--names refused: {result.message} "
                       f"(allowed: 0 to {HARDWARE_MAX_PRESSURE_BAR:g} bar per channel)")
    return pressures


def _send(args) -> int:
    pressures_pa = _check_bar(args.bar, args.names)
    import rclpy

    from bha_msgs.msg import BellowsPressures

    topic = f"/{args.namespace.strip('/')}/pressure_setpoint"
    with rclpy.init():
        node = rclpy.create_node("bha_send")
        pub = node.create_publisher(BellowsPressures, topic, 10)
        deadline = time.monotonic() + args.wait
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise BhaError(f"no subscriber on {topic} after {args.wait} s: is pressure_command running "
                               f"(in ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')})?")
            time.sleep(0.05)
        msg = BellowsPressures(names=list(args.names or []), pressures=pressures_pa)
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        time.sleep(0.2)  # let DDS deliver before the participant goes away
        node.destroy_node()
    print(f"sent {' '.join(f'{v:g}' for v in args.bar)} bar to {topic}", file=sys.stderr)
    return 0


def _record(args) -> int:
    from bha_ros.bringup import find_executable

    exe = find_executable("recorder")
    cmd = [str(exe), "--ros-args", "-r", f"__ns:=/{args.namespace.strip('/')}", "-p", f"output:={args.output}"]
    if args.topics:
        cmd += ["-p", "topics:=[" + ",".join(args.topics) + "]"]
    os.execv(str(exe), cmd)
    return 0  # not reached: execv replaces this process
