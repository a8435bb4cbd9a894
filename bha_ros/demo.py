"""`bha demo`, the main job: the whole system, as separate processes, in two scenarios.

(a) the seed paper's scenario: Table 1 pressures and tip loads on the `paper` model, 1 s
    from rest, recorded and plotted (the seed's Fig. 4 and Fig. 5);
(b) the `full` model steered by the controller through a short sequence of tip targets,
    with a lateral load step on the tip, recorded and plotted with the tracking error.
(pick) the `full` model picks an object up and puts it down: above it, open, descend, close
    (its 100 g become the tip's payload), lift, rotate, carry, place, release; the tip's
    error per phase (summary.json) and a plot (pick_place.png). Run with `--only pick`.
Each scenario starts simulator, pressure_command, (controller,) recorder as the installed
executables, drives them from a small rclpy node here, stops them, then runs `bha plot`
on the bag. Outputs under --out (default out/demo/). Exit status 1 if any step failed.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bha_ros import progress
from bha_ros.channels import bellows_values
from bha_ros.control.laws import CONTROL_LAWS
from bha_ros.errors import BhaError
from bha_ros.processes import Suite, suite_nodes
from bha_ros.share import share_file
from bha_ros.suite import SuiteOptions

if TYPE_CHECKING:  # rclpy is imported only when a scenario runs
    from rclpy.client import Client

NAMESPACE = "demo"


def _say(text: str) -> None:
    print(f"[demo] {text}", file=sys.stderr, flush=True)


class _Driver:
    """The user's side: a node that publishes commands and watches the arm."""

    def __init__(self, suite: Suite) -> None:
        import rclpy
        from geometry_msgs.msg import PointStamped, WrenchStamped
        from std_srvs.srv import SetBool

        from bha_msgs.msg import ArmState, BellowsPressures
        from bha_ros.nodes.target_frames import TIP_TARGET_QOS

        self.rclpy = rclpy
        self.suite = suite
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("demo_driver", namespace=NAMESPACE, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.state: Any = None  # the latest ArmState
        self.samples: list[tuple[float, ...]] | None = None  # (t, tip xyz, gripper, rotation) once started
        self.pressure: np.ndarray | None = None
        self.node.create_subscription(ArmState, "arm_state", self._on_state, 10)
        self.node.create_subscription(BellowsPressures, "pressure", self._on_pressure, 10)
        self.forwarded: np.ndarray | None = None  # the bellows of the gateway's last command, Pa
        self.node.create_subscription(BellowsPressures, "sim/pressure_command", self._on_command, 10)
        self.setpoint = self.node.create_publisher(BellowsPressures, "pressure_setpoint", 10)
        self.target = self.node.create_publisher(PointStamped, "tip_target", TIP_TARGET_QOS)
        self.wrench = self.node.create_publisher(WrenchStamped, "tip_wrench", 10)
        self.types = {"BellowsPressures": BellowsPressures, "PointStamped": PointStamped,
                      "WrenchStamped": WrenchStamped, "SetBool": SetBool}
        self.held: list[float] | None = None
        self.node.create_timer(0.2, self._repeat)

    def _on_state(self, msg) -> None:
        self.state = msg
        if self.samples is not None:
            p = msg.tip_pose.position
            joints = dict(zip(msg.joint_names, msg.joint_positions))
            self.samples.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, p.x, p.y, p.z,
                                 joints.get("gripper", np.nan), joints.get("rotation", np.nan)))

    def _on_pressure(self, msg) -> None:
        self.pressure = bellows_values(msg.names, msg.pressures)

    def _on_command(self, msg) -> None:
        self.forwarded = bellows_values(msg.names, msg.pressures)

    def spin_until(self, condition, timeout_s: float, what: str, shown: bool = False) -> None:
        """Spin until `condition()`; `shown`: a bar of the seconds waited out of `timeout_s`
        on a terminal (waits that take seconds: the nodes' start-up)."""
        start = time.monotonic()
        with progress.bar(timeout_s, f"[demo] waiting for {what}", "s", quiet=not shown) as waited:
            while not condition():
                now = time.monotonic()
                if now - start > timeout_s:
                    raise BhaError(f"demo: timed out after {timeout_s:g} s waiting for {what}")
                progress.advance_to(waited, now - start)
                self.executor.spin_once(timeout_sec=0.01)

    def check_alive(self) -> None:
        dead = self.suite.failed()
        if dead:
            raise BhaError(f"demo: {dead[0][0]} exited with status {dead[0][1]} (see its log)")

    def hold(self, seconds: float) -> None:
        """Spin for `seconds` of simulated time (the simulator's stamps)."""
        start = self.sim_time()
        deadline = time.monotonic() + 30 * seconds + 30
        with progress.bar(seconds, "[demo] holding (simulated time)", "s") as held:
            while self.sim_time() < start + seconds:
                if time.monotonic() > deadline:
                    raise BhaError(f"demo: timed out after {30 * seconds + 30:g} s waiting for "
                                   f"{seconds:g} s of simulated time")
                progress.advance_to(held, self.sim_time() - start)
                self.executor.spin_once(timeout_sec=0.01)
        self.check_alive()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def recorder_ready(self, topics: list[str]) -> bool:
        return all(any(i.node_name == "recorder" for i in self.node.get_subscriptions_info_by_topic(
            f"/{NAMESPACE}/{t}")) for t in topics)

    def sim_time(self) -> float:
        if self.state is None:
            return -1.0
        return self.state.header.stamp.sec + self.state.header.stamp.nanosec * 1e-9

    def send_pressures(self, pressures_pa) -> None:
        """Publish the set-point now and keep repeating it (the gateway's watchdog vents
        the arm when set-points stop for a second, as it should)."""
        self.held = [float(v) for v in pressures_pa]
        self._repeat()

    def _repeat(self) -> None:
        if self.held is not None:
            self.setpoint.publish(self.types["BellowsPressures"](pressures=self.held))

    def send_target(self, xyz) -> None:
        msg = self.types["PointStamped"]()
        msg.header.frame_id = "bha_base"
        msg.header.stamp = self.state.header.stamp  # simulated time: the bag's time axis
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in xyz)
        self.target.publish(msg)

    def send_wrench(self, force_n) -> None:
        msg = self.types["WrenchStamped"]()
        msg.header.frame_id = "bha_base"
        msg.header.stamp = self.state.header.stamp
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v) for v in force_n)
        self.wrench.publish(msg)

    def move_tip(self, target_m: np.ndarray, tolerance_m: float, timeout_s: float = 120.0) -> dict:
        """Move the tip with the controller's MoveTip action (its inverse statics off the control
        thread: a streamed target's solve there can outlast the gateway's watchdog) and wait
        until it has settled or been aborted."""
        from action_msgs.msg import GoalStatus
        from rclpy.action import ActionClient

        from bha_msgs.action import MoveTip

        action: ActionClient[Any, Any, Any] = ActionClient(self.node, MoveTip, "move_tip")
        goal = MoveTip.Goal(tolerance=float(tolerance_m))
        goal.target.header.frame_id = "bha_base"
        goal.target.point.x, goal.target.point.y, goal.target.point.z = (float(v) for v in target_m)
        r = self._run_goal(action, goal, "move_tip", timeout_s)
        return {"succeeded": r.status == GoalStatus.STATUS_SUCCEEDED, "error_mm": round(r.result.error * 1e3, 2),
                "message": r.result.message}

    def _run_goal(self, action, goal, what: str, timeout_s: float) -> Any:
        self.spin_until(action.server_is_ready, 30.0, f"the controller's {what} action")
        sent = action.send_goal_async(goal)
        self.spin_until(sent.done, 30.0, f"the {what} goal's acceptance")
        handle = sent.result()
        if handle is None or not handle.accepted:
            raise BhaError(f"demo: the controller did not accept the {what} goal")
        result = handle.get_result_async()
        self.spin_until(result.done, timeout_s, f"the {what} goal's result")
        r = result.result()
        action.destroy()
        if r is None:
            raise BhaError(f"demo: the {what} goal gave no result")
        return r

    def end_effector_goal(self, channel: str, value: float, timeout_s: float = 120.0) -> dict:
        """Send the controller a gripper (opening m) or rotation (rad) goal and wait for its result."""
        from action_msgs.msg import GoalStatus
        from control_msgs.action import GripperCommand
        from rclpy.action import ActionClient

        from bha_msgs.action import Rotate

        goal: Any
        if channel == "gripper":
            action: ActionClient[Any, Any, Any] = ActionClient(self.node, GripperCommand, "gripper_cmd")
            goal = GripperCommand.Goal()
            goal.command.position = float(value)
        else:
            action, goal = ActionClient(self.node, Rotate, "rotate"), Rotate.Goal(angle=float(value))
        r = self._run_goal(action, goal, channel, timeout_s)
        out = {"goal": round(float(value), 4), "succeeded": r.status == GoalStatus.STATUS_SUCCEEDED}
        if channel == "gripper":
            out.update(position_m=round(r.result.position, 4), stalled=r.result.stalled,
                       reached_goal=r.result.reached_goal)
        else:
            out.update(angle_rad=round(r.result.angle, 4), reached_goal=r.result.reached_goal,
                       message=r.result.message)
        return out

    def pause(self, paused: bool) -> None:
        client: Client[Any, Any] = self.node.create_client(self.types["SetBool"], "simulator/pause")
        if not client.wait_for_service(timeout_sec=10.0):
            raise BhaError("demo: simulator pause service not available")
        future = client.call_async(self.types["SetBool"].Request(data=paused))
        self.spin_until(future.done, 10.0, "pause service reply")

    def close(self) -> None:
        self.node.destroy_node()
        self.executor.shutdown()
        self.rclpy.shutdown(context=self.context)


@contextmanager
def _running(out: Path, options: SuiteOptions, ready_topics: list[str], inputs: str):
    """The suite up, a driver connected to it (its `inputs` publisher matched by the node
    and the recorder, the recorder on `ready_topics`); on exit the recorder's last chunk
    is given time to close, a node that died fails the scenario, and the recorder is stopped
    before the other nodes: the bag ends with the scenario, not in the shutdown's vent."""
    nodes = suite_nodes(options)
    with Suite(nodes, log_dir=out / "logs") as suite:
        driver = _Driver(suite)
        try:
            _say(f"waiting for {', '.join(n.name for n in nodes)}")
            publisher = getattr(driver, inputs)
            driver.spin_until(lambda: publisher.get_subscription_count() >= 2 and driver.state is not None
                              and driver.recorder_ready(ready_topics), 90, "the nodes to come up",
                              shown=True)
            yield driver
            # What is still in flight reaches the recorder; its stop drains what has arrived.
            driver.spin_for(0.2)
            driver.check_alive()
            if suite.stop_node("recorder") != 0:
                raise BhaError(f"demo: the recorder did not stop cleanly; its log: {out / 'logs' / 'recorder.log'}")
        finally:
            driver.close()


def _plot(bag: Path, out: Path) -> dict:
    from bha_ros.cli import main as bha

    code = bha(["plot", str(bag), "--out", str(out)])
    if code != 0:
        raise BhaError(f"demo: bha plot {bag} failed with status {code}")
    return json.loads((out / "summary.json").read_text())


def paper_options(bag: Path) -> SuiteOptions:
    """Scenario (a)'s suite: the paper model without controller, recorded. Paused, the
    simulator publishes /clock but stands still: the other nodes keep the wall clock."""
    return SuiteOptions(model="paper", namespace=NAMESPACE, controller=False, record=str(bag), overrides={
        "simulator": {"start_paused": True, "publish_clock": True, "valve_time_constant": 0.0,
                      "valve_rate_limit": 0.0, "markers_rate": 10.0}})


def full_options(backend: str, bag: Path, bus_url: str, real_time_factor: float,
                 control_law: str = "integral") -> SuiteOptions:
    """Scenario (b)'s suite: `bha bringup`'s (backend can: on the virtual arm at `bus_url`),
    recorded, on simulated time, the controller on `control_law`."""
    from bha_ros.supervision.heartbeat import free_udp_port

    return SuiteOptions(backend=backend, namespace=NAMESPACE, record=str(bag), virtual_arm_bus=bus_url,
                        watchdog_port=free_udp_port() if backend == "can" else 0, sim_time=True,
                        overrides={"simulator": {"real_time_factor": real_time_factor},
                                   "controller": {"control_law": control_law}})


def scenario_paper(out: Path) -> dict:
    """The seed's Table 1 run: 1 s from rest under its pressures and plate loads."""
    from bha_ros.model.build import build_model
    from bha_ros.model.paper import PaperModel

    model = build_model(share_file("config/paper.yaml"))
    if not isinstance(model, PaperModel):
        raise BhaError("demo: the installed config/paper.yaml does not build the paper model")
    pressures = model.params.pressures_pa
    bag = out / "bag"
    topics = ["arm_state", "tip_pose", "pressure", "pressure_setpoint"]
    with _running(out, paper_options(bag), topics, "setpoint") as driver:
        _say(f"(a) Table 1 pressures {np.round(pressures).astype(int).tolist()} Pa -> pressure_setpoint")
        driver.send_pressures(pressures)
        # Paused, the valves hold still; the command must have reached the simulator.
        driver.spin_until(lambda: driver.forwarded is not None and np.allclose(driver.forwarded, pressures),
                          10, "pressure_command to forward the set-point")
        _say("(a) running 1.0 s of simulated time from rest")
        driver.pause(False)
        driver.spin_until(lambda: driver.sim_time() >= 1.0, 60, "1 s of simulated time")
        driver.pause(True)
    _say(f"(a) bag written: {bag}; plotting")
    return _plot(bag, out)


# Tip targets of scenario (b): the full model's own tips at these pressures (bar, order
# s1_b1..s2_b3), so each is reachable; then a 1 N push along +x at the last one.
_TARGET_PRESSURES_BAR = ([0.2, 0.6, 0.6, 0.3, 0.5, 0.5], [0.7, 0.2, 0.5, 0.6, 0.3, 0.4],
                         [0.4, 0.5, 0.1, 0.2, 0.6, 0.3], [0.4, 0.4, 0.4, 0.4, 0.4, 0.4])
_HOLD_S = 3.0
_PUSH_N = (1.0, 0.0, 0.0)


def scenario_full(out: Path, backend: str = "sim", real_time_factor: float = 1.0,
                  control_law: str = "integral") -> dict:
    """The controller steers the full model through reachable targets, then holds one
    against a lateral load step (simulated time from /clock). It closes the loop on the
    estimator's tip estimate (string pots and measured pressures), as on the real arm.
    Backend `can`: the simulated arm is the valve terminal on a loopback CAN bus and the
    gateway drives it over CAN (bha_ros.can.virtual_arm)."""
    from bha_ros.can.virtual_arm import free_loopback_port, loopback_bus_url, running_bus_server
    from bha_ros.model.build import build_model

    model = build_model(share_file("config/arm.yaml"))
    targets = [model.static(np.array(p) * 1e5).tip_position_m.copy() for p in _TARGET_PRESSURES_BAR]
    bag = out / "bag"
    bus_url = loopback_bus_url(free_loopback_port()) if backend == "can" else ""
    options = full_options(backend, bag, bus_url, real_time_factor, control_law)
    if bus_url:
        with running_bus_server(bus_url, out / "logs"):
            errors = _drive_full(out, options, targets)
    else:
        errors = _drive_full(out, options, targets)
    _say(f"(b) bag written: {bag}; plotting")
    summary = _plot(bag, out)
    summary["backend"] = backend
    summary["control_law"] = control_law
    summary["settled_errors_mm"] = errors
    summary["settled_errors_note"] = (
        "live: the newest arm_state the demo had received when each hold ended; the figures of "
        "'targets' and 'tip_loads' are the bag's, at its last arm_state before the next phase began "
        "(stamped by the demo a moment later): they differ by how far the tip moved in between")
    return summary


def _drive_full(out: Path, options: SuiteOptions, targets: list[np.ndarray]) -> dict[str, list[float]]:
    """Scenario (b)'s sequence; the true tip errors after each hold, mm."""
    errors: dict[str, list[float]] = {"targets": [], "push": [], "released": []}
    with _running(out, options, ["arm_state", "tip_pose", "tip_target", "tip_wrench"], "target") as driver:

        def error_after(target: np.ndarray, seconds: float) -> float:
            driver.hold(seconds)
            tip = driver.state.tip_pose.position
            return float(np.linalg.norm(np.array([tip.x, tip.y, tip.z]) - target))

        for i, target in enumerate(targets, 1):
            driver.send_target(target)
            errors["targets"].append(round(error_after(target, _HOLD_S) * 1e3, 2))
            _say(f"(b) target {i}/{len(targets)} {np.round(target * 1e3).astype(int).tolist()} mm: "
                 f"error after {_HOLD_S:g} s = {errors['targets'][-1]:.2f} mm (live)")
        driver.send_wrench(_PUSH_N)
        errors["push"].append(round(error_after(target, _HOLD_S) * 1e3, 2))
        _say(f"(b) 1 N push on the tip: error after {_HOLD_S:g} s = {errors['push'][-1]:.2f} mm (live)")
        driver.send_wrench((0.0, 0.0, 0.0))
        errors["released"].append(round(error_after(target, _HOLD_S) * 1e3, 2))
        _say(f"(b) push released: error after {_HOLD_S:g} s = {errors['released'][-1]:.2f} mm (live)")
    return errors


# Scenario (pick): the pick and place points are the full model's tips at these pressures (bar,
# s1_b1..s2_b3), approached and left 3 cm above (base z); the object turns by 45 deg on the way.
_PICK_BAR = (0.5, 0.3, 0.3, 0.5, 0.3, 0.3)
_PLACE_BAR = (0.3, 0.3, 0.5, 0.3, 0.3, 0.5)
_LIFT_M = 0.03
_TURN_RAD = 0.7854
# The object: 100 g, 3 cm across the fingers, caught within 2 cm of the tool centre (the plate's
# orientation at the pick point is the solver's: the tool centre, 11 cm beyond, may be off a little).
_OBJECT = {"object.mass": 0.1, "object.width": 0.03, "object.capture_distance": 0.02}
_PICK_MOVE_TOLERANCE_M = 2e-3  # each move's MoveTip goal: settled within this
_PICK_HOLD_S = 2.0  # simulated s each phase is held after its goals ended, and judged against:
_PICK_TOLERANCE_M = 5e-3


def pick_options(bag: Path, object_m: np.ndarray) -> SuiteOptions:
    """Scenario (pick)'s suite: `bha bringup`'s with the object in the scene, recorded, on
    simulated time. The controller closes the loop on the true tip: the estimator's model
    correction does not know the payload, and the figure asked for is the controller's."""
    return SuiteOptions(namespace=NAMESPACE, record=str(bag), feedback="truth", sim_time=True, overrides={
        "simulator": {"object.enabled": True, "object.position": [float(v) for v in object_m], **_OBJECT}})


def scenario_pick(out: Path) -> dict:
    """Pick the object up, turn it, put it down; the tip's error per phase with the payload."""
    from bha_ros.analysis.pick_place import PhaseSpan, phase_figures, plot_pick_place
    from bha_ros.control.model_adapter import ArmTipModel
    from bha_ros.control.pick_place import plan_pick_place
    from bha_ros.control.tip_controller import ControllerGains, TipController
    from bha_ros.model.build import build_model
    from bha_ros.model.end_effector import load_end_effector

    config = share_file("config/arm.yaml")
    model = build_model(config)
    # The controller's law with its installed gains (config/controller.yaml = ControllerGains' defaults).
    law = TipController(ArmTipModel(model), len(model.bellows_names), ControllerGains())
    pick, place = (model.static(np.array(bar) * 1e5).tip_position_m.copy() for bar in (_PICK_BAR, _PLACE_BAR))
    plan = plan_pick_place(law, model, load_end_effector(config), pick, place, _LIFT_M, _TURN_RAD)
    _say(f"(pick) object at {np.round(plan.object_m * 1e3).astype(int).tolist()} mm")
    bag = out / "bag"
    spans: list[PhaseSpan] = []
    goals: dict[str, dict] = {}
    with _running(out, pick_options(bag, plan.object_m), ["arm_state", "tip_pose", "tip_target"], "target") as driver:
        driver.samples = []
        sent = None
        for phase in plan.phases:
            start = driver.sim_time()
            if sent is None or not np.array_equal(sent, phase.tip_m):
                goals[f"{phase.name} move"] = driver.move_tip(phase.tip_m, _PICK_MOVE_TOLERANCE_M)
                sent = phase.tip_m
            if phase.gripper_m is not None:
                goals[phase.name] = driver.end_effector_goal("gripper", phase.gripper_m)
            if phase.rotation_rad is not None:
                goals[phase.name] = driver.end_effector_goal("rotation", phase.rotation_rad)
            driver.hold(_PICK_HOLD_S)
            spans.append(PhaseSpan(phase.name, start, driver.sim_time(), phase.tip_m))
            error_mm = np.linalg.norm(np.array(driver.samples[-1][1:4]) - phase.tip_m) * 1e3
            _say(f"(pick) {phase.name}: error {error_mm:.2f} mm after the hold, "
                 + ", ".join(f"{k}: {v}" for k, v in goals.items() if k.split()[0] == phase.name))
        samples = np.array(driver.samples)
    t, tip, gripper, rotation = samples[:, 0], samples[:, 1:4], samples[:, 4], samples[:, 5]
    figures = phase_figures(t, tip, spans, _PICK_TOLERANCE_M, _PICK_HOLD_S)
    for row in figures:
        for key in (f"{row['phase']} move", row["phase"]):
            if key in goals:
                row["move" if key.endswith(" move") else "goal"] = goals[key]
    plot_pick_place(t, tip, gripper, rotation, spans, _PICK_TOLERANCE_M, out / "pick_place.png")
    summary = {"object_m": [round(float(v), 4) for v in plan.object_m], "object": _OBJECT,
               "tolerance_mm": _PICK_TOLERANCE_M * 1e3, "phases": figures,
               "all_within_tolerance": all(row["within_tolerance"] for row in figures),
               "note": f"true tip (arm_state), judged over the {_PICK_HOLD_S:g} s each phase is held after its "
                       "move (MoveTip, settled within 2 mm) and its gripper or rotation goal have ended"}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    _say(f"(pick) bag written: {bag}; pick_place.png and summary.json in {out}")
    return summary


def run(out: Path, scenarios: list[str], backend: str = "sim", real_time_factor: float = 1.0,
        control_law: str = "integral") -> int:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results = {}
    started = time.monotonic()
    runners = {"paper": scenario_paper, "full": lambda o: scenario_full(o, backend, real_time_factor, control_law),
               "pick": scenario_pick}
    for name in scenarios:
        t0 = time.monotonic()
        results[name] = runners[name](out / name)
        _say(f"({name}) done in {time.monotonic() - t0:.1f} s")
    (out / "summary.json").write_text(json.dumps(results, indent=2))
    print(f"\nbha demo: finished in {time.monotonic() - started:.0f} s; everything is under {out}/")
    for name, summary in results.items():
        print(f"  {name}: {out / name}/  (bag, *.png, summary.json, logs/)")
        for line in headline(summary):
            print(f"    {line}")
    return 0


def _mm(values: list[float]) -> str:
    return "[" + ", ".join(str(round(v)) for v in values) + "] mm"  # round(): no "-0"


def headline(summary: dict) -> list[str]:
    """The figures of a `bha plot` summary worth reading at the end of a run, one a line,
    to their meaningful digits."""
    if "phases" in summary:  # scenario pick's own summary
        return [f"{row['phase']}: error {row['error_end_mm']:.2f} mm at the end, "
                f"{'within' if row['within_tolerance'] else 'NOT within'} {summary['tolerance_mm']:g} mm"
                for row in summary["phases"]]
    lines = [f"{summary['duration_s']:.3f} s recorded"]
    if summary.get("dominant_period_s") is not None:
        lines[0] += f", dominant period of the tip {summary['dominant_period_s']:.3f} s (free vibration)"
    for i, row in enumerate(summary.get("targets", []), 1):
        settle = row["time_to_2mm_s"]
        lines.append(f"target {i} {_mm(row['target_mm'])} (a {row['step_mm']:.1f} mm step): "
                     + (f"within 2 mm after {settle:.3f} s" if settle is not None else "never within 2 mm")
                     + f", overshoot {row['overshoot_mm']:.2f} mm"
                     + (f", {row['path_deviation_mm']:.2f} mm off the straight line" if "path_deviation_mm" in row
                        else "")
                     + f", error {row['settled_error_mm']:.2f} mm at the end of its {row['hold_s']:.1f} s hold")
    for row in summary.get("tip_loads", []):
        force = row["force_n"]
        what = "load released" if not any(force) else f"push ({', '.join(f'{f:g}' for f in force)}) N"
        back = row["recovery_to_2mm_s"]
        lines.append(f"{what}: peak deviation {row['peak_deviation_mm']:.2f} mm, "
                     + (f"back within 2 mm after {back:.3f} s" if back is not None else "not back within 2 mm")
                     + f", {row['final_deviation_mm']:.2f} mm at the end")
    return lines


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="the main job: both scenarios, bags and plots under out/demo/",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory (replaced)")
    p.add_argument("--only", choices=("paper", "full", "pick"),
                   help="run one scenario only (pick: the pick and place, run only when asked for)")
    p.add_argument("--backend", choices=("sim", "can"), default="sim",
                   help="scenario (b) through the simulator topic (sim) or over a loopback CAN bus to the "
                        "virtual arm (can; scenario (a) is always sim)")
    p.add_argument("--real-time-factor", type=_positive_factor, default=1.0, metavar="F",
                   help="scenario (b)'s simulated seconds per wall second (default 1; below 1 gives the "
                        "nodes more wall time per simulated second on a slow or loaded machine)")
    p.add_argument("--control-law", choices=CONTROL_LAWS, default="integral",
                   help="scenario (b)'s controller: the integral law or the MPC (the controller's control_law)")
    p.set_defaults(handler=lambda a: run(a.out, [a.only] if a.only else ["paper", "full"], a.backend,
                                         a.real_time_factor, a.control_law))


def _positive_factor(text: str) -> float:
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.01 <= value <= 10.0:
        raise argparse.ArgumentTypeError(f"{value:g} not allowed: must be within 0.01..10")
    return value
