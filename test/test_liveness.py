"""Nothing keeps the arm inflated unwatched, on the CAN rig (test/can_rig.py): the supervisor
killed, the gateway frozen. (The gateway killed: test_bringup_failsafe.py; every fault with
its figure: bench/fault_matrix.py.) The bounds leave room for a loaded machine; the goal,
1.5 s, is what the benchmark measures."""
from __future__ import annotations

import os
import signal
import time

import pytest
from can_rig import Rig, left_running

from waiting import wait_until

pytestmark = pytest.mark.ros

BOUND_S = 3.0


@pytest.fixture
def rig(tmp_path, ros_domain_id):
    rig = Rig(tmp_path, ros_domain_id)
    try:
        yield rig
    finally:
        rig.close()


def test_supervisor_killed_the_gateway_vents_and_every_node_ends(rig):
    t0 = time.monotonic()
    os.kill(rig.bringup.pid, signal.SIGKILL)
    vented = rig.vented_after(t0, 15.0)
    assert vented is not None and vented < BOUND_S
    deadline = time.monotonic() + 10.0
    while left_running(rig, ("pressure_command", "gateway_watchdog")) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not left_running(rig, ("pressure_command", "gateway_watchdog"))
    assert "the supervisor (pid" in (rig.work / "logs" / "pressure_command.log").read_text()


def test_frozen_gateway_vented_by_its_watchdog_then_resumes_slew_limited(rig):
    gateway = rig.pid("pressure_command")
    t0 = time.monotonic()
    os.kill(gateway, signal.SIGSTOP)
    try:
        vented = rig.vented_after(t0, 10.0)
        assert vented is not None and vented < BOUND_S
        wait_until(lambda: not rig.emulator.closed_loop, 5, "the watchdog to stop the closed loop")
        time.sleep(max(0.0, 2.0 - (time.monotonic() - t0)))
    finally:
        os.kill(gateway, signal.SIGCONT)
    # The source still holds 0.5 bar: the gateway restarts the closed loop vented and ramps
    # up at its slew rate (1e6 Pa/s: 10 mbar per ms), never a step.
    samples = []
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        samples.append((time.monotonic(), max(rig.emulator.setpoints_mbar)))
        time.sleep(0.002)
    # Each change no larger than the slew rate times the time since the value before it was
    # set (the link sends the newest command; a late tick makes one larger step), plus one tick.
    since, value = samples[0]
    for t, v in samples[1:]:
        if v != value:
            assert v - value <= 10.0 * (t - since) * 1e3 + 100, (value, v, t - since)
            since, value = t, v
    assert samples[-1][1] == 500 and rig.emulator.closed_loop
    assert "beats again" in (rig.work / "logs" / "gateway_watchdog.log").read_text()
