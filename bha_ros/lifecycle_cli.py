"""`bha lifecycle`: show or change the state of a managed node (the pressure_command gateway),
through the node's standard lifecycle services, without ros2cli."""
from __future__ import annotations

import sys

from bha_ros.cli_args import add_namespace
from bha_ros.errors import BhaError
from bha_ros.service_call import call_service, node_path

TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "lifecycle", help="show or change the lifecycle state of the gateway (pressure_command)",
        description="Managed-node control. pressure_command starts unconfigured on the CAN backend "
                    "(autostart false): `bha lifecycle configure` opens the bus, `activate` starts the "
                    "terminal's closed loop (vented) and forwarding, `deactivate` vents and stops it, "
                    "`cleanup` closes the bus, `shutdown` ends it. `state` prints the current state.")
    p.add_argument("action", choices=("state",) + TRANSITIONS, help="state, or the transition to request")
    p.add_argument("--node", default="pressure_command", help="node name (default pressure_command)")
    add_namespace(p, help="namespace of the node")
    p.add_argument("--wait", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the node's services (default 5)")
    p.set_defaults(handler=_run)


def _call(node, srv_type, name: str, request, wait_s: float):
    return call_service(node, srv_type, name, request, wait_s, what="the node running and a managed node")


def _run(args) -> int:
    import rclpy
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState

    base = node_path(args.namespace, args.node)
    with rclpy.init():
        node = rclpy.create_node("bha_lifecycle")
        try:
            before = _call(node, GetState, f"{base}/get_state", GetState.Request(), args.wait).current_state.label
            if args.action == "state":
                print(before)
                return 0
            reply = _call(node, ChangeState, f"{base}/change_state",
                          ChangeState.Request(transition=Transition(label=args.action)), args.wait)
            after = _call(node, GetState, f"{base}/get_state", GetState.Request(), args.wait).current_state.label
            if not reply.success:
                allowed = _call(node, GetAvailableTransitions, f"{base}/get_available_transitions",
                                GetAvailableTransitions.Request(), args.wait).available_transitions
                labels = sorted({t.transition.label for t in allowed if t.transition.label in TRANSITIONS})
                raise BhaError(f"{args.action} refused or failed: {args.node} was {before}, is {after} "
                               f"(allowed from {before}: {', '.join(labels) or 'none'}; the node's log says why)")
        finally:
            node.destroy_node()
    print(f"{args.node}: {before} -> {after}", file=sys.stderr)
    return 0
