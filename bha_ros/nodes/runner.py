"""`main()` plumbing shared by every node: init, spin, clean stop, one-line errors."""
from __future__ import annotations

import atexit
import os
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
# A finished node still serves this long: the reply to its last request (a lifecycle
# shutdown) reaches the caller, and a state query right after it gets an answer, s.
_FINISH_LINGER_S = 0.5
# A callback still running this long after SIGINT/SIGTERM is cut off, s: with the poll, the
# longest close (the recorder's drain, 1 s) and the exit, a stop stays within 2 s.
CALLBACK_GRACE_S = 0.5


def run_node(name: str, factory: Callable[[], N], args: Sequence[str] | None = None,
             on_stop: Callable[[Executor, N], None] | None = None) -> int:
    """Create the node with `factory`, spin it until SIGINT/SIGTERM, then close it.

    rclpy's events executor serves the callbacks: it costs a fraction of the default
    executor's time per message, which is most of a node's command-to-state latency. Its
    spin() does not end on a signal, so SIGINT/SIGTERM set a flag and the loop ends at the
    next poll; `on_stop(executor, node)` may then still spin (the recorder writes what has
    already arrived). A node may define `close()` for what must happen on every stop
    (venting the arm, closing a bag). Every stop is bounded (docs/ros.md, "Stopping"): a
    signal while the node is still being built ends the build at once (there is nothing
    to close yet); a callback still running `CALLBACK_GRACE_S` after the signal is cut
    off; and run as an executable (`args` None) the process ends right after the clean
    stop, without the interpreter's own teardown (finalising numba's, scipy's and rclpy's
    objects module by module), which took 0.5 s idle and over 2 s on a loaded machine.
    A mistake in the ROS arguments (a params file that is missing, broken or not one, a
    malformed `-p`, an unknown parameter) or a BhaError while building the node (bad
    parameter or config) prints one line and returns 2: a user mistake is not a crash.
    A node started by a supervisor (`bha bringup`, the launch file: BHA_SUPERVISOR_PID in
    its environment) stops the same way, status 1, when that supervisor is gone (killed,
    its terminal closed): the gateway then vents, nothing runs on unwatched.
    A node that meets a fault it cannot work around (the recorder on a full disk) sets its
    `failure` attribute to the reason (raising from a callback would make the executor
    log a stack trace): the loop ends, `close()` runs, the reason is printed as one line
    and the status is 1; a BhaError from `close()` is reported the same way. A node whose
    job is over (a lifecycle shutdown) sets its `finished` attribute: the loop ends, `close()`
    runs and the status is 0.
    """
    argv = list(args) if args is not None else list(sys.argv)
    try:
        use_sources(parse_ros_args(argv))
    except BhaError as exc:
        return _refuse(name, str(exc))
    stop = _Stop(name)
    # rcl logs its own line before raising on arguments it cannot parse; the RCLError
    # says the same, so rcl's logger is silenced during init and only our line is shown.
    rclpy.logging.set_logger_level("rcl", rclpy.logging.LoggingSeverity.FATAL)
    try:
        init = rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:
        # What the check above does not foresee; rcl's text ends in source locations.
        return _refuse(name, "bad ROS arguments: " + str(exc).split(", at ")[0])
    except _StopRequested:
        return _exit(0, args)
    finally:
        rclpy.logging.set_logger_level("rcl", rclpy.logging.LoggingSeverity.UNSET)
    code = 0
    with init:
        try:
            supervisor = SupervisorWatch.from_environment()
            node = stop.building(factory)
        except BhaError as exc:
            # Past the interpreter's teardown too: a half-built node's DDS entities made
            # that teardown hang for a minute once under load.
            return _exit(_refuse(name, str(exc)), args)
        except _StopRequested:
            return _exit(0, args)
        executor = EventsExecutor()
        executor.add_node(node)
        try:
            next_check, orphaned = time.monotonic(), ""
            try:
                while not (stop.requested or orphaned or getattr(node, "finished", False)) \
                        and getattr(node, "failure", None) is None:
                    executor.spin_once(timeout_sec=_STOP_POLL_S)
                    if supervisor is not None and time.monotonic() >= next_check:
                        next_check = time.monotonic() + _STOP_POLL_S
                        if not supervisor.alive():
                            orphaned = f"{supervisor.describe()} is gone: stopping (nothing runs unwatched)"
            except _StopRequested:
                pass  # a callback overran the grace after the signal: cut off
            stop.stopping()  # on_stop and close run to their end
            if getattr(node, "finished", False):
                _linger(executor)
            failure = getattr(node, "failure", None) or orphaned or None
            if failure is not None:
                code = _refuse(name, failure, status=1)
            elif on_stop is not None:
                on_stop(executor, node)
        finally:
            stop.stopping()
            close = getattr(node, "close", None)
            try:
                if close is not None:
                    close()
            except BhaError as exc:
                code = _refuse(name, str(exc), status=1)
            executor.shutdown()
            node.destroy_node()
    return _exit(code, args)


class _StopRequested(BaseException):
    """Raised in the main thread to end a node build, or a callback, that a stop is waiting for."""


class _Stop:
    """The SIGINT/SIGTERM handler and where the main thread is: building, spinning, stopping.

    Python runs the handler in the main thread between two bytecodes, also inside a callback
    the executor runs. Building: the handler raises _StopRequested at once. Spinning: it only
    sets `requested` (the loop ends at its next poll, no callback is cut halfway); a timer
    re-raises the signal after CALLBACK_GRACE_S, and if the loop is still spinning then, the
    handler raises _StopRequested in the callback that holds it up. Stopping (on_stop,
    close): never interrupted, those must run to their end.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.requested = False
        self._phase = "building"
        self._overdue = False
        self._timer: threading.Timer | None = None
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._on_signal)

    def building(self, factory: Callable[[], N]) -> N:
        """The node from `factory`; spinning from its return on (the caller's loop looks at
        `requested` before its first spin)."""
        if self.requested:
            raise _StopRequested
        node = factory()
        self._phase = "spinning"
        if self.requested:
            self._arm()
        return node

    def stopping(self) -> None:
        self._phase = "stopping"
        if self._timer is not None:
            self._timer.cancel()

    def _on_signal(self, signum: int, _frame) -> None:
        first = not self.requested
        self.requested = True
        if self._phase == "building":
            raise _StopRequested
        if self._phase == "spinning" and self._overdue:
            # The executor logs the cut-off callback's traceback; this line says why.
            print(f"[{self.name}] a callback was still running {CALLBACK_GRACE_S:g} s after the stop signal: cut off",
                  file=sys.stderr, flush=True)
            raise _StopRequested
        if first and self._phase == "spinning":
            self._arm()

    def _arm(self) -> None:
        def overdue() -> None:
            self._overdue = True
            if self._phase == "spinning":
                signal.raise_signal(signal.SIGINT)  # its handler runs in the main thread

        self._timer = threading.Timer(CALLBACK_GRACE_S, overdue)
        self._timer.daemon = True
        self._timer.start()


def _exit(code: int, args: Sequence[str] | None) -> int:
    """`code`; as an executable (args None) end the process now, past the interpreter's
    teardown (the ROS context is destroyed and the atexit handlers run: rclpy's, logging's)."""
    if args is None:
        # The DDS participant goes now (what the garbage collector would do): the others see
        # this node leave at once, not when its lease runs out.
        rclpy.get_default_context().destroy()
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _linger(executor: Executor) -> None:
    deadline = time.monotonic() + _FINISH_LINGER_S
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=_STOP_POLL_S)


def _refuse(name: str, message: str, status: int = 2) -> int:
    print(f"[{name}] error: {message}", file=sys.stderr)
    return status
