"""`main()` plumbing shared by every node: init, spin, clean stop, one-line errors."""
from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from bha_ros.errors import BhaError

# How often the spin loop looks at the stop flag, s.
_STOP_POLL_S = 0.1


def run_node(name: str, factory: Callable[[], Node], args: Sequence[str] | None = None,
             on_stop: Callable[[Executor, Node], None] | None = None) -> int:
    """Create the node with `factory`, spin it until SIGINT/SIGTERM, then close it.

    rclpy's events executor serves the callbacks: it costs a fraction of the default
    executor's time per message, which is most of a node's command-to-state latency. Its
    spin() does not end on a signal, so SIGINT/SIGTERM only set a flag (no callback is cut
    off halfway) and the loop ends at the next poll; `on_stop(executor, node)` may then
    still spin (the recorder writes what has already arrived). A node may define `close()`
    for what must happen on every stop (venting the arm, closing a bag).
    A BhaError while building the node (bad parameter or config) prints one line and
    returns 2: a user mistake is not a crash.
    """
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    with rclpy.init(args=list(args) if args is not None else None,
                    signal_handler_options=SignalHandlerOptions.NO):
        try:
            node = factory()
        except BhaError as exc:
            print(f"[{name}] error: {exc}", file=sys.stderr)
            return 2
        executor = EventsExecutor()
        executor.add_node(node)
        try:
            while not stop.is_set():
                executor.spin_once(timeout_sec=_STOP_POLL_S)
            if on_stop is not None:
                on_stop(executor, node)
        finally:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            executor.shutdown()
            node.destroy_node()
    return 0
