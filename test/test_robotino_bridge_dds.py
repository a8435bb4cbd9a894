"""The vendor's interface over DDS: a client written only from robotino_msgs' definitions
(test/vendor_bha_client.py) drives the simulated arm through the robotino_bridge and the
gateway, reads bha_readings and switches the compressors; a command of the wrong count is
refused with a one-line error and nothing reaches the gateway."""
from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from bha_msgs.msg import BellowsPressures, BoardSensors
from bha_ros.names import CHANNEL_NAMES
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros

CLIENT = Path(__file__).with_name("vendor_bha_client.py")
COMMAND_BAR = [0.30, 0.25, 0.20, 0.15, 0.10, 0.05, 0.40, 0.60]


def test_the_vendor_client_knows_nothing_but_the_vendor_definitions():
    imported = set()
    for node in ast.walk(ast.parse(CLIENT.read_text())):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module.split(".")[0])
    assert imported == {"argparse", "json", "sys", "time", "rclpy", "robotino_msgs"}


@pytest.fixture(scope="module")
def suite(tmp_path_factory, module_domain_id):
    tmp = tmp_path_factory.mktemp("robotino_bridge")
    nodes = NodeProcesses(module_domain_id, tmp)
    nodes.run("simulator", "-p", "model:=full")
    nodes.run("pressure_command")
    nodes.run("robotino_bridge", "-p", "backend:=sim", "-p", "pressure_topic:=pressure_readback")
    probe = Probe(module_domain_id)
    probe.subscribe(BellowsPressures, "/bha/pressure_setpoint")
    probe.subscribe(BoardSensors, "/bha/board_sensors", depth=20)
    try:
        wait_until(lambda: probe.messages("/bha/board_sensors"), 120, "the simulator's board_sensors")
        yield module_domain_id, nodes, probe
    finally:
        probe.close()
        for name in ("robotino_bridge", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def _client(domain: int, *args: str, timeout_s: float = 40.0) -> tuple[int, list[dict]]:
    run = subprocess.run([sys.executable, str(CLIENT), *args], env=node_env(domain), capture_output=True,
                         text=True, timeout=timeout_s + 60)
    return run.returncode, [json.loads(line) for line in run.stdout.splitlines() if line.startswith("{")]


def test_eight_bar_values_drive_the_arm_and_come_back_in_bha_readings(suite):
    domain, nodes, probe = suite
    code, lines = _client(domain, *map(str, COMMAND_BAR), "--timeout", "40")
    assert code == 0, (lines[-3:], nodes.log("robotino_bridge")[-2000:])
    final = lines[-1]["final"]
    assert final["pressures"] == pytest.approx(COMMAND_BAR, abs=0.03)
    assert len(final["stringPots"]) == 6 and all(0 < v < 1024 for v in final["stringPots"])
    # The foil pot is the board's: the value the simulator's board_sensors gave.
    assert final["foilPot"] in {float(m.foil_pot_raw_count) for m in probe.messages("/bha/board_sensors")}
    # Every value passed the gateway as one named set-point of the bridge's, in Pa.
    sent = [m for m in probe.messages("/bha/pressure_setpoint") if m.source == "robotino_bridge"]
    assert sent and list(sent[0].names) == list(CHANNEL_NAMES)
    assert list(sent[0].pressures) == pytest.approx([v * 1e5 for v in COMMAND_BAR], rel=1e-6)


@pytest.mark.parametrize("count", [6, 9])
def test_a_command_of_the_wrong_count_is_refused_in_one_line_and_nothing_is_sent(suite, count):
    domain, nodes, probe = suite
    probe.clear("/bha/pressure_setpoint")
    code, lines = _client(domain, *["0.2"] * count, "--timeout", "3")
    assert code == 0 and "timeout" in lines[-1], lines
    assert not [m for m in probe.messages("/bha/pressure_setpoint") if m.source == "robotino_bridge"]
    wait_until(lambda: f"pressures has {count} values; exactly 8 needed" in nodes.log("robotino_bridge"), 10,
               "the bridge's one-line error")
    line = next(x for x in nodes.log("robotino_bridge").splitlines() if f"pressures has {count} values" in x)
    assert "nothing sent" in line and "Traceback" not in nodes.log("robotino_bridge")


def test_the_compressor_service_switches_the_simulated_compressors(suite):
    domain, _nodes, probe = suite
    for state, expected in (("off", False), ("on", True)):
        code, lines = _client(domain, "--compressors", state, "--timeout", "3")
        assert {"compressors": state, "replied": True} in lines, lines
        probe.clear("/bha/board_sensors")
        wait_until(lambda expected=expected: probe.messages("/bha/board_sensors") and
                   probe.last("/bha/board_sensors").compressors_enabled is expected, 10,
                   f"compressors {state} on board_sensors")


def test_the_vendor_client_does_not_take_the_arm_from_its_owner_unless_take_over_is_set(suite):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    domain, nodes, probe = suite
    other = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    hold = probe.node.create_timer(0.1, lambda: other.publish(BellowsPressures(
        names=list(CHANNEL_NAMES), pressures=[10000.0] * 8, source="someone_else")))
    try:
        wait_until(lambda: [m for m in probe.messages("/bha/pressure_setpoint") if m.source == "someone_else"], 10,
                   "the other source's set-points")
        code, lines = _client(domain, *map(str, COMMAND_BAR), "--timeout", "5")
        assert code == 1, lines[-1:]  # not reached: the gateway refused every one
        assert lines[-1]["timeout"]["pressures"] == pytest.approx([0.1] * 8, abs=0.03)  # the owner's
        wait_until(lambda: "set_bha_pressures refused by the gateway (not_owner)" in nodes.log("robotino_bridge"),
                   10, "the bridge's log of the gateway's refusal")
        request = SetParameters.Request(parameters=[Parameter(name="take_over", value=ParameterValue(
            type=ParameterType.PARAMETER_BOOL, bool_value=True))])
        assert probe.call(SetParameters, "/bha/robotino_bridge/set_parameters", request).results[0].successful
        # The other source keeps sending: the bridge's set-points take the arm from it (its own are
        # refused from then on, as it does not take over).
        code, lines = _client(domain, *map(str, COMMAND_BAR), "--timeout", "40")
        assert code == 0, lines[-1:]
    finally:
        hold.cancel()
        probe.node.destroy_timer(hold)
        probe.node.destroy_publisher(other)
