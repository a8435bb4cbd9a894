"""`bha send`, `bha record` and `bha view`: the everyday ROS actions, without ros2cli."""
from __future__ import annotations

import math
import os
import sys
import time

from bha_ros import progress
from bha_ros.cli_args import add_namespace, add_quiet
from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.units import HARDWARE_MAX_PRESSURE_BAR, bar_to_pa

DEFAULT_RATE_HZ = 10.0
SEND_SOURCE = "bha_send"
_RESEND_S = 0.5  # re-send an unjudged last set-point this often, s (well within the watchdog's 1 s)
# As bha_ros.viewer.server's (not imported here: `bha --help` would load the Foxglove SDK).
DEFAULT_VIEW_HOST, DEFAULT_VIEW_PORT = "127.0.0.1", 8765
MIN_RATE_HZ, MAX_RATE_HZ = 1.0, 1000.0  # below 1 Hz the gateway's 1 s watchdog vents between messages


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "send", help="publish a pressure set-point to pressure_setpoint (once, or held at a rate)",
        description="Publish a bha_msgs/BellowsPressures set-point (bar in, Pa on the wire) to "
                    "<namespace>/pressure_setpoint, the gateway's input, once it is matched by a "
                    "subscriber. The gateway vents the arm when set-points stop for its watchdog_timeout "
                    "(1 s): --hold S repeats the set-point at --rate for S seconds (inf: until Ctrl-C). "
                    "The gateway forwards one source at a time (the arm's owner): while the controller "
                    "drives the arm, --take-over takes it (the controller pauses until enabled again). "
                    "Exits 1 with the gateway's reason when it refuses a set-point or another source "
                    "takes the arm over; says accepted only when the gateway accepted the last one "
                    "(its setpoint_status). Without --names: 6 values in bellows order (" + " ".join(BELLOWS_NAMES)
                    + ") or 8 in full channel order (" + " ".join(CHANNEL_NAMES) + "); with --names: all six "
                    "bellows (and rotation/gripper if wanted) or only rotation and/or gripper. Channels not given "
                    "keep their set-point in force.")
    p.add_argument("--bar", type=float, nargs="+", required=True, metavar="P",
                   help=f"gauge pressures in bar, 0 to {HARDWARE_MAX_PRESSURE_BAR:g}")
    p.add_argument("--names", nargs="+", metavar="NAME",
                   help="channel names of the values, space- or comma-separated, e.g. rotation,gripper "
                        "(default: bellows order or full channel order, by the number of values)")
    p.add_argument("--hold", type=float, default=0.0, metavar="S",
                   help="keep publishing for S seconds, inf = until Ctrl-C (default 0: one message)")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE_HZ, metavar="HZ",
                   help=f"repeat rate while holding, {MIN_RATE_HZ:g}..{MAX_RATE_HZ:g} Hz (default {DEFAULT_RATE_HZ:g}; "
                        "the watchdog needs at least one set-point a second)")
    p.add_argument("--source", default=SEND_SOURCE, metavar="NAME",
                   help=f"source name of the set-points (default {SEND_SOURCE}); the gateway forwards one source "
                        "at a time")
    p.add_argument("--take-over", action="store_true",
                   help="take the arm from its current owner (e.g. the controller, which then pauses)")
    add_namespace(p, help="namespace of the gateway")
    p.add_argument("--wait", type=float, default=5.0, metavar="S",
                   help="seconds to wait for a subscriber and for the gateway's verdict (default 5)")
    add_quiet(p)
    p.set_defaults(handler=_send)

    r = subparsers.add_parser(
        "record", help="record topics to a rosbag2 MCAP bag (the recorder node, in the foreground)",
        description="Run the recorder node until Ctrl-C: every topic under the namespace (or --topics) "
                    "into a new bag directory. Same as `ros2 run bha_ros recorder`.")
    r.add_argument("output", help="bag directory to create (must not exist)")
    r.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to record (default: all under the namespace)")
    add_namespace(r, help="record the topics under this namespace")
    r.set_defaults(handler=_record)

    v = subparsers.add_parser(
        "view", help="see the arm live in Foxglove: a WebSocket server on the suite's topics (no RViz needed)",
        description="Run the viewer node until Ctrl-C: a Foxglove WebSocket server on the suite's topics "
                    "(the 3-D scene: /tf, robot_description, markers, tracking_markers; pressures, tip, "
                    "diagnostics). In the Foxglove app: Open connection, Foxglove WebSocket, "
                    "ws://HOST:PORT, then import the layout foxglove/bha.json. Same as "
                    "`ros2 run bha_ros viewer`.")
    v.add_argument("--host", default=DEFAULT_VIEW_HOST,
                   help=f"address to bind (default {DEFAULT_VIEW_HOST}: this machine only; 0.0.0.0 opens it to "
                        "the network, with no login)")
    v.add_argument("--port", type=int, default=DEFAULT_VIEW_PORT,
                   help=f"WebSocket port, 0..65535, 0 = any free port (default {DEFAULT_VIEW_PORT})")
    add_namespace(v, help="serve the topics under this namespace")
    v.set_defaults(handler=_view)


def _split_names(names: list[str] | None) -> list[str]:
    """--names as given: space-separated words, each may hold comma-separated names."""
    split = [name.strip() for word in names or [] for name in word.split(",")]
    if any(not name for name in split):
        raise BhaError(f"--names {' '.join(names or [])!r}: an empty name; give channel names such as "
                       f"rotation,gripper (known: {', '.join(CHANNEL_NAMES)})")
    return split


def _check_bar(values: list[float], names: list[str]) -> list[float]:
    """The set-point in Pa, checked by the gateway's own validation before anything is sent."""
    from bha_ros.command.validate import Rejection, validate_setpoint
    from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

    pressures = [bar_to_pa(v) for v in values]
    result = validate_setpoint(names, pressures, CHANNEL_NAMES, HARDWARE_MAX_PRESSURE_PA)
    if isinstance(result, Rejection):
        raise BhaError(f"--bar/--names refused: {result.message} "
                       f"(allowed: 0 to {HARDWARE_MAX_PRESSURE_BAR:g} bar per channel)")
    return pressures


def describe_setpoint(names: list[str], values_bar: list[float]) -> str:
    """Every channel of a checked set-point, in full channel order: its value in bar, or
    ``kept`` (not given: the gateway keeps its set-point in force)."""
    if not names:
        names = list(CHANNEL_NAMES if len(values_bar) == len(CHANNEL_NAMES) else BELLOWS_NAMES)
    given = dict(zip(names, values_bar))
    return ", ".join(f"{name} {given[name]:g} bar" if name in given else f"{name} kept" for name in CHANNEL_NAMES)


def _check_timing(hold_s: float, rate_hz: float) -> None:
    if math.isnan(hold_s) or hold_s < 0:
        raise BhaError(f"--hold: {hold_s} not allowed: seconds >= 0 (0 = one message, inf = until Ctrl-C)")
    if not MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ:
        raise BhaError(f"--rate: {rate_hz} not allowed: must be within {MIN_RATE_HZ:g}..{MAX_RATE_HZ:g} Hz")


def _send(args) -> int:
    names = _split_names(args.names)
    pressures_pa = _check_bar(args.bar, names)
    _check_timing(args.hold, args.rate)
    source = args.source.strip()
    if not source:
        raise BhaError("--source: empty not allowed: a name such as bha_send (anonymous set-points cannot be told "
                       "apart)")
    import rclpy

    from bha_msgs.msg import BellowsPressures, SetpointStatus
    from bha_ros.command.verdicts import SenderWatch, Verdict

    topic = f"/{args.namespace.strip('/')}/pressure_setpoint"
    setpoint = describe_setpoint(names, args.bar)
    watch = SenderWatch(source)
    with rclpy.init():
        node = rclpy.create_node("bha_send")
        status = node.create_subscription(
            SetpointStatus, f"/{args.namespace.strip('/')}/setpoint_status",
            lambda m: watch.heard(Verdict(m.source, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                                          m.accepted, m.reason, m.message, m.owner)), 50)
        pub = node.create_publisher(BellowsPressures, topic, 10)
        deadline = time.monotonic() + args.wait
        while pub.get_subscription_count() == 0 or status.get_publisher_count() == 0:
            if time.monotonic() > deadline:
                domain = os.environ.get("ROS_DOMAIN_ID", "0")
                raise BhaError(f"no subscriber on {topic} (or no setpoint_status publisher) after {args.wait} s: "
                               f"is pressure_command running (in ROS_DOMAIN_ID {domain})?")
            time.sleep(0.05)
        msg = BellowsPressures(names=names, pressures=pressures_pa, source=source,
                               take_over=args.take_over)
        if args.hold > 0:
            print(f"holding {setpoint} on {topic} at {args.rate:g} Hz "
                  + ("until Ctrl-C" if math.isinf(args.hold) else f"for {args.hold:g} s"), file=sys.stderr)
        start = time.monotonic()
        end = start + args.hold
        period = 1.0 / args.rate
        sent = 0

        def publish() -> None:
            now = node.get_clock().now()
            msg.header.stamp = now.to_msg()
            pub.publish(msg)
            watch.sent(now.nanoseconds)

        # a bar in seconds held (no total when holding until Ctrl-C); none for one message
        with progress.bar(None if math.isinf(args.hold) else args.hold, "bha send: held", "s",
                          quiet=args.quiet or args.hold == 0) as held:
            try:
                while watch.refusal is None:
                    publish()
                    sent += 1
                    progress.advance_to(held, time.monotonic() - start)
                    next_at = time.monotonic() + period
                    if next_at > end:
                        break
                    _spin_until(node, next_at, lambda: watch.refusal is not None)
            except KeyboardInterrupt:
                pass  # Ctrl-C ends a hold: the gateway vents after its watchdog_timeout
        try:
            # The gateway's verdict on the last set-point (or an earlier refusal). Discovery is not
            # symmetric: the gateway may match us a moment after we matched it and miss the first
            # message or its verdict; the same set-point is re-sent (new stamp) until judged.
            deadline = time.monotonic() + args.wait
            judged = lambda: watch.confirmed or watch.refusal is not None  # noqa: E731
            while True:
                _spin_until(node, min(deadline, time.monotonic() + _RESEND_S), judged)
                if judged() or time.monotonic() >= deadline:
                    break
                publish()
        finally:
            node.destroy_node()
    # Refused or unconfirmed is not a usage mistake (status 2) but a failed send: status 1.
    if watch.refusal is not None:
        r = watch.refusal
        print(f"bha: error: {topic}: set-point refused by the gateway ({r.reason}): {r.message}", file=sys.stderr)
        return 1
    if not watch.confirmed:
        print(f"bha: error: {topic}: no verdict from the gateway on setpoint_status within {args.wait:g} s "
              f"(sent {sent}; see the gateway's log)", file=sys.stderr)
        return 1
    print(f"accepted: {setpoint} on {topic}" + (f" ({sent} messages)" if args.hold > 0 else ""), file=sys.stderr)
    return 0


def _spin_until(node, deadline: float, done) -> None:
    """Serve `node`'s callbacks until monotonic `deadline` or until `done()`."""
    import rclpy

    while not done():
        left = deadline - time.monotonic()
        if left <= 0:
            return
        rclpy.spin_once(node, timeout_sec=min(left, 0.05))


def _record(args) -> int:
    from bha_ros.processes import find_executable

    exe = find_executable("recorder")
    cmd = [str(exe), "--ros-args", "-r", f"__ns:=/{args.namespace.strip('/')}", "-p", f"output:={args.output}"]
    if args.topics:
        cmd += ["-p", "topics:=[" + ",".join(args.topics) + "]"]
    os.execv(str(exe), cmd)
    return 0  # not reached: execv replaces this process


def _view(args) -> int:
    from bha_ros.processes import find_executable

    if not 0 <= args.port <= 65535:
        raise BhaError(f"--port {args.port} not allowed: 0..65535 (0 = any free port)")
    if not args.host.strip():
        raise BhaError("--host is empty: give an address to bind (127.0.0.1, 0.0.0.0, ...)")
    exe = find_executable("viewer")
    cmd = [str(exe), "--ros-args", "-r", f"__ns:=/{args.namespace.strip('/')}", "-p", f"host:={args.host}",
           "-p", f"port:={args.port}"]
    os.execv(str(exe), cmd)
    return 0  # not reached: execv replaces this process
