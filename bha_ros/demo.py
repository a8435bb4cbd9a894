"""`bha demo`, the main job: the whole system, as separate processes, in two scenarios.

(a) the seed paper's scenario: Table 1 pressures and tip loads on the `paper` model, 1 s
    from rest, recorded and plotted (the seed's Fig. 4 and Fig. 5);
(b) the `full` model steered by the controller through a short sequence of tip targets,
    with a lateral load step on the tip, recorded and plotted with the tracking error.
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
        self.pressure: np.ndarray | None = None
        self.node.create_subscription(ArmState, "arm_state", self._on_state, 10)
        self.node.create_subscription(BellowsPressures, "pressure", self._on_pressure, 10)
        self.forwarded: np.ndarray | None = None
        self.node.create_subscription(BellowsPressures, "sim/pressure_command",
                                      lambda m: setattr(self, "forwarded", np.array(m.pressures)), 10)
        self.setpoint = self.node.create_publisher(BellowsPressures, "pressure_setpoint", 10)
        self.target = self.node.create_publisher(PointStamped, "tip_target", TIP_TARGET_QOS)
        self.wrench = self.node.create_publisher(WrenchStamped, "tip_wrench", 10)
        self.types = {"BellowsPressures": BellowsPressures, "PointStamped": PointStamped,
                      "WrenchStamped": WrenchStamped, "SetBool": SetBool}
        self.held: list[float] | None = None
        self.node.create_timer(0.2, self._repeat)

    def _on_state(self, msg) -> None:
        self.state = msg

    def _on_pressure(self, msg) -> None:
        self.pressure = np.array(msg.pressures)

    def spin_until(self, condition, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise BhaError(f"demo: timed out after {timeout_s:g} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.01)

    def check_alive(self) -> None:
        dead = self.suite.failed()
        if dead:
            raise BhaError(f"demo: {dead[0][0]} exited with status {dead[0][1]} (see its log)")

    def hold(self, seconds: float) -> None:
        """Spin for `seconds` of simulated time (the simulator's stamps)."""
        start = self.sim_time()
        self.spin_until(lambda: self.sim_time() >= start + seconds, 30 * seconds + 30,
                        f"{seconds:g} s of simulated time")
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
                              and driver.recorder_ready(ready_topics), 90, "the nodes to come up")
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


def run(out: Path, scenarios: list[str], backend: str = "sim", real_time_factor: float = 1.0,
        control_law: str = "integral") -> int:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results = {}
    started = time.monotonic()
    runners = {"paper": scenario_paper, "full": lambda o: scenario_full(o, backend, real_time_factor, control_law)}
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
    p.add_argument("--only", choices=("paper", "full"), help="run one scenario only")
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
