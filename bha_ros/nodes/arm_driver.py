"""One driver per arm on the graph: a latched claim topic that a second driver finds.

The node that drives an arm (the gateway, `arm_driver`; the simulator, which is the arm in
simulation, `sim/arm_driver`) publishes one latched std_msgs/String, e.g. "/bha/pressure_command
(pid 1234 on host rig)", from the moment it drives the arm until it stops (the publisher is
destroyed then, and with it the latched sample). Before it starts driving, a node waits up to
``wait_s`` for such a claim (discovery takes a moment) and refuses with the claim's text.

Two drivers started within the same ``wait_s`` can both miss each other; each also watches the
topic while it drives (`watch`) and reports another claim on its diagnostics and log.
"""
from __future__ import annotations

import os
import re
import socket
import time
from collections.abc import Callable

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.wait_for_message import wait_for_message
from std_msgs.msg import String

from bha_ros.errors import BhaError
from bha_ros.nodes.parameters import ParamSpec

DEFAULT_DRIVER_WAIT_S = 1.0
DRIVER_CHECK = ParamSpec("driver_check", DEFAULT_DRIVER_WAIT_S, "Before driving the arm (gateway and simulator: "
                         "at start) look this long for another node driving this namespace's arm and "
                         "refuse if one answers, s; 0 = no check", minimum=0.0, maximum=30.0, read_only=True)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


_STARTED_S = time.time()  # when this process started, s since the epoch: the older claim stands


def claim_text(node: Node) -> str:
    """Who this node is, one line: its full name, process id, host and start time."""
    return (f"{node.get_fully_qualified_name()} (pid {os.getpid()} on {socket.gethostname()}, "
            f"started {_STARTED_S:.3f})")


def is_newer(own: str, other: str) -> bool:
    """True if claim `own` started after claim `other` (it should give way); False if it did
    not or a time is missing."""
    mine, theirs = (re.search(r"started (\d+\.\d+)\)", text) for text in (own, other))
    return mine is not None and theirs is not None and float(mine.group(1)) > float(theirs.group(1))


def arm_name(node: Node) -> str:
    return node.get_namespace()


def find_driver(node: Node, topic: str, wait_s: float) -> str | None:
    """The claim of another driver on ``topic`` (relative to ``node``'s namespace), waiting up
    to ``wait_s``; None if none answered. Runs on a probe node of its own, so that it may be
    called from a callback of a node that an executor spins."""
    if wait_s <= 0:
        return None
    probe = Node(f"{node.get_name()}_driver_check", namespace=node.get_namespace(), context=node.context,
                 start_parameter_services=False, enable_rosout=False)
    try:
        found, msg = wait_for_message(String, probe, topic, qos_profile=LATCHED, time_to_wait=wait_s)
    finally:
        probe.destroy_node()
    return msg.data if found and msg is not None else None


def claim(node: Node, topic: str, wait_s: float, what: str = "driven") -> Publisher:
    """Refuse (BhaError, one line) if another node drives this arm, else publish the claim and
    return its publisher (destroy it when the node stops driving)."""
    other = find_driver(node, topic, wait_s)
    if other is not None:
        raise BhaError(f"arm {arm_name(node)} already {what} by {other}: stop that one first "
                       f"(one {node.get_name()} per arm and namespace)")
    pub = node.create_publisher(String, topic, LATCHED)
    pub.publish(String(data=claim_text(node)))
    return pub


def watch(node: Node, topic: str, on_other: Callable[[str], None]) -> None:
    """Call ``on_other(claim)`` for every claim on ``topic`` that is not this node's own."""
    own = claim_text(node)

    def heard(msg: String) -> None:
        if msg.data != own:
            on_other(msg.data)

    node.create_subscription(String, topic, heard, LATCHED)


def step_down_if_newer(node: Node, topic: str, what: str = "driven") -> None:
    """Watch ``topic`` and, when another claim is older than this node's (discovery missed it
    at the start), set the node's ``failure`` (bha_ros.nodes.runner stops it with that line)."""
    own = claim_text(node)

    def other(claim: str) -> None:
        if is_newer(own, claim) and getattr(node, "failure", None) is None:
            node.failure = (f"arm {arm_name(node)} already {what} by {claim}: stop that one first "  # type: ignore[attr-defined]
                            f"(one {node.get_name()} per arm and namespace)")

    watch(node, topic, other)

