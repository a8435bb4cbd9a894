"""The gateway's safety timers run on the steady clock: with use_sim_time and no /clock at all
(a simulator that is paused, slow or dead) the watchdog still vents, `~/vent` still ramps to
0 Pa and /diagnostics still reports; use_sim_time cannot be switched while it runs."""
from __future__ import annotations

import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import Trigger

from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402

from bha_msgs.msg import BellowsPressures  # noqa: E402

WATCHDOG_S = 0.5
COMMAND = "/bha/sim/pressure_command"


@pytest.fixture
def sim_time_gateway(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    # use_sim_time and nobody publishes /clock: ROS time stands at 0 for the whole test.
    nodes.run("pressure_command", "-p", "use_sim_time:=true", "-p", f"watchdog_timeout:={WATCHDOG_S}",
              "-p", "slew_rate:=200000.0")
    probe = Probe(ros_domain_id)
    probe.subscribe(BellowsPressures, COMMAND)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    try:
        wait_until(lambda: pub.get_subscription_count() > 0 and probe.messages(COMMAND), 30,
                   "pressure_command up, forwarding")
        yield probe, pub
    finally:
        probe.close()
        assert nodes.stop_node("pressure_command") == 0, nodes.log("pressure_command")


def _last(probe) -> np.ndarray:
    return np.array(probe.last(COMMAND).pressures)


def test_watchdog_vents_while_the_simulated_clock_stands_still(sim_time_gateway):
    probe, pub = sim_time_gateway
    pub.publish(BellowsPressures(pressures=[50_000.0] * 8))  # all eight channels; stamp 0 = now
    wait_until(lambda: np.allclose(_last(probe), 50_000.0), 15, "the set-point forwarded")
    last_setpoint = time.monotonic()
    wait_until(lambda: np.allclose(_last(probe), 0.0), 15, "the watchdog's vent")
    # Trip after 0.5 s, then 0.5 bar at 2 bar/s takes 0.25 s: vented 0.75 s after the last
    # set-point; the bound leaves 1.25 s for DDS and a loaded machine.
    assert time.monotonic() - last_setpoint < WATCHDOG_S + 0.25 + 1.25
    wait_until(lambda: len(probe.messages("/diagnostics")) >= 2, 10, "diagnostics on the steady clock")


def test_vent_service_ramps_down_without_a_clock(sim_time_gateway):
    probe, pub = sim_time_gateway
    for _ in range(30):  # keep the watchdog fed while the vent is asked for
        pub.publish(BellowsPressures(pressures=[30_000.0] * 8))
        time.sleep(0.02)
        if np.allclose(_last(probe), 30_000.0):
            break
    reply = probe.call(Trigger, "/bha/pressure_command/vent", Trigger.Request())
    assert reply.success
    wait_until(lambda: np.allclose(_last(probe), 0.0), 10, "the vent ramp to 0 Pa")


def test_use_sim_time_cannot_be_switched_at_run_time(sim_time_gateway):
    probe, _ = sim_time_gateway
    request = SetParameters.Request(parameters=[ParameterMsg(
        name="use_sim_time", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False))])
    reply = probe.call(SetParameters, "/bha/pressure_command/set_parameters", request)
    assert not reply.results[0].successful
    assert "use_sim_time cannot change while pressure_command runs" in reply.results[0].reason
