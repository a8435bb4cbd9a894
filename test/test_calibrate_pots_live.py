"""`bha calibrate-pots` against the simulated arm, as on hardware: gateway running, pots
published; it vents, records the pots at rest and writes the file the estimator reads, and
it refuses (writing nothing) while the arm stays pressurised."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from bha_msgs.msg import BellowsPressures
from bha_ros.channels import bellows_values
from bha_ros.model.build import build_model
from bha_ros.processes import find_executable
from bha_ros.sensors.calibration_file import load_pot_calibration
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros


def _calibrate(domain: int, out, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(find_executable("bha")), "calibrate-pots", "--out", str(out), *extra],
                          env=node_env(domain), capture_output=True, text=True, timeout=120)


def _suite(domain: int, tmp_path, *simulator_args: str) -> NodeProcesses:
    nodes = NodeProcesses(domain, tmp_path)
    nodes.run("simulator", "-p", "model:=full", *simulator_args)
    nodes.run("pressure_command")
    return nodes


def test_calibration_at_rest_matches_the_simulated_pots(ros_domain_id, tmp_path):
    nodes = _suite(ros_domain_id, tmp_path)
    probe = Probe(ros_domain_id)
    pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    try:
        wait_until(lambda: pub.get_subscription_count() > 0, 60, "the gateway")
        pub.publish(BellowsPressures(pressures=[40000.0] * 6))  # pressurised: it must vent first
        out = tmp_path / "pots.yaml"
        run = _calibrate(ros_domain_id, out, "--travel-mm-per-volt", "328.947", "--rest-lengths",
                         *["101.4"] * 6, "--timeout", "60")
        assert run.returncode == 0, run.stderr
        cal = load_pot_calibration(out)
        # The simulated pots read the vented arm's lengths through the default calibration;
        # the new V0 must map those lengths back within a count's length (1.6 mm).
        base = load_pot_calibration("config/string_pots.yaml")
        rest_lengths = build_model("config/arm.yaml").static(np.zeros(6)).bellows_lengths_m
        counts = base.counts(rest_lengths)
        assert np.allclose(cal.lengths_m(counts), 0.1014, atol=1.6e-3)
        assert np.allclose(cal.gain_m_per_v, 0.328947, rtol=1e-5)
    finally:
        probe.close()
        nodes.stop()


def test_refuses_while_the_arm_stays_pressurised(ros_domain_id, tmp_path):
    # Valves that can only drop 1 mbar per second: venting takes minutes.
    nodes = _suite(ros_domain_id, tmp_path, "-p", "valve_rate_limit:=100.0")
    probe = Probe(ros_domain_id)
    probe.subscribe(BellowsPressures, "/bha/pressure")
    pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    try:
        wait_until(lambda: pub.get_subscription_count() > 0, 60, "the gateway")

        def pressurised() -> bool:
            pub.publish(BellowsPressures(pressures=[40000.0] * 6))
            msg = probe.last("/bha/pressure")
            # the bellows: the read-back also carries rotation and gripper, which stay vented
            return msg is not None and min(bellows_values(msg.names, msg.pressures)) > 2000.0

        wait_until(pressurised, 60, "the arm above 20 mbar")
        out = tmp_path / "pots.yaml"
        run = _calibrate(ros_domain_id, out, "--travel-mm-per-volt", "328.9", "--timeout", "3")
        assert run.returncode != 0
        last = probe.last("/bha/pressure")
        assert "still pressurised" in run.stderr and "nothing written" in run.stderr, \
            (run.stderr, list(last.pressures))
        assert "Traceback" not in run.stderr and not out.exists()
    finally:
        probe.close()
        nodes.stop()
