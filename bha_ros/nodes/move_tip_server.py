"""The controller's `move_tip` action server (bha_msgs/action/MoveTip) over the pure goal logic.

Admission (bha_ros.control.move_tip.GoalAdmission): one goal pending besides the one
running; a goal that arrives while another is pending is rejected at once (a flood of goals
cannot queue work). An accepted goal is then checked: one that cannot be run (bad field,
duration below the shortest move, frame that cannot be transformed, unreachable target,
controller disabled) ends aborted with the reason in result.message (a plain reject could
not tell the client why). Every accepted goal ends with a result.

Threads, so that no goal work runs on the control thread:
- the server thread: rclpy 9.1's events executor, which serves the controller's own
  callbacks, cannot run an action server (an async execute callback never resumes), so the
  server lives on a node of its own (`<controller>_move_tip`) spun by a default executor in
  this thread; it admits and checks goals, publishes feedback (`FEEDBACK_HZ`) and results;
- the solver thread: the goal's inverse statics and Jacobian, on a model of its own (a
  solve takes tens of milliseconds to seconds with the full model), then a rest as long as
  the solve (it holds the GIL: the control thread keeps at least half of the interpreter);
- the control thread: `poll` starts a solved goal (a few array assignments), `step` advances
  the running one. The control law is only ever touched by this thread.
"""
from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_system_default
from rclpy.service_introspection import ServiceIntrospectionState
from rclpy.task import Future

from bha_msgs.action import MoveTip
from bha_ros.control.move_tip import (
    ABORTED,
    CANCELED,
    SUCCEEDED,
    GoalAdmission,
    MoveTipGoal,
    MoveTipProgress,
    MoveTipSlot,
    Outcome,
    check_goal,
)
from bha_ros.errors import BhaError
from bha_ros.log_throttle import LogThrottle

# How often the server's and the solver's threads look at their stop flag, s.
_SPIN_POLL_S = 0.1
# Feedback of the running goal, Hz: a client prints a few lines a second; the control rate
# (50 Hz) would only load the machine.
FEEDBACK_HZ = 10.0
# The solver thread rests this long per second of solving.
_SOLVER_REST_PER_SOLVE = 1.0
# Goal requests the server's reader keeps while its thread is busy: rclpy's default (10) drops
# the rest under a flood, and a dropped request is never answered (the client waits forever);
# kept, each is answered (rejected at once if one is pending). 1000 = 5 s of a 200 goals/s flood.
GOAL_REQUEST_QOS = QoSProfile(depth=1000)
# On close, how long the server's executor may still spin to send the last results, s.
_CLOSE_FLUSH_S = 0.3


@dataclass
class _Job:
    """One accepted, checked goal on its way: rclpy's ServerGoalHandle and its end."""

    handle: Any
    done: Future
    goal: MoveTipGoal
    settle_s: float
    timeout_s: float


class MoveTipServer:
    """Runs one MoveTip goal at a time; the controller calls `poll` and `step` every period.

    Args:
        to_base: a PointStamped into the base frame, m (raises BhaError if it cannot); server thread.
        ready: raises BhaError if the controller cannot take a goal now (disabled); server thread.
        solve: the plan (feedforward, Jacobian) of a checked goal, raises BhaError if it
            cannot (unreachable); solver thread, so it must not touch the control law.
        start: start the move with a solved plan (raises BhaError if it cannot); control thread.
        hold: keep the present shape (on cancel); control thread.
        settings: (default duration s, settle time s, settle timeout s), read per goal.
    """

    def __init__(self, node: Node, to_base: Callable[[object], np.ndarray], ready: Callable[[], None],
                 solve: Callable[[MoveTipGoal], Any], start: Callable[[MoveTipGoal, Any], None],
                 hold: Callable[[], None], settings: Callable[[], tuple[float, float, float]]) -> None:
        self.to_base, self.ready, self.solve, self.start = to_base, ready, solve, start
        self.hold, self.settings = hold, settings
        self.slot = MoveTipSlot()
        self.admission = GoalAdmission(max_pending=1)
        self._admission_lock = threading.Lock()
        self._running: dict[int, _Job] = {}  # by id of the goal's MoveTipProgress
        self._executing = 0  # execute callbacks not yet returned (server thread only)
        self._to_solve: queue.SimpleQueue[_Job] = queue.SimpleQueue()
        self._solved: queue.SimpleQueue[tuple[_Job, Any]] = queue.SimpleQueue()
        self._log = node.get_logger()
        self._warnings = LogThrottle(self._log.warning)  # of three threads: under _warnings_lock
        self._warnings_lock = threading.Lock()
        self._node = rclpy.create_node(f"{node.get_name()}_move_tip", namespace=node.get_namespace(),
                                       context=node.context, start_parameter_services=False,
                                       use_global_arguments=False)  # no node-name remap: a name of its own
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self._node)
        self._server = ActionServer(self._node, MoveTip, "move_tip", self._execute, goal_callback=self._on_goal,
                                    cancel_callback=lambda _: CancelResponse.ACCEPT,
                                    goal_service_qos_profile=GOAL_REQUEST_QOS)
        self._node.create_timer(1.0 / FEEDBACK_HZ, self._publish_feedback)
        self._node.create_timer(1.0, lambda: self._warn(None, ""))
        # Goals, cancels and results also as events on move_tip/_action/*/_service_event,
        # stamped with the controller's clock: a bag of the session then holds what the arm
        # was asked to do (`bha plot` draws the goals' targets) beside feedback and status.
        self._server.configure_introspection(node.get_clock(), qos_profile_system_default,
                                             ServiceIntrospectionState.CONTENTS)
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._spin, name="move_tip", daemon=True),
                         threading.Thread(target=self._solve_goals, name="move_tip_solver", daemon=True)]
        for thread in self._threads:
            thread.start()

    # --- server thread ----------------------------------------------------------------------
    def _spin(self) -> None:
        while not self._stop.is_set() and self._node.context.ok():
            self._executor.spin_once(timeout_sec=_SPIN_POLL_S)

    def _on_goal(self, _goal: MoveTip.Goal) -> GoalResponse:
        with self._admission_lock:
            admitted = self.admission.admit()
        if admitted:
            return GoalResponse.ACCEPT
        self._warn("rejected", "move_tip goal rejected: another goal is pending (limit: one pending while one runs)")
        return GoalResponse.REJECT

    async def _execute(self, handle) -> MoveTip.Result:
        self._executing += 1
        try:
            return await self._run(handle)
        finally:
            self._executing -= 1

    async def _run(self, handle) -> MoveTip.Result:
        done: Future[Outcome] = Future(executor=self._executor)
        request = handle.request
        try:
            duration, settle_s, timeout_s = self.settings()
            goal = check_goal(self.to_base(request.target), request.tolerance, request.duration, duration)
            self.ready()
        except BhaError as exc:
            self._refuse(done, str(exc))
        else:
            self._to_solve.put(_Job(handle, done, goal, settle_s, timeout_s))
        outcome = await done
        if outcome is None:  # every goal ends with an outcome (set by _end or a refusal)
            raise RuntimeError("move_tip goal ended without an outcome")
        {SUCCEEDED: handle.succeed, ABORTED: handle.abort, CANCELED: handle.canceled}[outcome.status]()
        return MoveTip.Result(error=outcome.error_m, elapsed=outcome.elapsed_s, message=outcome.message)

    def _publish_feedback(self) -> None:
        current = self.slot.current  # the control thread may end it meanwhile: feedback is then harmless
        job = self._running.get(id(current)) if current is not None else None
        if current is not None and job is not None:
            job.handle.publish_feedback(MoveTip.Feedback(error=current.error_m, phase=current.phase,
                                                         elapsed=current.elapsed_s))

    # --- solver thread ----------------------------------------------------------------------
    def _solve_goals(self) -> None:
        while not self._stop.is_set():
            try:
                job = self._to_solve.get(timeout=_SPIN_POLL_S)
            except queue.Empty:
                continue
            if job.handle.is_cancel_requested:
                self._refuse(job.done, "cancelled before it started", CANCELED)
                continue
            started = time.monotonic()
            try:
                plan = self.solve(job.goal)
            except BhaError as exc:
                self._refuse(job.done, str(exc))
                continue
            finally:
                # A solve holds Python's GIL nearly all the time (scipy, numba kernels that
                # keep it): rest as long as it took, so that the control thread gets at least
                # half of the interpreter whatever the goal rate.
                self._stop.wait(_SOLVER_REST_PER_SOLVE * (time.monotonic() - started))
            self._solved.put((job, plan))

    # --- control thread ---------------------------------------------------------------------
    def close(self) -> None:
        """End every goal (aborted), stop the threads and the server's node."""
        self._stop.set()
        for thread in self._threads[1:]:
            thread.join(2 * _SPIN_POLL_S)
        self.preempt("the controller is stopping")
        for pending in (self._to_solve, self._solved):
            while True:
                try:
                    item = pending.get_nowait()
                except queue.Empty:
                    break
                job = item[0] if isinstance(item, tuple) else item
                self._refuse(job.done, "the controller is stopping")
        self._threads[0].join(2 * _SPIN_POLL_S)
        deadline = time.monotonic() + _CLOSE_FLUSH_S
        while not self._threads[0].is_alive() and self._executing and time.monotonic() < deadline:
            self._executor.spin_once(timeout_sec=0.02)  # send the results just set before the node goes
        self._server.destroy()
        self._executor.shutdown()
        self._node.destroy_node()

    @property
    def active(self) -> bool:
        return self.slot.current is not None

    def poll(self) -> None:
        """Start the goals solved since the last period (the newest preempts the others)."""
        while True:
            try:
                job, plan = self._solved.get_nowait()
            except queue.Empty:
                return
            if job.handle.is_cancel_requested:
                self._refuse(job.done, "cancelled before it started", CANCELED)
                continue
            try:
                self.start(job.goal, plan)
            except BhaError as exc:
                self._refuse(job.done, str(exc))
                continue
            self._release()
            progress = MoveTipProgress(job.goal, job.settle_s, job.timeout_s)
            previous = self.slot.current
            self._running[id(progress)] = job
            preempted = self.slot.start(progress)
            if previous is not None and preempted is not None:
                self._end(previous, preempted)
            self._log.info(f"move_tip: to {np.round(job.goal.target_m, 4).tolist()} m within "
                           f"{job.goal.tolerance_m * 1e3:g} mm, move {job.goal.duration_s:g} s")

    def step(self, dt_s: float, tip_m: np.ndarray) -> None:
        """One control period with the measured tip (base frame, m)."""
        current = self.slot.current
        if current is None:
            return
        if self._running[id(current)].handle.is_cancel_requested:
            self.hold()
            cancelled = self.slot.cancel()
            if cancelled is not None:  # always, as a goal is running
                self._end(current, cancelled)
            return
        outcome = self.slot.step(dt_s, float(np.linalg.norm(np.asarray(tip_m) - current.goal.target_m)))
        if outcome is not None:
            self._end(current, outcome)

    def preempt(self, why: str) -> None:
        """End the running goal, aborted with `why` (a streamed target, lost feedback, ...)."""
        current = self.slot.current
        if current is not None:
            outcome = self.slot.preempt(why)
            if outcome is not None:  # always, as a goal is running
                self._end(current, outcome)

    # --- any thread -------------------------------------------------------------------------
    def _release(self) -> None:
        with self._admission_lock:
            self.admission.release()

    def _refuse(self, done: Future, why: str, status: str = ABORTED) -> None:
        """End a goal that never ran (it was pending)."""
        self._release()
        if status == ABORTED:
            self._warn("aborted", f"move_tip goal aborted: {why}")
        done.set_result(Outcome(status, math.nan, 0.0, why))

    def _warn(self, reason: str | None, message: str) -> None:
        """A throttled warning; reason None writes the summaries that are due."""
        with self._warnings_lock:
            if reason is None:
                self._warnings.flush()
            else:
                self._warnings.warn(reason, message)

    def _end(self, progress: MoveTipProgress, outcome: Outcome) -> None:
        self._running.pop(id(progress)).done.set_result(outcome)
