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


def _state_if_there(node, name: str) -> str | None:
    from lifecycle_msgs.srv import GetState

    try:
        return _call(node, GetState, name, GetState.Request(), 0.5).current_state.label
    except BhaError:
        return None


def _failure(node, base: str, args, before: str, after: str) -> str:
    """Why a transition did not happen: the node's own reason (its ~/transition_error, where it
    has one) when the transition ran and failed, else which transitions the state allows."""
    from lifecycle_msgs.srv import GetAvailableTransitions
    from std_srvs.srv import Trigger

    if before == after:
        try:
            reason = _call(node, Trigger, f"{base}/transition_error", Trigger.Request(), 1.0).message
        except BhaError:
            reason = ""  # a managed node without that service: only its log says why
        if reason.startswith(f"{args.action} failed"):
            return f"{reason} ({args.node} stays {after})"
    allowed = _call(node, GetAvailableTransitions, f"{base}/get_available_transitions",
                    GetAvailableTransitions.Request(), args.wait).available_transitions
    labels = sorted({t.transition.label for t in allowed if t.transition.label in TRANSITIONS})
    return (f"{args.action} refused or failed: {args.node} was {before}, is {after} "
            f"(allowed from {before}: {', '.join(labels) or 'none'}; the node's log says why)")


def _run(args) -> int:
    import rclpy
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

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
            if reply.success and args.action == "shutdown":
                # The gateway ends its process on shutdown: it may be gone already.
                after = _state_if_there(node, f"{base}/get_state") or "finalized (process ended)"
            else:
                after = _call(node, GetState, f"{base}/get_state", GetState.Request(), args.wait).current_state.label
            if not reply.success:
                raise BhaError(_failure(node, base, args, before, after))
        finally:
            node.destroy_node()
    print(f"{args.node}: {before} -> {after}", file=sys.stderr)
    return 0
