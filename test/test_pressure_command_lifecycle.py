"""pressure_command as a managed node: on CAN it starts unconfigured and silent on the bus;
configure opens the bus, activate starts the closed loop vented, deactivate vents and stops
it, cleanup closes; failed transitions leave it where it was; `bha lifecycle` drives it."""
from __future__ import annotations

import subprocess
import sys
import uuid

import numpy as np
import pytest
import rclpy
from can_frames import VENT, assert_ends_with_vent_wait_stop
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter

from bha_msgs.msg import BellowsPressures
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.command.validate import Rejection, RejectReason
from bha_ros.nodes.pressure_command import PressureCommandNode
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros

REPLY_ID = 0x581
START = bytes([0x1F, 0xE0])
SUCCESS = TransitionCallbackReturn.SUCCESS


@pytest.fixture
def managed(ros_domain_id):
    channel = f"bha-lc-{uuid.uuid4().hex[:8]}"
    emulator = ValveTerminalEmulator(channel, reply_id=REPLY_ID, time_constant_s=0.0).start()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    made = []

    def make(**extra):
        overrides = [Parameter("backend", value="can"), Parameter("interface", value="virtual"),
                     Parameter("channel", value=channel), Parameter("reply_id", value=REPLY_ID),
                     Parameter("slew_rate", value=1e9), Parameter("watchdog_timeout", value=30.0)]
        overrides += [Parameter(k, value=v) for k, v in extra.items()]
        node = PressureCommandNode(context=context, namespace="bha", parameter_overrides=overrides)
        made.append(node)
        return node

    try:
        yield emulator, make
    finally:
        for node in made:
            node.close()
            node.destroy_node()
        rclpy.shutdown(context=context)
        emulator.stop()


def _setpoint(node, bar):
    return node.gateway.on_setpoint([], [bar * 1e5] * 6, 0.0, node._now())


def test_can_gateway_waits_unconfigured_and_silent(managed):
    emulator, make = managed
    node = make()  # autostart defaults to false with backend can
    assert emulator.requests == []
    refused = _setpoint(node, 0.5)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.INACTIVE


def test_transitions_drive_the_terminal(managed):
    emulator, make = managed
    node = make()
    assert node.trigger_configure() == SUCCESS
    assert emulator.requests == [] and node.backend.terminal is not None  # bus open, nothing sent
    assert node.trigger_activate() == SUCCESS
    assert emulator.requests[:3] == [START] + VENT and emulator.closed_loop  # then the link polls
    assert not isinstance(_setpoint(node, 0.5), Rejection)
    node._advance()
    wait_until(lambda: emulator.setpoints_mbar == [500] * 6 + [0, 0], 10, "set-point on the terminal")
    assert node.trigger_deactivate() == SUCCESS
    assert_ends_with_vent_wait_stop(emulator.requests)
    assert not emulator.closed_loop and emulator.setpoints_mbar == [0] * 8
    assert isinstance(_setpoint(node, 0.5), Rejection)
    before = len(emulator.requests)
    assert node.trigger_activate() == SUCCESS  # again: closed loop on, vented
    assert emulator.requests[before:before + 3] == [START] + VENT
    assert node.trigger_deactivate() == SUCCESS
    sent = len(emulator.requests)
    assert node.trigger_cleanup() == SUCCESS
    assert node.backend.terminal is None and len(emulator.requests) == sent  # already vented and off
    assert node.trigger_shutdown() == SUCCESS


def test_failed_activation_stays_inactive_and_can_be_retried(managed):
    emulator, make = managed
    node = make()
    assert node.trigger_configure() == SUCCESS
    emulator.silent = True
    assert node.trigger_activate() == TransitionCallbackReturn.FAILURE
    assert not node.gateway.active
    emulator.silent = False
    assert node.trigger_activate() == SUCCESS and emulator.closed_loop


def test_autostart_on_can_configures_and_activates(managed):
    emulator, make = managed
    make(autostart=True)
    assert emulator.requests[:3] == [START] + VENT


def _bha(domain, *argv):
    return subprocess.run([sys.executable, "-m", "bha_ros", "lifecycle", *argv], env=node_env(domain),
                          capture_output=True, text=True, timeout=90)


def test_bha_lifecycle_deactivates_and_activates_the_sim_gateway(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("pressure_command", "-p", "slew_rate:=1000000.0", "-p", "watchdog_timeout:=30.0")
    probe = Probe(ros_domain_id)
    probe.subscribe(BellowsPressures, "/bha/sim/pressure_command")
    pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    try:
        out = _bha(ros_domain_id, "state", "--wait", "20")
        assert (out.returncode, out.stdout.strip()) == (0, "active"), out.stderr
        wait_until(lambda: pub.get_subscription_count() > 0, 20, "gateway subscribed")
        pub.publish(BellowsPressures(pressures=[30000.0] * 8))
        wait_until(lambda: probe.messages("/bha/sim/pressure_command")
                   and np.allclose(probe.last("/bha/sim/pressure_command").pressures, 30000.0), 15, "forwarded")
        out = _bha(ros_domain_id, "deactivate")
        assert out.returncode == 0 and out.stderr.strip() == "pressure_command: active -> inactive", out.stderr
        wait_until(lambda: np.allclose(probe.last("/bha/sim/pressure_command").pressures, 0.0), 15, "vented")
        out = _bha(ros_domain_id, "deactivate")  # not allowed from inactive: one line
        assert out.returncode == 2
        assert out.stderr.count("\n") == 1 and "allowed from inactive: activate, cleanup, shutdown" in out.stderr
        assert _bha(ros_domain_id, "activate").returncode == 0
        assert _bha(ros_domain_id, "state").stdout.strip() == "active"
    finally:
        probe.close()
        code = nodes.stop_node("pressure_command")
        assert code == 0, nodes.log("pressure_command")


def test_destroyed_gateway_leaves_nothing_in_the_graph(ros_domain_id):
    # rclpy's LifecycleNode alone keeps its participant alive after destroy_node.
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    PressureCommandNode(context=context, namespace="bha").destroy_node()
    rclpy.shutdown(context=context)
    probe = Probe(ros_domain_id)
    try:
        with pytest.raises(AssertionError):  # an observation window: the topic must not show up
            wait_until(lambda: any("pressure_command" in name
                                   for name, _ in probe.node.get_topic_names_and_types()), 2.0, "stale topics")
    finally:
        probe.close()
