"""The virtual arm's CAN side: the terminal protocol over a bus shared through 127.0.0.1."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap
from bha_ros.can.transport import CanTransport, ErrorReply, ValveTerminalClient
from bha_ros.can.virtual_arm import (
    PhysicsTerminal,
    bus_server_command,
    free_loopback_port,
    loopback_bus_url,
    start_bus_server,
)
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from waiting import wait_until


@pytest.fixture
def bus():
    port = free_loopback_port()
    server = start_bus_server(port)
    try:
        yield loopback_bus_url(port)
    finally:
        server.terminate()
        server.wait(10)


def test_the_bus_server_binds_loopback_only():
    cmd = bus_server_command(5555, "x")
    assert cmd[cmd.index("-H") + 1] == "127.0.0.1"
    assert loopback_bus_url(5555) == "ws://127.0.0.1:5555/"


def test_physics_terminal_takes_setpoints_and_reports_the_simulated_pressures(bus):
    cmap = ChannelMap(DEFAULT_CHANNEL_MAP)
    with PhysicsTerminal(bus, cmap, interface="remote") as terminal:
        client = ValveTerminalClient(CanTransport("remote", bus), reply_timeout_s=1.0, start_timeout_s=2.0)
        try:
            # closed loop off: set-points refused, pressures hold where they are
            with pytest.raises(ErrorReply):
                client.set_pressures_mbar([100] * 8)
            held = np.full(6, 3000.0)
            assert np.array_equal(terminal.command_pa(BELLOWS_NAMES, held), held)
            client.start_closed_loop()
            client.set_pressures_mbar([100, 200, 300, 400, 500, 600, 0, 0])
            # the accepted set-points are what the simulator's valves are driven towards
            assert np.allclose(terminal.command_pa(BELLOWS_NAMES, held), [1e4, 2e4, 3e4, 4e4, 5e4, 6e4])
            # the read-back is whatever the simulation reports, rounded to whole mbar
            terminal.report_pa(BELLOWS_NAMES, np.array([1234.4, 0.0, 50000.0, 7.0, 150000.0, 99.6]))
            assert client.get_pressures_mbar() == [12, 0, 500, 0, 1500, 1, 0, 0]
            terminal.report_pa(BELLOWS_NAMES, np.zeros(6))  # vented: the close waits for this read-back
        finally:
            client.close()  # vents and stops the closed loop, as the gateway does
        wait_until(lambda: not terminal.closed_loop, 5.0, "the terminal to leave closed loop")
        assert terminal.setpoints_mbar == [0] * 8


class _Log:
    def get_logger(self):
        return self

    def info(self, text):
        self.line = text


def _terminal_params(channel: str) -> dict:
    # The simulator's parameters the virtual terminal reads: no read-back noise or delay, and a
    # valve lag without rate limit, so that the end channels' response is the plain lag.
    return {"can_terminal": f"virtual:{channel}", "can_config": "", "sensors.pressure.noise": 0.0,
            "sensors.pressure.delay": 0.0, "sensors.seed": 0, "valve_time_constant": 0.05,
            "valve_rate_limit": 0.0}


def test_a_six_bellows_model_leaves_rotation_and_gripper_to_the_terminal_with_the_valve_lag():
    import uuid

    from bha_ros.nodes.virtual_terminal import VirtualTerminal

    channel = f"vt-{uuid.uuid4().hex}"
    log = _Log()
    terminal = VirtualTerminal(log, _terminal_params(channel), BELLOWS_NAMES)
    client = ValveTerminalClient(CanTransport("virtual", channel), reply_timeout_s=1.0, start_timeout_s=2.0)
    try:
        assert terminal.own_names == ("rotation", "gripper")
        assert "rotation, gripper modelled by the terminal" in log.line
        client.start_closed_loop()
        client.set_pressures_mbar([100, 0, 0, 0, 0, 0, 1000, 500])
        # The model's channels get their set-points; the end channels are not the model's.
        assert np.allclose(terminal.command_pa(np.zeros(6)), [1e4, 0, 0, 0, 0, 0])
        for step in range(6):  # 50 ms of simulated time in 10 ms steps: one time constant
            terminal.report(0.01 * step, np.zeros(6))
        lagged = 1 - np.exp(-1.0)
        assert np.allclose(terminal.own_pressures_pa(), [1e5 * lagged, 5e4 * lagged])
        readback = client.get_pressures_mbar()
        assert readback[6:] == [round(1000 * lagged), round(500 * lagged)] and readback[:6] == [0] * 6
        client.vent()
        for step in range(6, 200):
            terminal.report(0.01 * step, np.zeros(6))
        assert client.get_pressures_mbar() == [0] * 8  # vented: all eight down
    finally:
        client.close()
        terminal.close()


def test_an_eight_channel_model_takes_every_channel_itself():
    import uuid

    from bha_ros.nodes.virtual_terminal import VirtualTerminal

    channel = f"vt-{uuid.uuid4().hex}"
    terminal = VirtualTerminal(_Log(), _terminal_params(channel), CHANNEL_NAMES)
    client = ValveTerminalClient(CanTransport("virtual", channel), reply_timeout_s=1.0, start_timeout_s=2.0)
    try:
        assert terminal.own_names == ()
        client.start_closed_loop()
        client.set_pressures_mbar([100, 0, 0, 0, 0, 0, 1000, 500])
        assert np.allclose(terminal.command_pa(np.zeros(8)), [1e4, 0, 0, 0, 0, 0, 1e5, 5e4])
        terminal.report(0.0, np.array([1e4, 0, 0, 0, 0, 0, 9e4, 4e4]))
        assert client.get_pressures_mbar() == [100, 0, 0, 0, 0, 0, 900, 400]
        terminal.report(0.01, np.zeros(8))
    finally:
        client.close()
        terminal.close()
