"""`main()` plumbing shared by every node: init, spin, clean stop, one-line errors."""
from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import TypeVar

import rclpy
import rclpy.logging
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from bha_ros.errors import BhaError
from bha_ros.nodes.parameters import use_sources
from bha_ros.nodes.ros_args import parse_ros_args
from bha_ros.supervision.supervisor import SupervisorWatch

N = TypeVar("N", bound=Node)

# How often the spin loop looks at the stop flag, s.
_STOP_POLL_S = 0.1


def run_node(name: str, factory: Callable[[], N], args: Sequence[str] | None = None,
             on_stop: Callable[[Executor, N], None] | None = None) -> int:
    """Create the node with `factory`, spin it until SIGINT/SIGTERM, then close it.

    rclpy's events executor serves the callbacks: it costs a fraction of the default
    executor's time per message, which is most of a node's command-to-state latency. Its
    spin() does not end on a signal, so SIGINT/SIGTERM only set a flag (no callback is cut
    off halfway) and the loop ends at the next poll; `on_stop(executor, node)` may then
    still spin (the recorder writes what has already arrived). A node may define `close()`
    for what must happen on every stop (venting the arm, closing a bag).
    A mistake in the ROS arguments (a params file that is missing, broken or not one, a
    malformed `-p`, an unknown parameter) or a BhaError while building the node (bad
    parameter or config) prints one line and returns 2: a user mistake is not a crash.
    A node started by a supervisor (`bha bringup`, the launch file: BHA_SUPERVISOR_PID in
    its environment) stops the same way, status 1, when that supervisor is gone (killed,
    its terminal closed): the gateway then vents, nothing runs on unwatched.
    A node that meets a fault it cannot work around (the recorder on a full disk) sets its
    `failure` attribute to the reason (raising from a callback would make the executor
    log a stack trace): the loop ends, `close()` runs, the reason is printed as one line
    and the status is 1; a BhaError from `close()` is reported the same way.
    """
    argv = list(args) if args is not None else list(sys.argv)
    try:
        use_sources(parse_ros_args(argv))
    except BhaError as exc:
        return _refuse(name, str(exc))
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    # rcl logs its own line before raising on arguments it cannot parse; the RCLError
    # says the same, so rcl's logger is silenced during init and only our line is shown.
    rclpy.logging.set_logger_level("rcl", rclpy.logging.LoggingSeverity.FATAL)
    try:
        init = rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:
        # What the check above does not foresee; rcl's text ends in source locations.
        return _refuse(name, "bad ROS arguments: " + str(exc).split(", at ")[0])
    finally:
        rclpy.logging.set_logger_level("rcl", rclpy.logging.LoggingSeverity.UNSET)
    with init:
        try:
            supervisor = SupervisorWatch.from_environment()
            node = factory()
        except BhaError as exc:
            return _refuse(name, str(exc))
        executor = EventsExecutor()
        executor.add_node(node)
        code = 0
        try:
            next_check, orphaned = time.monotonic(), ""
            while not stop.is_set() and not orphaned and getattr(node, "failure", None) is None:
                executor.spin_once(timeout_sec=_STOP_POLL_S)
                if supervisor is not None and time.monotonic() >= next_check:
                    next_check = time.monotonic() + _STOP_POLL_S
                    if not supervisor.alive():
                        orphaned = f"{supervisor.describe()} is gone: stopping (nothing runs unwatched)"
            failure = getattr(node, "failure", None) or orphaned or None
            if failure is not None:
                code = _refuse(name, failure, status=1)
            elif on_stop is not None:
                on_stop(executor, node)
        finally:
            close = getattr(node, "close", None)
            try:
                if close is not None:
                    close()
            except BhaError as exc:
                code = _refuse(name, str(exc), status=1)
            executor.shutdown()
            node.destroy_node()
    return code


def _refuse(name: str, message: str, status: int = 2) -> int:
    print(f"[{name}] error: {message}", file=sys.stderr)
    return status
