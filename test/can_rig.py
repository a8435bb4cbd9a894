"""The CAN rig of the safety tests and bench/fault_matrix.py: the lab's set-up with the
valve-terminal emulator for the arm, on a python-can-remote loopback bus (127.0.0.1).

The emulator runs in the calling process (its pressures are sampled directly); `bha bringup
--backend can --interface remote --channel ws://... --no-controller` starts the gateway and
its independent watchdog, `bha lifecycle` activates the gateway, and a set-point source in
the calling process holds 0.5 bar on all eight channels (bellows, rotation, gripper) at 20 Hz,
so that every vent the rig measures has to empty the end effector's channels too.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from bha_msgs.msg import BellowsPressures
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.virtual_arm import free_loopback_port, loopback_bus_url, running_bus_server
from bha_ros.names import CHANNEL_NAMES
from bha_ros.supervision.supervisor import process_alive
from ros_harness import Probe, node_env
from waiting import wait_until

VENTED_MBAR = 20.0
HOLD_BAR = 0.5
SOURCE_HZ = 20.0


class Rig:
    """One fresh rig: bus, emulator, bringup (activated) and the set-point source."""

    def __init__(self, work: Path, domain: int) -> None:
        self.work, self.domain = work, domain
        self.url = loopback_bus_url(free_loopback_port())
        self._bus = running_bus_server(self.url, work / "logs")
        self._bus.__enter__()
        self.emulator = ValveTerminalEmulator(self.url, interface="remote", time_constant_s=0.05).start()
        self.env = node_env(domain)
        self.err = open(work / "bringup.err", "w")
        self.bringup = subprocess.Popen(
            [sys.executable, "-m", "bha_ros", "bringup", "--backend", "can", "--interface", "remote",
             "--channel", self.url, "--no-controller", "--log-dir", str(work / "logs")],
            env=self.env, stderr=self.err, text=True)
        self.probe = Probe(domain)
        for transition in ("configure", "activate"):
            out = subprocess.run([sys.executable, "-m", "bha_ros", "lifecycle", transition, "--wait", "60"],
                                 env=self.env, capture_output=True, text=True, timeout=120)
            if out.returncode != 0:
                raise RuntimeError(f"bha lifecycle {transition}: {out.stderr.strip()}")
        self._stop_source = threading.Event()
        self.pub = self.probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
        self.source = threading.Thread(target=self._send, daemon=True)
        self.source.start()
        wait_until(lambda: min(self.emulator.pressures_mbar()) > 0.9 * HOLD_BAR * 1000, 30,
                   "the terminal at 0.5 bar on all eight channels through the gateway")

    def _send(self) -> None:
        while not self._stop_source.wait(1.0 / SOURCE_HZ):
            self.pub.publish(BellowsPressures(pressures=[HOLD_BAR * 1e5] * len(CHANNEL_NAMES)))

    def stop_source(self) -> None:
        self._stop_source.set()

    def pid(self, name: str) -> int:
        return int(re.search(rf"{name} \(pid (\d+)\)", (self.work / "bringup.err").read_text()).group(1))

    def vented_after(self, t0: float, limit_s: float) -> float | None:
        """Seconds from t0 until every channel is below 20 mbar (sampled every 5 ms)."""
        while time.monotonic() - t0 < limit_s:
            if max(self.emulator.pressures_mbar()) < VENTED_MBAR:
                return round(time.monotonic() - t0, 3)
            time.sleep(0.005)
        return None

    def close(self) -> None:
        self.stop_source()
        pids = [int(p) for p in re.findall(r"\(pid (\d+)\)", (self.work / "bringup.err").read_text())]
        if self.bringup.poll() is None:
            self.bringup.send_signal(signal.SIGINT)
            try:
                self.bringup.wait(30)
            except subprocess.TimeoutExpired:
                self.bringup.kill()
        for pid in pids:  # orphans of a killed supervisor must have gone by themselves
            kill_quietly(pid, signal.SIGCONT)
            kill_quietly(pid, signal.SIGKILL)
        self.err.close()
        self.probe.close()
        self.emulator.stop()
        self._bus.__exit__(None, None, None)


def kill_quietly(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def left_running(rig: Rig, names: tuple[str, ...]) -> list[str]:
    """Which of the suite's processes `names` still run."""
    text = (rig.work / "bringup.err").read_text()
    return [name for name in names
            if (match := re.search(rf"{name} \(pid (\d+)\)", text)) and process_alive(int(match.group(1)))]
