"""The whole suite through the CAN backend with the virtual arm: `bha bringup --backend can
--virtual-arm` and `bha demo --backend can` (scenario (b)), as a user runs them."""
from __future__ import annotations

import json
import signal
import subprocess

import numpy as np
import pytest

from bha_msgs.msg import BellowsPressures, StringPotReadings
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, END_EFFECTOR_NAMES
from bha_ros.processes import find_executable
from ros_harness import Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros

SETTLED_BOUND_MM = 5.0  # scenario (b) on the estimate, the same bound as the sim backend's


def test_bringup_virtual_arm_reads_back_over_can(ros_domain_id, tmp_path):
    proc = subprocess.Popen([str(find_executable("bha")), "bringup", "--backend", "can", "--virtual-arm",
                             "--no-controller", "--log-dir", str(tmp_path)], env=node_env(ros_domain_id),
                            stderr=subprocess.PIPE, text=True)
    probe = Probe(ros_domain_id)
    probe.subscribe(BellowsPressures, "/bha/pressure")
    probe.subscribe(StringPotReadings, "/bha/string_pots")
    pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    target = np.array([30000.0, 10000.0, 0.0, 20000.0, 0.0, 5000.0])
    try:
        wait_until(lambda: pub.get_subscription_count() > 0 and probe.messages("/bha/pressure")
                   and probe.messages("/bha/string_pots"), 90, "the gateway's read-back and the pots")

        def measured(names=BELLOWS_NAMES):
            pub.publish(BellowsPressures(pressures=list(target)))  # keeps the watchdog fed
            msg = probe.last("/bha/pressure")
            by_name = dict(zip(msg.names, msg.pressures))
            return np.array([by_name[n] for n in names])

        # The gateway's read-back comes from the simulated valves over CAN: whole mbar, noisy.
        wait_until(lambda: np.allclose(measured(), target, atol=1000.0), 60, "read-back near the set-point")
        values = np.array(probe.last("/bha/pressure").pressures)
        assert np.allclose(values / 100.0, np.round(values / 100.0))
        assert list(probe.last("/bha/pressure").names) == list(CHANNEL_NAMES)
        # Rotation and gripper through the gateway and the CAN bus to the virtual arm and back
        # (the six bellows' set-points that keep the watchdog fed leave them where they are).
        pub.publish(BellowsPressures(names=list(END_EFFECTOR_NAMES), pressures=[40000.0, 25000.0]))
        wait_until(lambda: np.allclose(measured(END_EFFECTOR_NAMES), [40000.0, 25000.0], atol=1000.0), 60,
                   "rotation and gripper read back near their set-points")
        sim_log = (tmp_path / "simulator.log").read_text()
        assert "virtual arm: valve terminal on remote:ws://127.0.0.1:" in sim_log
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
    finally:
        if proc.poll() is None:
            proc.kill()
        probe.close()


def test_demo_over_can_meets_the_settled_bounds(ros_domain_id, tmp_path):
    out = tmp_path / "demo"
    # Quarter pace (test_closed_loop_estimate: half): the nodes' computing time on this shared
    # machine must not count as loop latency in simulated time; the CAN path adds a worker
    # thread and a bus server, and at half pace under a full test run the first target came
    # out at 6.9 mm once.
    run = subprocess.run([str(find_executable("bha")), "demo", "--only", "full", "--backend", "can",
                          "--real-time-factor", "0.25", "--out", str(out)],
                         env=node_env(ros_domain_id), capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())["full"]
    assert summary["backend"] == "can"
    errors = summary["settled_errors_mm"]
    print("scenario (b) over CAN, true tip errors (mm):", errors)
    assert max(errors["targets"] + errors["released"]) <= SETTLED_BOUND_MM, errors
    assert max(errors["push"]) <= SETTLED_BOUND_MM, errors
    counts = summary["message_counts"]
    assert counts.get("/demo/sim/pressure_command", 0) == 0  # commands went over CAN, not the topic
    assert counts["/demo/tip_estimate"] > 0 and counts["/demo/pressure"] > 0
    assert "virtual arm: valve terminal on remote:ws://127.0.0.1:" in (out / "full/logs/simulator.log").read_text()
