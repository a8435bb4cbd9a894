"""`bha enable` and `bha vent`: the nodes' own switches (`~/enable`, `~/vent`) from the shell."""
from __future__ import annotations

import sys

from bha_ros.cli_args import add_namespace
from bha_ros.errors import BhaError
from bha_ros.service_call import call_service, node_path

SWITCHABLE = ("pressure_command", "controller")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "enable", help="switch the gateway (pressure_command) or the controller on or off",
        description="Calls the node's ~/enable service. `bha enable off` switches the gateway off: it "
                    "vents (slew-limited) and refuses set-points until `bha enable on`, which also makes "
                    "a CAN link that gave up try again. `--node controller` switches only the controller "
                    "(it stops publishing set-points; the gateway's watchdog then vents).")
    p.add_argument("state", choices=("on", "off"))
    p.add_argument("--node", choices=SWITCHABLE, default="pressure_command",
                   help="which node (default pressure_command)")
    add_namespace(p, help="namespace of the node")
    _add_wait(p)
    p.set_defaults(handler=_enable)
    v = subparsers.add_parser(
        "vent", help="vent the arm through the gateway (slew-limited to 0 bar)",
        description="Calls pressure_command's ~/vent service: the gateway ramps every bellows to 0 Pa at "
                    "its slew rate (about 0.15 s from 1.5 bar) and holds it there until a new set-point "
                    "arrives. When the vent cannot reach the arm now (a CAN link that failed) it says so and "
                    "exits 2; the vent stays queued and goes out as soon as the terminal answers. For a stop "
                    "that refuses set-points too, use `bha enable off`.")
    add_namespace(v, help="namespace of the gateway")
    _add_wait(v)
    v.set_defaults(handler=_vent)


def _add_wait(p) -> None:
    p.add_argument("--wait", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the node's service (default 5)")


def _switch(args, node_name: str, service: str, srv_type, request) -> int:
    """Call `<namespace>/<node_name>/<service>` once; print the node's reply, or refuse."""
    import rclpy

    name = f"{node_path(args.namespace, node_name)}/{service}"
    with rclpy.init():
        node = rclpy.create_node("bha_service_call")
        try:
            reply = call_service(node, srv_type, name, request, args.wait)
        finally:
            node.destroy_node()
    if not reply.success:
        raise BhaError(f"{name}: {reply.message}")  # the node's reply says what did not happen
    print(f"{node_name}: {reply.message}", file=sys.stderr)
    return 0


def _enable(args) -> int:
    from std_srvs.srv import SetBool

    return _switch(args, args.node, "enable", SetBool, SetBool.Request(data=args.state == "on"))


def _vent(args) -> int:
    from std_srvs.srv import Trigger

    return _switch(args, "pressure_command", "vent", Trigger, Trigger.Request())
