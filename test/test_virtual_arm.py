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
from bha_ros.names import BELLOWS_NAMES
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
