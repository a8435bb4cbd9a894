"""`bha bringup --backend can`: when the gateway is SIGKILLed, its independent watchdog (the
dead man's switch bringup starts beside it) vents the terminal and stops its closed loop with
a CAN client of its own before any other node is stopped, and bringup exits 1.

The processes share a CAN bus through python-can-remote: a server on 127.0.0.1 bridges one
python-can `virtual` bus; the emulator (in this process), the gateway and bringup's failsafe
client each connect to it as `can.Bus(interface="remote", channel="ws://127.0.0.1:PORT/")`.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

from bha_msgs.msg import BellowsPressures
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.transport import DEFAULT_VENTED_BELOW_MBAR
from bha_ros.names import BELLOWS_NAMES
from ros_harness import Probe, node_env, shared_can_bus
from waiting import wait_until

pytestmark = pytest.mark.ros


@pytest.fixture
def shared_bus(tmp_path):
    with shared_can_bus(tmp_path) as address:
        yield address


def test_gateway_killed_terminal_ends_vented(shared_bus, ros_domain_id, tmp_path):
    emulator = ValveTerminalEmulator(shared_bus, interface="remote", time_constant_s=0.05).start()
    err_path = tmp_path / "bringup.err"
    err = open(err_path, "w")
    # No --no-controller: on the CAN backend the controller starts by default, here reading
    # the tip from a motion-capture topic.
    bringup = subprocess.Popen([sys.executable, "-m", "bha_ros", "bringup", "--backend", "can",
                                "--interface", "remote", "--channel", shared_bus,
                                "--tip-pose", "/mocap/bha_tip", "--log-dir", str(tmp_path / "logs")],
                               env=node_env(ros_domain_id), stderr=err, text=True)
    probe = Probe(ros_domain_id)
    stop_sending = threading.Event()
    try:
        # On CAN the gateway starts unconfigured; the operator activates it.
        env = node_env(ros_domain_id)
        for transition in ("configure", "activate"):
            out = subprocess.run([sys.executable, "-m", "bha_ros", "lifecycle", transition, "--wait", "60"],
                                 env=env, capture_output=True, text=True, timeout=120)
            assert out.returncode == 0, out.stderr
        wait_until(lambda: emulator.closed_loop, 60, "the gateway's start of the closed loop")
        wait_until(lambda: any(i.node_name == "controller"
                               for i in probe.node.get_subscriptions_info_by_topic("/mocap/bha_tip")),
                   60, "the controller subscribed to /mocap/bha_tip")
        pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
        bar = {"s1_b1": 1.2, "s2_b3": 0.8}
        msg = BellowsPressures(names=list(BELLOWS_NAMES),
                               pressures=[bar.get(n, 0.0) * 1e5 for n in BELLOWS_NAMES])

        def send() -> None:  # keeps the gateway's watchdog fed until the kill
            while not stop_sending.wait(0.05):
                pub.publish(msg)

        threading.Thread(target=send, daemon=True).start()
        # Default channel map: s1_b1 on terminal channel 1, s2_b3 on channel 6.
        wait_until(lambda: emulator.pressures_mbar()[0] > 1100 and emulator.pressures_mbar()[5] > 700,
                   30, "the terminal pressurised through the gateway")
        pid = int(re.search(r"pressure_command \(pid (\d+)\)", err_path.read_text()).group(1))
        os.kill(pid, signal.SIGKILL)
        killed = time.monotonic()
        stop_sending.set()
        wait_until(lambda: emulator.setpoints_mbar == [0] * 8, 10, "the watchdog's vent")
        # The goal is 1.5 s (the watchdog's 0.5 s time-out, then opening the bus and the vent:
        # bench/fault_matrix.py measures it); the bound leaves room for a loaded machine.
        assert time.monotonic() - killed < 3.0
        assert bringup.wait(60) == 1
        text = err_path.read_text()
        first = text.index("pressure_command exited with status -9; the terminal is vented before anything else")
        assert first < text.index("the gateway's watchdog vented the terminal") < text.index("stopping the rest"), text
        assert "vent done" in (tmp_path / "logs" / "gateway_watchdog.log").read_text()
        assert not emulator.closed_loop
        assert emulator.setpoints_mbar == [0] * 8
        assert max(emulator.pressures_mbar()) <= DEFAULT_VENTED_BELOW_MBAR + 0.5  # read-back rounds to 1 mbar
    finally:
        stop_sending.set()
        if bringup.poll() is None:
            bringup.send_signal(signal.SIGINT)
            try:
                bringup.wait(30)
            except subprocess.TimeoutExpired:
                bringup.kill()
        err.close()
        probe.close()
        emulator.stop()
