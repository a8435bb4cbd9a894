"""The gateway's backends without ROS: chosen by name, each doing its part of the life cycle
(the CAN one against the valve-terminal emulator on python-can's in-process virtual bus)."""
from __future__ import annotations

import uuid
from dataclasses import replace

import numpy as np
import pytest
from can_frames import VENT, assert_ends_with_vent_wait_stop

from bha_ros.can.bus_options import bus_settings
from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.link import Backoff
from bha_ros.can.settings import CanSettings
from bha_ros.command.backend import BackendWiring, GatewayBackend, HealthLevel
from bha_ros.command.backends import BACKEND_NAMES, backend_class
from bha_ros.command.backends.can import CanBackend, settings_from_parameters
from bha_ros.command.backends.sim import SimBackend
from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from waiting import wait_until

REPLY_ID = 0x581
START = bytes([0x1F, 0xE0])
# The gateway's parameters with nothing set ("from the file"), as pressure_command declares them.
UNSET_CAN = {"can_config": "", "interface": "", "channel": "", "bitrate": 0, "request_id": -1,
             "reply_id": -2, "poll_rate": 50.0}


def test_backends_are_chosen_by_name():
    assert BACKEND_NAMES == ("sim", "can")
    assert backend_class("sim") is SimBackend and backend_class("can") is CanBackend
    for name in BACKEND_NAMES:
        assert issubclass(backend_class(name), GatewayBackend)
    with pytest.raises(BhaError, match=r"backend 'serial' is not known; known: sim, can"):
        backend_class("serial")


def test_sim_backend_publishes_commands_and_vents():
    sent = []
    backend = SimBackend.from_parameters({"keepalive_rate": 4.0}, BackendWiring(BELLOWS_NAMES, sent.append))
    assert backend.keepalive_period_s == 0.25 and backend.command_topic == "sim/pressure_command"
    backend.activate()
    backend.forward(np.full(6, 5e4))
    backend.deactivate()
    assert [list(c) for c in sent] == [[5e4] * 6, [0.0] * 6]
    with pytest.raises(BhaError, match="needs the node's publisher"):
        SimBackend.from_parameters({"keepalive_rate": 4.0}, BackendWiring(BELLOWS_NAMES))
    with pytest.raises(BhaError, match=r"keepalive_rate = 0.0 Hz: must be > 0"):
        SimBackend(sent.append, 0.0, 6)


def test_can_parameters_replace_the_file_only_where_set():
    base = CanSettings(interface="socketcan", channel="can0", bitrate=500_000, request_id=0x601, reply_id=0x581)
    assert settings_from_parameters(UNSET_CAN, base=base) == base
    changed = settings_from_parameters({**UNSET_CAN, "interface": "pcan", "channel": "PCAN_USBBUS1",
                                        "bitrate": 250_000, "request_id": 0, "reply_id": -1}, base=base)
    assert changed == replace(base, interface="pcan", channel="PCAN_USBBUS1", bitrate=250_000, request_id=0,
                              reply_id=None)
    assert bus_settings(None, "virtual", None, reply_id=0x123, base=base) == replace(base, interface="virtual",
                                                                                     reply_id=0x123)


@pytest.fixture
def terminal():
    channel = f"bha-backend-{uuid.uuid4().hex[:8]}"
    with ValveTerminalEmulator(channel, reply_id=REPLY_ID, time_constant_s=0.0) as emulator:
        params = {**UNSET_CAN, "interface": "virtual", "channel": channel, "reply_id": REPLY_ID}
        yield emulator, CanBackend.from_parameters(params, BackendWiring(BELLOWS_NAMES, settings=CanSettings()))


def test_can_backend_life_cycle_on_the_terminal(terminal):
    emulator, backend = terminal
    backend.forward(np.full(6, 5e4))  # not active: nothing to send
    backend.configure()
    assert emulator.requests == []  # the bus is open, nothing sent yet
    backend.activate()
    assert emulator.requests[:3] == [START, *VENT] and emulator.closed_loop
    # The gateway's order (s1_b1..s2_b3) onto the terminal's channels; 7 and 8 stay vented.
    backend.forward(np.array([1.0, 0.5, 0.2, 0.0, 1.2, 0.8]) * 1e5)
    wait_until(lambda: emulator.setpoints_mbar == [1000, 500, 200, 0, 1200, 800, 0, 0], 5, "the set-point")
    readbacks: list[np.ndarray] = []

    def read_back_set_point() -> bool:
        value = backend.take_readback_pa()
        if value is not None:
            readbacks.append(value)
        return bool(readbacks) and readbacks[-1][4] == 1.2e5

    wait_until(read_back_set_point, 5, "the read-back of the set-point")
    assert np.allclose(readbacks[-1], np.array([1.0, 0.5, 0.2, 0.0, 1.2, 0.8]) * 1e5)
    health = backend.health()
    assert health.level is HealthLevel.OK and health.values["link_state"] == "running"
    backend.deactivate()
    assert_ends_with_vent_wait_stop(emulator.requests)
    assert not emulator.closed_loop
    backend.close()
    backend.close()  # idempotent
    assert backend.take_errors() == []


def test_can_backend_reports_a_terminal_that_does_not_answer(terminal):
    emulator, backend = terminal
    backend.configure()
    emulator.silent = True
    with pytest.raises(BhaError, match=r"valve terminal on virtual:bha-backend-\w+, request id 0x601 did not "
                                       r"start its closed loop"):
        backend.activate()
    backend.close()


def test_can_backend_refuses_a_channel_no_map_can_drive():
    with pytest.raises(BhaError, match=r"channel 'wrist': no channel map entry can drive it; known: s1_b1"):
        CanBackend(CanSettings(), (*BELLOWS_NAMES, "wrist"), 0.05)


def test_can_backend_drives_and_reads_back_all_eight_channels(terminal):
    emulator, _ = terminal
    params = {**UNSET_CAN, "interface": "virtual", "channel": emulator.channel, "reply_id": REPLY_ID}
    backend = CanBackend.from_parameters(params, BackendWiring(CHANNEL_NAMES, settings=CanSettings()))
    assert backend.unwired_channels == () and backend.readback_names == CHANNEL_NAMES
    backend.configure()
    backend.activate()
    try:
        command = np.array([1.0, 0.5, 0.2, 0.0, 1.2, 0.8, 0.7, 0.35]) * 1e5
        backend.forward(command)
        wait_until(lambda: emulator.setpoints_mbar == [1000, 500, 200, 0, 1200, 800, 700, 350], 5, "eight set-points")
        wait_until(lambda: (value := backend.take_readback_pa()) is not None and np.allclose(value, command),
                   5, "all eight read back, in channel order")
    finally:
        backend.close()


def test_can_backend_without_a_gripper_channel_leaves_it_unwired(terminal):
    emulator, _ = terminal
    mapping = {name: ch for name, ch in DEFAULT_CHANNEL_MAP.items() if name != "gripper"}
    settings = replace(CanSettings(), interface="virtual", channel=emulator.channel, reply_id=REPLY_ID,
                       channel_map=ChannelMap(mapping))
    backend = CanBackend(settings, CHANNEL_NAMES, 0.05)
    assert backend.unwired_channels == ("gripper",)
    assert backend.readback_names == CHANNEL_NAMES[:7]
    backend.configure()
    backend.activate()
    try:
        backend.forward(np.array([0.1] * 7 + [0.0]) * 1e5)
        wait_until(lambda: emulator.setpoints_mbar == [100] * 7 + [0], 5, "seven set-points, channel 8 vented")
        wait_until(lambda: (value := backend.take_readback_pa()) is not None and value.shape == (7,)
                   and np.allclose(value, 1e4), 5, "the seven mapped channels read back")
    finally:
        backend.close()


def test_vent_after_a_failed_link_is_queued_said_and_applied_when_the_terminal_answers(terminal):
    emulator, _ = terminal
    params = {**UNSET_CAN, "interface": "virtual", "channel": emulator.channel, "reply_id": REPLY_ID}
    settings = settings_from_parameters(params, base=CanSettings())
    backend = CanBackend(settings, BELLOWS_NAMES, 0.05, backoff=Backoff(first_s=0.05, max_s=0.1, max_attempts=3))
    backend.configure()
    backend.activate()
    try:
        backend.forward(np.full(6, 5e4))
        wait_until(lambda: emulator.setpoints_mbar[:6] == [500] * 6, 5, "0.5 bar on the terminal")
        wait_until(lambda: (backend.take_readback_pa() is not None) and backend._last_mbar == [500] * 6 + [0, 0],
                   5, "its read-back")
        emulator.silent = True
        wait_until(lambda: backend.health().values["link_state"] == "failed", 30, "the link giving up")
        backend.forward(np.zeros(6))  # what the gateway forwards on ~/vent
        blocked = backend.vent_blocked()
        assert blocked is not None and "vent queued" in blocked and "last read at max 500 mbar" in blocked
        assert emulator.setpoints_mbar[:6] == [500] * 6  # still inflated: the reply said so
        emulator.silent = False  # the link is back: the vent goes out without any enable
        wait_until(lambda: emulator.setpoints_mbar == [0] * 8, 10, "the queued vent on the terminal")
        assert backend.vent_blocked() is None
    finally:
        backend.close()
