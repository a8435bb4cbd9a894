"""The controller's `move_tip` action server (bha_msgs/action/MoveTip) over the pure goal logic.

Every goal is accepted and then checked: one that cannot be run (bad field, frame that
cannot be transformed, unreachable target, controller disabled) ends aborted at once with
the reason in result.message (a plain reject would tell the client nothing). The goal's
phases, settling and preemption are bha_ros.control.move_tip's; this module turns them into
goal-handle calls and feedback.

Threads: rclpy 9.1's events executor, which serves the controller's own callbacks, cannot run
an action server (an async execute callback never resumes). The server therefore lives on a
node of its own (`<controller>_move_tip`) spun by a default executor in a thread of its own,
and only queues goals there: the controller's thread takes them in `poll`, so the control law
is only ever touched by that one thread.
"""
from __future__ import annotations

import math
import queue
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from rclpy.action import ActionServer, CancelResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_system_default
from rclpy.service_introspection import ServiceIntrospectionState
from rclpy.task import Future

from bha_msgs.action import MoveTip
from bha_ros.control.move_tip import (
    ABORTED,
    CANCELED,
    SUCCEEDED,
    MoveTipGoal,
    MoveTipProgress,
    MoveTipSlot,
    Outcome,
    check_goal,
)
from bha_ros.errors import BhaError

# How often the server's thread looks at its stop flag, s.
_SPIN_POLL_S = 0.1


class MoveTipServer:
    """Runs one MoveTip goal at a time; the controller calls `poll` and `step` every period.

    Args:
        to_base: a PointStamped into the base frame, m (raises BhaError if it cannot).
        begin: start the move to a checked goal (raises BhaError if it cannot, e.g. unreachable).
        hold: keep the present shape (on cancel).
        settings: (default duration s, settle time s, settle timeout s), read per goal.
    """

    def __init__(self, node: Node, to_base: Callable[[object], np.ndarray], begin: Callable[[MoveTipGoal], None],
                 hold: Callable[[], None], settings: Callable[[], tuple[float, float, float]]) -> None:
        self.to_base, self.begin, self.hold, self.settings = to_base, begin, hold, settings
        self.slot = MoveTipSlot()
        self._running: dict[int, tuple[Any, Future[Outcome]]] = {}  # (rclpy's ServerGoalHandle, its end)
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._log = node.get_logger()
        self._node = rclpy.create_node(f"{node.get_name()}_move_tip", namespace=node.get_namespace(),
                                       context=node.context, start_parameter_services=False,
                                       use_global_arguments=False)  # no node-name remap: a name of its own
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self._node)
        self._server = ActionServer(self._node, MoveTip, "move_tip", self._execute,
                                    cancel_callback=lambda _: CancelResponse.ACCEPT)
        # Goals, cancels and results also as events on move_tip/_action/*/_service_event,
        # stamped with the controller's clock: a bag of the session then holds what the arm
        # was asked to do (`bha plot` draws the goals' targets) beside feedback and status.
        self._server.configure_introspection(node.get_clock(), qos_profile_system_default,
                                             ServiceIntrospectionState.CONTENTS)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="move_tip", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self._node.context.ok():
            self._executor.spin_once(timeout_sec=_SPIN_POLL_S)

    def close(self) -> None:
        """Abort a running goal, stop the server's thread and node."""
        self.preempt("the controller is stopping")
        self._stop.set()
        self._thread.join(5.0)
        self._server.destroy()
        self._executor.shutdown()
        self._node.destroy_node()

    @property
    def active(self) -> bool:
        return self.slot.current is not None

    def poll(self) -> None:
        """Start the goals that arrived since the last period (the newest preempts the others)."""
        while True:
            try:
                handle, done = self._inbox.get_nowait()
            except queue.Empty:
                return
            request = handle.request
            try:
                duration, settle_s, timeout_s = self.settings()
                goal = check_goal(self.to_base(request.target), request.tolerance, request.duration, duration)
                self.begin(goal)
            except BhaError as exc:
                self._log.warning(f"move_tip goal aborted: {exc}")
                done.set_result(Outcome(ABORTED, math.nan, 0.0, str(exc)))
                continue
            progress = MoveTipProgress(goal, settle_s, timeout_s)
            previous = self.slot.current
            self._running[id(progress)] = (handle, done)
            preempted = self.slot.start(progress)
            if previous is not None and preempted is not None:
                self._end(previous, preempted)
            self._log.info(f"move_tip: to {np.round(goal.target_m, 4).tolist()} m within "
                           f"{goal.tolerance_m * 1e3:g} mm, move {goal.duration_s:g} s")

    def step(self, dt_s: float, tip_m: np.ndarray) -> None:
        """One control period with the measured tip (base frame, m)."""
        current = self.slot.current
        if current is None:
            return
        handle, _ = self._running[id(current)]
        if handle.is_cancel_requested:
            self.hold()
            cancelled = self.slot.cancel()
            if cancelled is not None:  # always, as a goal is running
                self._end(current, cancelled)
            return
        error = float(np.linalg.norm(np.asarray(tip_m) - current.goal.target_m))
        outcome = self.slot.step(dt_s, error)
        handle.publish_feedback(MoveTip.Feedback(error=error, phase=current.phase, elapsed=current.elapsed_s))
        if outcome is not None:
            self._end(current, outcome)

    def preempt(self, why: str) -> None:
        """End the running goal, aborted with `why` (a streamed target, lost feedback, ...)."""
        current = self.slot.current
        if current is not None:
            outcome = self.slot.preempt(why)
            if outcome is not None:  # always, as a goal is running
                self._end(current, outcome)

    async def _execute(self, handle) -> MoveTip.Result:
        # On the server's thread: hand the goal to the controller's thread and wait for its end.
        done: Future[Outcome] = Future(executor=self._executor)
        self._inbox.put((handle, done))
        outcome = await done
        if outcome is None:  # every goal ends with an outcome (set by _end or an abort)
            raise RuntimeError("move_tip goal ended without an outcome")
        {SUCCEEDED: handle.succeed, ABORTED: handle.abort, CANCELED: handle.canceled}[outcome.status]()
        return MoveTip.Result(error=outcome.error_m, elapsed=outcome.elapsed_s, message=outcome.message)

    def _end(self, progress: MoveTipProgress, outcome: Outcome) -> None:
        _, done = self._running.pop(id(progress))
        done.set_result(outcome)
