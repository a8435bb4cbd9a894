"""One owner of the arm, over DDS with the nodes as processes: a manual sender is refused while
the controller drives and takes over only explicitly (never interleaved), `bha send` exits
with the gateway's verdict, the controller pauses when pre-empted and resumes when enabled;
a second gateway or simulator in the namespace refuses; shutdown ends the gateway; a failed
configure tells its reason to `bha lifecycle`."""
from __future__ import annotations

import re
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped, PoseStamped

from bha_msgs.msg import BellowsPressures, SetpointStatus
from bha_ros.names import BELLOWS_NAMES
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros

CONTROLLER_PA = 20_000.0
MANUAL_BAR = 0.5


def bha(domain_id: int, *args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bha_ros", *args], env=node_env(domain_id),
                          capture_output=True, text=True, timeout=timeout_s)


class FakeController:
    """Publishes "controller" set-points at 50 Hz from a thread, as the controller does."""

    def __init__(self, probe: Probe) -> None:
        self.pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
        self.probe = probe
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = BellowsPressures(pressures=[CONTROLLER_PA] * 6, source="controller")
            msg.header.stamp = self.probe.node.get_clock().now().to_msg()
            self.pub.publish(msg)
            time.sleep(0.02)

    def __enter__(self) -> FakeController:
        wait_until(lambda: self.pub.get_subscription_count() > 0, 20, "the gateway subscribed")
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self.thread.join(2)


@pytest.fixture
def gateway(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("pressure_command", "-p", "slew_rate:=1000000.0", "-p", "watchdog_timeout:=1.0")
    probe = Probe(ros_domain_id)
    probe.subscribe(BellowsPressures, "/bha/sim/pressure_command", depth=1000)
    probe.subscribe(SetpointStatus, "/bha/setpoint_status", depth=1000)
    try:
        wait_until(lambda: probe.messages("/bha/sim/pressure_command"), 30, "the gateway's first command")
        yield probe, nodes
    finally:
        probe.close()
        if nodes.node("pressure_command").process.poll() is None:
            assert nodes.stop_node("pressure_command") == 0, nodes.log("pressure_command")


def _commands(probe) -> list[float]:
    return [m.pressures[0] for m in probe.messages("/bha/sim/pressure_command")]


def test_manual_sender_refused_while_the_controller_drives_then_takes_over_never_interleaved(gateway,
                                                                                            ros_domain_id):
    probe, nodes = gateway
    with FakeController(probe):
        wait_until(lambda: CONTROLLER_PA in _commands(probe), 15, "the controller's command forwarded")
        out = bha(ros_domain_id, "send", "--bar", *[str(MANUAL_BAR)] * 6)
        assert out.returncode == 1, out.stderr
        assert "refused by the gateway (not_owner): arm owned by controller" in out.stderr, out.stderr
        assert "accepted" not in out.stderr.replace("not_owner", "")
        assert MANUAL_BAR * 1e5 not in _commands(probe)
        probe.clear("/bha/sim/pressure_command")
        out = bha(ros_domain_id, "send", "--take-over", "--hold", "1.5", "--bar", *[str(MANUAL_BAR)] * 6)
        assert out.returncode == 0, out.stderr
        assert "accepted: " + ", ".join(f"{n} 0.5 bar" for n in BELLOWS_NAMES) + ", rotation kept, gripper kept" \
            in out.stderr, out.stderr
        done = time.monotonic()
        with probe.lock:
            timed = [(t, m.pressures[0]) for t, m in probe.received["/bha/sim/pressure_command"]]
        first_manual = next(t for t, v in timed if v == MANUAL_BAR * 1e5)
        # From the take-over until bha send ends, the controller's set-points never reach the arm
        # (it publishes the whole time, 50 Hz); the gateway resends the held command at 2 Hz.
        held = [v for t, v in timed if first_manual <= t < done - 0.1]
        assert len(held) >= 2 and set(held) == {MANUAL_BAR * 1e5}, held
        refused = [s for s in probe.messages("/bha/setpoint_status") if s.source == "controller" and not s.accepted]
        assert refused and refused[-1].reason == "not_owner" and refused[-1].owner == "bha_send"
    assert "bha_send took the arm over from controller" in nodes.log("pressure_command")


def test_bha_send_reports_a_refusal_of_an_inactive_gateway_and_shutdown_ends_the_process(gateway, ros_domain_id):
    probe, nodes = gateway
    assert bha(ros_domain_id, "lifecycle", "deactivate").returncode == 0
    out = bha(ros_domain_id, "send", "--bar", "0.5", "0", "0", "0", "0", "0")
    assert out.returncode == 1 and "refused by the gateway (inactive)" in out.stderr, out.stderr
    assert "accepted" not in out.stderr
    out = bha(ros_domain_id, "lifecycle", "shutdown")
    assert out.returncode == 0, out.stderr
    assert "inactive -> finalized" in out.stderr, out.stderr
    process = nodes.node("pressure_command").process
    assert process.wait(timeout=10) == 0, nodes.log("pressure_command")
    wait_until(lambda: ("pressure_command", "/bha") not in probe.node.get_node_names_and_namespaces(), 15,
               "the finalized gateway gone from the graph")
    out = bha(ros_domain_id, "vent", "--wait", "1")
    assert out.returncode == 2 and "no service /bha/pressure_command/vent" in out.stderr, out.stderr


def test_failed_configure_tells_bha_lifecycle_its_reason(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("pressure_command", "-p", "backend:=can", "-p", "interface:=socketcan", "-p", "channel:=bhanone0")
    try:
        out = bha(ros_domain_id, "lifecycle", "configure", "--wait", "30")
        assert out.returncode == 2, out.stderr
        line = out.stderr.strip()
        assert line.startswith("bha: error: configure failed: cannot open CAN bus socketcan:bhanone0"), line
        assert line.endswith("(pressure_command stays unconfigured)") and "\n" not in line, line
    finally:
        assert nodes.stop_node("pressure_command") == 0, nodes.log("pressure_command")


def test_a_second_gateway_and_a_second_simulator_refuse_naming_the_first(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    probe = Probe(ros_domain_id)
    try:
        first_sim = nodes.run("simulator", "-p", "model:=paper", name="sim1")
        first_gw = nodes.run("pressure_command", name="gw1")
        probe.subscribe(BellowsPressures, "/bha/sim/pressure_command")
        wait_until(lambda: probe.messages("/bha/sim/pressure_command"), 60, "the first gateway forwarding")
        second_gw = nodes.run("pressure_command", name="gw2")
        second_sim = nodes.run("simulator", "-p", "model:=paper", name="sim2")
        # Refused at its start (2), or, had discovery missed the claim then, stepping down on
        # hearing the older claim (1, vented): the same line either way.
        assert second_gw.wait(timeout=60) in (1, 2)
        assert second_sim.wait(timeout=60) in (1, 2)
        gw_line = nodes.log("gw2").strip().splitlines()[-1]
        assert gw_line.startswith(f"[pressure_command] error: arm /bha already driven by "
                                  f"/bha/pressure_command (pid {first_gw.pid} on "), gw_line
        sim_line = nodes.log("sim2").strip().splitlines()[-1]
        assert sim_line.startswith(f"[simulator] error: arm /bha already simulated by /bha/simulator "
                                   f"(pid {first_sim.pid} on "), sim_line
        assert first_gw.poll() is None and first_sim.poll() is None
        # The first keeps driving (it may have logged the newcomer it heard before it left).
    finally:
        probe.close()
        for name in ("gw1", "sim1"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def test_a_second_bringup_in_the_namespace_exits_with_the_reason(ros_domain_id, tmp_path):
    env = node_env(ros_domain_id)
    first = subprocess.Popen([sys.executable, "-m", "bha_ros", "bringup", "--model", "paper", "--log-dir",
                              str(tmp_path / "first")], env=env, stderr=subprocess.PIPE, text=True)
    probe = Probe(ros_domain_id)
    try:
        probe.subscribe(BellowsPressures, "/bha/sim/pressure_command")
        wait_until(lambda: probe.messages("/bha/sim/pressure_command"), 90, "the first suite driving the arm")
        second = subprocess.run([sys.executable, "-m", "bha_ros", "bringup", "--model", "paper", "--log-dir",
                                 str(tmp_path / "second")], env=env, capture_output=True, text=True, timeout=120)
        assert second.returncode == 1, second.stderr
        # Whichever of its nodes finds the first suite's first: the gateway or the simulator.
        assert re.search(r"bha bringup: (pressure_command|simulator) exited with status [12] \((activate failed: )?"
                         r"arm /bha already (driven|simulated) by /bha/(pressure_command|simulator) \(pid \d+ ",
                         second.stderr), second.stderr
        assert first.poll() is None
    finally:
        probe.close()
        first.terminate()
        first.communicate(timeout=30)


def test_controller_pauses_when_taken_over_and_resumes_only_when_enabled(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("pressure_command", "-p", "slew_rate:=1000000.0", "-p", "watchdog_timeout:=1.0")
    nodes.run("controller", "-p", "feedback:=truth")
    probe = Probe(ros_domain_id)
    probe.subscribe(SetpointStatus, "/bha/setpoint_status", depth=2000)
    probe.subscribe(BellowsPressures, "/bha/pressure_setpoint", depth=2000)
    tip = probe.node.create_publisher(PoseStamped, "/bha/tip_pose", 10)
    target = probe.node.create_publisher(PointStamped, "/bha/tip_target", 10)
    stop = threading.Event()

    def feedback() -> None:  # a tip that stays where it is: the controller keeps publishing
        while not stop.is_set():
            msg = PoseStamped()
            msg.header.frame_id = "bha_base"
            msg.header.stamp = probe.node.get_clock().now().to_msg()
            msg.pose.position.z = 0.6
            msg.pose.orientation.w = 1.0
            tip.publish(msg)
            time.sleep(0.02)

    thread = threading.Thread(target=feedback, daemon=True)
    thread.start()

    def controller_statuses():
        return [s for s in probe.messages("/bha/setpoint_status") if s.source == "controller"]

    def controller_setpoints():
        return [m for m in probe.messages("/bha/pressure_setpoint") if m.source == "controller"]

    try:
        goal = PointStamped()
        goal.header.frame_id = "bha_base"
        goal.point.x, goal.point.z = 0.05, 0.55
        wait_until(lambda: target.get_subscription_count() > 0, 60, "the controller subscribed")
        target.publish(goal)
        wait_until(lambda: any(s.accepted for s in controller_statuses()), 60, "the controller driving the arm")
        out = bha(ros_domain_id, "send", "--take-over", "--hold", "1", "--bar", *["0.3"] * 6)
        assert out.returncode == 0, out.stderr
        wait_until(lambda: "paused: bha_send took the arm over" in nodes.log("controller"), 15, "the pause logged")
        time.sleep(0.5)  # the controller's last set-points in flight
        count = len(controller_setpoints())
        time.sleep(2.0)  # bha send has ended and its ownership lapsed: the controller stays paused
        assert len(controller_setpoints()) == count
        out = bha(ros_domain_id, "enable", "on", "--node", "controller")
        assert out.returncode == 0, out.stderr
        wait_until(lambda: len(controller_setpoints()) > count, 15, "the controller publishing again")
        resumed = controller_setpoints()[count:]
        assert resumed[0].take_over
        wait_until(lambda: controller_statuses()[-1].accepted, 15, "the controller owning the arm again")
        assert np.isfinite(resumed[-1].pressures).all()
    finally:
        stop.set()
        thread.join(2)
        probe.close()
        for name in ("controller", "pressure_command"):
            assert nodes.stop_node(name) == 0, nodes.log(name)
