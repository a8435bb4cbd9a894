"""One blocking service call from a short-lived command-line node (no ros2cli needed)."""
from __future__ import annotations

import os
import time
from typing import Any

from bha_ros.errors import BhaError


def node_path(namespace: str, node: str) -> str:
    """The fully qualified name of `node` in `namespace` (one leading slash, none doubled)."""
    return f"/{namespace.strip('/')}/{node}".replace("//", "/")


def call_service(node: Any, srv_type: Any, name: str, request: Any, wait_s: float, *,
                 what: str = "the node running") -> Any:
    """Call service `name` of type `srv_type` and return its response.

    Waits up to `wait_s` for the service and then at least 30 s for the reply (a transition
    may open a bus or vent); raises BhaError with the domain id when nothing answers.
    """
    import rclpy

    client = node.create_client(srv_type, name)
    try:
        if not client.wait_for_service(timeout_sec=wait_s):
            raise BhaError(f"no service {name} after {wait_s:g} s: is {what} (in ROS_DOMAIN_ID "
                           f"{os.environ.get('ROS_DOMAIN_ID', '0')})?")
        future = client.call_async(request)
        deadline = time.monotonic() + max(wait_s, 30.0)
        while not future.done():
            if time.monotonic() > deadline:
                raise BhaError(f"{name}: no reply")
            rclpy.spin_once(node, timeout_sec=0.05)
        return future.result()
    finally:
        node.destroy_client(client)
