"""`main()` plumbing shared by every node: init, spin, clean stop, one-line errors."""
from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from bha_ros.errors import BhaError


def run_node(name: str, factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create the node with `factory`, spin it until Ctrl-C/SIGTERM, then close it.

    A node may define `close()` for work that must happen on every stop (venting the
    arm, closing a bag); it runs after spinning ends, whatever ended it.
    A BhaError while building the node (bad parameter or config) prints one line and
    returns 2: a user mistake is not a crash.
    """
    try:
        with rclpy.init(args=list(args) if args is not None else None):
            try:
                node = factory()
            except BhaError as exc:
                print(f"[{name}] error: {exc}", file=sys.stderr)
                return 2
            try:
                rclpy.spin(node)
            except (KeyboardInterrupt, ExternalShutdownException):
                pass
            except RCLError:
                # A signal shut the context down while a callback was publishing: that is
                # a normal stop. Anything else is a real error.
                if node.context.ok():
                    raise
            finally:
                close = getattr(node, "close", None)
                if close is not None:
                    close()
                node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0
