"""The controller's end-effector actions: `gripper_cmd` (control_msgs/action/GripperCommand) and
`rotate` (bha_msgs/action/Rotate), over the pure goal logic of bha_ros.control.end_effector_goal.

A goal is checked against the model's laws (a position or angle outside the range ends it
aborted at once, the reason in the log and, for `rotate`, in result.message), then its
channel pressure is held: the controller publishes the held end-effector channels as
end-effector-only set-points under its own source name every control period (the gateway
keeps the bellows' set-point), so the arm keeps one owner and the watchdog stays fed. The
hold outlives the goal (a closed gripper keeps its object) until the controller is disabled
or another source takes the arm, or the gateway refuses its value (the goal then ends aborted
with the gateway's reason). One goal per channel: a newer one preempts it (aborted).

Measurements: the gripper's opening from the board's sensor (`board_sensors`,
gripper_opening, as the hardware reports it), else the simulator's `arm_state` joint; the
rotation's angle from `arm_state` (the real arm has no rotation sensor: without a simulator
a rotate goal ends aborted, "no rotation measurement"); each channel's pressure from
`pressure` (the valve output, or the terminal's read-back on CAN) for the gripper's stall.
The effort of control_msgs' result is NaN: nothing measures the fingers' force; max_effort is
checked (finite, >= 0) but cannot be enforced and says so in the log.

Threads, as MoveTipServer: the action servers and the subscriptions on a node of their own
(`<controller>_end_effector`) spun in a thread (rclpy's events executor, which serves the
controller, cannot run an action server); `step` and `setpoint` from the control thread.
"""
from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import rclpy
from control_msgs.action import GripperCommand
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future

from bha_msgs.action import Rotate
from bha_msgs.msg import ArmState, BellowsPressures, BoardSensors
from bha_ros.control.end_effector_goal import (
    ABORTED,
    CANCELED,
    GRIPPER,
    ROTATION,
    SUCCEEDED,
    JointOutcome,
    JointProgress,
    Settling,
    gripper_goal,
    refused_channel,
    rotation_goal,
)
from bha_ros.errors import BhaError
from bha_ros.model.end_effector import EndEffectorParams

# How often the server thread looks at its stop flag, s.
_SPIN_POLL_S = 0.1
# Feedback of running goals, Hz.
FEEDBACK_HZ = 10.0
# On close, how long the server's executor may still spin to send the last results, s.
_CLOSE_FLUSH_S = 0.3


@dataclass
class _Job:
    handle: Any
    done: Future
    progress: JointProgress


@dataclass(frozen=True)
class EndEffectorSettings:
    """Per goal: the tolerances (m, rad) and the settling (bha_ros.control.end_effector_goal)."""

    gripper_tolerance_m: float
    rotation_tolerance_rad: float
    settling: Settling


class EndEffectorServer:
    """Serves both actions; the controller calls `step` every period and publishes `setpoint`.

    Args:
        node: the controller node (its name, namespace and context).
        params: the end effector's laws (the controller's model config).
        ready: raises BhaError if the controller cannot take a goal now (disabled); server thread.
        settings: the settings of the next goal; server thread.
    """

    def __init__(self, node: Node, params: EndEffectorParams, ready: Callable[[], None],
                 settings: Callable[[], EndEffectorSettings]) -> None:
        self.params, self.ready, self.settings = params, ready, settings
        self._log = node.get_logger()
        self._lock = threading.Lock()
        self._hold: dict[str, float] = {}  # channel -> held pressure, Pa
        self._jobs: dict[str, _Job] = {}  # channel -> its running goal
        self._measured = {"gripper_sensor": math.nan, GRIPPER: math.nan, ROTATION: math.nan}
        self._readings = dict.fromkeys(self._measured, 0)  # readings of each so far
        self._pressure = {GRIPPER: math.nan, ROTATION: math.nan}
        self._executing = 0
        self._node = rclpy.create_node(f"{node.get_name()}_end_effector", namespace=node.get_namespace(),
                                       context=node.context, start_parameter_services=False,
                                       use_global_arguments=False)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self._node)
        accept = lambda _: GoalResponse.ACCEPT  # noqa: E731 - every goal ends with a result
        self._servers = [
            ActionServer(self._node, GripperCommand, "gripper_cmd", self._execute_gripper, goal_callback=accept,
                         cancel_callback=lambda _: CancelResponse.ACCEPT),
            ActionServer(self._node, Rotate, "rotate", self._execute_rotate, goal_callback=accept,
                         cancel_callback=lambda _: CancelResponse.ACCEPT),
        ]
        newest = QoSProfile(depth=1)
        self._node.create_subscription(BoardSensors, "board_sensors", self._on_board, newest)
        self._node.create_subscription(ArmState, "arm_state", self._on_arm_state, newest)
        self._node.create_subscription(BellowsPressures, "pressure", self._on_pressure, newest)
        self._node.create_timer(1.0 / FEEDBACK_HZ, self._publish_feedback)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="end_effector", daemon=True)
        self._thread.start()

    # --- measurements (server thread) ---------------------------------------------------------
    def _on_board(self, msg: BoardSensors) -> None:
        self._measured["gripper_sensor"] = float(msg.gripper_opening)
        self._readings["gripper_sensor"] += 1

    def _on_arm_state(self, msg: ArmState) -> None:
        for name, position in zip(msg.joint_names, msg.joint_positions):
            if name in (GRIPPER, ROTATION):
                self._measured[name] = float(position)
                self._readings[name] += 1

    def _on_pressure(self, msg: BellowsPressures) -> None:
        for name, value in zip(msg.names, msg.pressures):
            if name in self._pressure:
                self._pressure[name] = float(value)

    def _position(self, channel: str) -> tuple[float, int]:
        """The channel's newest measured position and its reading index."""
        source = "gripper_sensor" if channel == GRIPPER and self._readings["gripper_sensor"] else channel
        return self._measured[source], self._readings[source]

    # --- goals (server thread) ----------------------------------------------------------------
    def _spin(self) -> None:
        while not self._stop.is_set() and self._node.context.ok():
            self._executor.spin_once(timeout_sec=_SPIN_POLL_S)

    async def _execute_gripper(self, handle) -> GripperCommand.Result:
        command = handle.request.command
        settings = self.settings()

        def check():
            goal = gripper_goal(self.params, command.position, command.max_effort, settings.gripper_tolerance_m)
            if command.max_effort > 0:
                self._log.info(f"gripper_cmd: max_effort {command.max_effort:g} N not enforced (no force "
                               "measurement: the gripper's pressure follows the position)")
            return goal

        outcome = await self._run(handle, GRIPPER, check, settings)
        return GripperCommand.Result(position=outcome.position, effort=math.nan, stalled=outcome.stalled,
                                     reached_goal=outcome.reached_goal)

    async def _execute_rotate(self, handle) -> Rotate.Result:
        request = handle.request
        settings = self.settings()
        tolerance = request.tolerance if request.tolerance != 0 else settings.rotation_tolerance_rad
        outcome = await self._run(handle, ROTATION, lambda: rotation_goal(self.params, request.angle, tolerance),
                                  settings)
        return Rotate.Result(angle=outcome.position, reached_goal=outcome.reached_goal, elapsed=outcome.elapsed_s,
                             message=outcome.message)

    async def _run(self, handle, channel: str, check: Callable[[], Any], settings: EndEffectorSettings) -> JointOutcome:
        self._executing += 1
        try:
            done: Future = Future(executor=self._executor)
            try:
                self.ready()
                goal = check()
            except BhaError as exc:
                self._log.warning(f"{channel} goal aborted: {exc}")
                done.set_result(JointOutcome(ABORTED, self._position(channel)[0], False, False, 0.0, str(exc)))
            else:
                with self._lock:
                    self._end_locked(channel, ABORTED, "preempted by a newer goal")
                    self._hold[channel] = goal.pressure_pa
                    self._jobs[channel] = _Job(handle, done, JointProgress(goal, settings.settling))
                self._log.info(f"{channel}: to {goal.target:g} {goal.unit} ({goal.pressure_pa:.0f} Pa)")
            outcome = await done
            if outcome is None:  # every goal ends with an outcome (set by step, preempt or a refusal)
                raise RuntimeError(f"{channel} goal ended without an outcome")
            {SUCCEEDED: handle.succeed, ABORTED: handle.abort, CANCELED: handle.canceled}[outcome.status]()
            return outcome
        finally:
            self._executing -= 1

    def _publish_feedback(self) -> None:
        with self._lock:
            jobs = list(self._jobs.items())
        for channel, job in jobs:
            p = job.progress
            if channel == GRIPPER:
                job.handle.publish_feedback(GripperCommand.Feedback(position=p.position, effort=math.nan,
                                                                    stalled=False, reached_goal=False))
            else:
                job.handle.publish_feedback(Rotate.Feedback(angle=p.position, error=p.error, elapsed=p.elapsed_s))

    # --- control thread -----------------------------------------------------------------------
    def setpoint(self) -> dict[str, float]:
        """The held end-effector channels and their pressures, Pa (empty: nothing held)."""
        with self._lock:
            return dict(self._hold)

    def step(self, dt_s: float) -> None:
        """One control period: advance the running goals with the newest measurements."""
        with self._lock:
            for channel, job in list(self._jobs.items()):
                if job.handle.is_cancel_requested:
                    held = self._pressure[channel]
                    if math.isfinite(held):  # hold where it is (its measured pressure)
                        self._hold[channel] = min(max(held, 0.0), self.params.max_pressure_pa)
                    self._end_locked(channel, CANCELED, "cancelled: holding where it is")
                    continue
                position, reading = self._position(channel)
                outcome = job.progress.step(dt_s, position, self._pressure[channel], reading)
                if outcome is not None:
                    del self._jobs[channel]
                    job.done.set_result(outcome)

    def refused(self, reason: str, message: str) -> None:
        """A gateway verdict on the controller's set-points: if it refuses a held channel's value
        (above its limit, not wired), that goal ends aborted with the gateway's words and the
        hold is released (sending it again would only be refused again)."""
        channel = refused_channel(reason, message)
        if channel is None:
            return
        with self._lock:
            if self._hold.pop(channel, None) is None:
                return
            why = f"the gateway refused the {channel} set-point: {message}"
            self._end_locked(channel, ABORTED, why)
        self._log.warning(why)

    def preempt(self, why: str) -> None:
        """End every goal (aborted, `why`) and release the holds: the controller stopped sending."""
        with self._lock:
            for channel in list(self._jobs):
                self._end_locked(channel, ABORTED, why)
            self._hold.clear()

    def _end_locked(self, channel: str, status: str, why: str) -> None:
        job = self._jobs.pop(channel, None)
        if job is not None:
            p = job.progress
            job.done.set_result(p.end(status, False, False, why))

    def close(self) -> None:
        """End every goal (aborted), stop the thread and the server's node."""
        self.preempt("the controller is stopping")
        self._stop.set()
        self._thread.join(2 * _SPIN_POLL_S)
        deadline = _CLOSE_FLUSH_S
        while not self._thread.is_alive() and self._executing and deadline > 0:
            self._executor.spin_once(timeout_sec=0.02)  # send the results just set
            deadline -= 0.02
        for server in self._servers:
            server.destroy()
        self._executor.shutdown()
        self._node.destroy_node()
