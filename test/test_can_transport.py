"""ValveTerminalClient against the emulator on python-can's in-process `virtual` bus: frames on
the wire, read-back, time-outs / error replies / corrupt replies counted and retried, and the
vent-then-stop sequence on close."""
import os
import threading
import uuid

import can
import pytest
from can_frames import VENT, assert_ends_with_vent_wait_stop

from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap
from bha_ros.can.codec import Command
from bha_ros.can.emulator import DEFAULT_EMULATOR_REPLY_ID, Fault, ValveTerminalEmulator
from bha_ros.can.transport import (
    DEFAULT_VENTED_BELOW_MBAR,
    BadReply,
    CanTransport,
    ErrorReply,
    NotVented,
    ReplyTimeout,
    TransportError,
    ValveTerminalClient,
)
from waiting import wait_until

# Generous per-attempt time-out for requests that are answered (a loaded 2-core machine must
# not produce spurious time-outs); tests of time-outs use dropped replies, not slowness.
ANSWERED_TIMEOUT_S = 1.0
DROP_TIMEOUT_S = 0.1


@pytest.fixture
def channel():
    return f"test-{uuid.uuid4().hex}"


@pytest.fixture
def emulator(channel):
    with ValveTerminalEmulator(channel, time_constant_s=0.0) as emu:
        yield emu


def make_client(channel, timeout_s=ANSWERED_TIMEOUT_S, retries=2, reply_id=None):
    transport = CanTransport("virtual", channel, reply_id=reply_id)
    return ValveTerminalClient(transport, reply_timeout_s=timeout_s, start_timeout_s=timeout_s,
                               retries=retries)


def test_exact_frames_for_a_known_setpoint(emulator, channel):
    # s1_b1 = 150 000 Pa = 1500 mbar on terminal channel 1, s2_b3 = 30 000 Pa = 300 mbar on 6.
    # Channels 1-4 = 1500, 0, 0, 0 -> 3D 5D C0 00 00 00 00 A5 (worked out in test_can_codec).
    # Channels 5-8 = 0, 300, 0, 0: A = 0 -> b1 = 0x00; B = 300 = 0x12C -> b2 = 0x01, b3 = 0x2C;
    # sum 0x3E + 0x01 + 0x2C = 0x6B, checksum 0xFF - 0x6B = 0x94 -> 3E 00 01 2C 00 00 00 94.
    mapping = ChannelMap(DEFAULT_CHANNEL_MAP)
    pressures_pa = [150_000.0, 0.0, 0.0, 0.0, 0.0, 30_000.0, 0.0, 0.0]
    with make_client(channel) as client:
        client.start_closed_loop()
        client.set_pressures_mbar(mapping.to_terminal_mbar(pressures_pa))
        assert emulator.requests == [bytes.fromhex("1FE0"),
                                     bytes.fromhex("3D5DC000000000A5"),
                                     bytes.fromhex("3E00012C00000094")]
        assert emulator.setpoints_mbar == [1500, 0, 0, 0, 0, 300, 0, 0]
        assert client.get_pressures_mbar() == [1500, 0, 0, 0, 0, 300, 0, 0]
        assert client.counters.frames_sent == 5
        assert client.counters.frames_received == 5


def test_replies_on_the_wire_are_echoes(emulator, channel):
    sniffer = can.Bus(interface="virtual", channel=channel)
    try:
        with make_client(channel) as client:
            client.start_closed_loop()
            client.set_pressures_mbar([1500, 0, 0, 0, 0, 0, 0, 0])
        seen = []
        while len(seen) < 6 and (msg := sniffer.recv(timeout=5.0)) is not None:
            seen.append((msg.arbitration_id, bytes(msg.data).hex().upper()))
    finally:
        sniffer.shutdown()
    reply = DEFAULT_EMULATOR_REPLY_ID
    assert seen == [(0x601, "1FE0"), (reply, "1FE0"),
                        (0x601, "3D5DC000000000A5"), (reply, "3D5DC000000000A5"),
                        (0x601, "3E000000000000C1"), (reply, "3E000000000000C1")]


def test_first_order_pressure_dynamics_read_back(channel):
    now = [0.0]
    with ValveTerminalEmulator(channel, time_constant_s=0.1, clock=lambda: now[0]), \
            make_client(channel) as client:
        client.start_closed_loop()
        client.set_pressures_mbar([1000, 0, 0, 0, 0, 0, 0, 500])
        now[0] = 0.1  # one time constant: p = sp * (1 - e**-1) = 632.1 / 316.1 mbar
        assert client.get_pressures_mbar() == [632, 0, 0, 0, 0, 0, 0, 316]
        now[0] = 10.0  # 99 time constants: settled to the set-point
        assert client.get_pressures_mbar() == [1000, 0, 0, 0, 0, 0, 0, 500]
        client.vent()
        now[0] = 20.0  # vented (the close waits for the read-back to fall, on this clock)


def test_timeout_is_counted_and_retried(emulator, channel):
    with make_client(channel, timeout_s=DROP_TIMEOUT_S) as client:
        client.start_closed_loop()
        emulator.inject(Fault.DROP, command=Command.GET_PRESSURE)
        assert client.get_pressures_mbar() == [0] * 8
        assert client.counters.timeouts == 1
        assert client.counters.retries == 1
        assert client.counters.failed_requests == 0


def test_retries_are_bounded(emulator, channel):
    with make_client(channel, timeout_s=DROP_TIMEOUT_S, retries=2) as client:
        client.start_closed_loop()
        emulator.inject(Fault.DROP, count=3, command=Command.SET_PRESSURE)
        with pytest.raises(ReplyTimeout, match=r"no reply to set-pressure channels 1-4 \(0x3D\) "
                                               r"within 100 ms after 3 attempt"):
            client.set_pressures_mbar([100] * 8)
        assert client.counters.timeouts == 3
        assert client.counters.retries == 2
        assert client.counters.failed_requests == 1
        # 100 mbar = 0x064 four times: 06 40 64 06 40 64; sum with 0x3D = 401 -> 0x91,
        # checksum 0xFF - 0x91 = 0x6E. Sent three times, the 5-8 frame never.
        assert emulator.requests[1:] == [bytes.fromhex("3D0640640640646E")] * 3


def test_error_reply_is_counted_and_retried(emulator, channel):
    with make_client(channel) as client:
        client.start_closed_loop()
        emulator.inject(Fault.ERROR_REPLY, command=Command.SET_PRESSURE)
        client.set_pressures_mbar([200] * 8)
        assert client.counters.error_replies == 1
        assert client.counters.retries == 1
        assert emulator.setpoints_mbar == [200] * 8


def test_setpoints_refused_while_closed_loop_is_off(emulator, channel):
    with make_client(channel, retries=1) as client:
        with pytest.raises(ErrorReply, match="refused set-pressure channels 1-4"):
            client.set_pressures_mbar([200] * 8)
        assert client.counters.error_replies == 2
        assert client.counters.failed_requests == 1
    assert emulator.setpoints_mbar == [0] * 8


def test_checksum_error_is_counted_and_retried(emulator, channel):
    with make_client(channel) as client:
        client.start_closed_loop()
        emulator.inject(Fault.CORRUPT_CHECKSUM, command=Command.GET_PRESSURE)
        assert client.get_pressures_mbar() == [0] * 8
        assert client.counters.checksum_errors == 1
        assert client.counters.retries == 1


def test_persistent_corruption_fails_with_bad_reply(emulator, channel):
    with make_client(channel, retries=1) as client:
        client.start_closed_loop()
        emulator.inject(Fault.CORRUPT_CHECKSUM, count=2, command=Command.GET_PRESSURE)
        with pytest.raises(BadReply, match="corrupt reply to get-pressure"):
            client.get_pressures_mbar()
        assert client.counters.checksum_errors == 2


def test_late_reply_is_discarded_as_stale(emulator, channel):
    with make_client(channel, timeout_s=DROP_TIMEOUT_S, retries=0) as client:
        client.start_closed_loop()
        client.set_pressures_mbar([300] * 8)
        sent = emulator.replies_sent
        emulator.inject(Fault.DELAY, delay_s=0.5, command=Command.STATUS)
        with pytest.raises(ReplyTimeout):
            client.status()
        wait_until(lambda: emulator.replies_sent == sent + 1, 5.0, "the late status reply to go out")
        client.reply_timeout_s = ANSWERED_TIMEOUT_S
        assert client.get_pressures_mbar() == [300] * 8
        assert client.counters.stale_frames == 1
        assert client.counters.timeouts == 1


def test_status_flags(emulator, channel):
    with make_client(channel) as client:
        assert not client.status().closed_loop_on
        client.start_closed_loop()
        status = client.status()
        assert status.closed_loop_on and status.calibration_valid and status.pressure_in_tolerance


def test_close_vents_then_stops_closed_loop(emulator, channel):
    client = make_client(channel)
    client.start_closed_loop()
    client.set_pressures_mbar([1200, 1100, 1000, 900, 800, 700, 600, 500])
    before = len(emulator.requests)
    client.close()
    # vent = set 0 on both groups (checksum 0xFF - b0), the read-back until it has fallen, then
    # stop closed loop 0x2F, 0xD0
    assert emulator.requests[before:before + 2] == VENT
    assert_ends_with_vent_wait_stop(emulator.requests[before:])
    assert emulator.setpoints_mbar == [0] * 8
    assert not emulator.closed_loop
    assert not client.transport.is_open
    with pytest.raises(TransportError, match="closed"):
        client.get_pressures_mbar()


def test_close_without_closed_loop_sends_nothing(emulator, channel):
    with make_client(channel) as client:
        client.get_pressures_mbar()
    assert len(emulator.requests) == 2


def test_close_attempts_stop_even_when_vent_fails(emulator, channel):
    client = make_client(channel, timeout_s=DROP_TIMEOUT_S, retries=0)
    client.start_closed_loop()
    emulator.inject(Fault.DROP, command=Command.SET_PRESSURE)
    with pytest.raises(ReplyTimeout):
        client.close()
    assert emulator.requests[-1] == bytes.fromhex("2FD0")
    assert not emulator.closed_loop and not client.transport.is_open


def test_reply_id_filter(emulator, channel):
    with make_client(channel, timeout_s=DROP_TIMEOUT_S, retries=0, reply_id=0x582) as client:
        with pytest.raises(ReplyTimeout):
            client.get_pressures_mbar()
    with make_client(channel, reply_id=DEFAULT_EMULATOR_REPLY_ID) as client:
        assert client.get_pressures_mbar() == [0] * 8


def test_concurrent_requests_stay_paired(emulator, channel):
    errors = []
    with make_client(channel) as client:
        client.start_closed_loop()

        def setter():
            try:
                for i in range(40):
                    client.set_pressures_mbar([i * 10] * 8)
            except Exception as exc:  # collected for the assertion below
                errors.append(exc)

        thread = threading.Thread(target=setter)
        thread.start()
        for _ in range(40):
            assert len(client.get_pressures_mbar()) == 8
        thread.join()
        assert errors == []
        assert client.counters.stale_frames == 0


def test_bad_interface_is_a_one_line_error():
    with pytest.raises(TransportError, match="cannot open CAN interface 'no-such-interface'"):
        CanTransport("no-such-interface", "x")


def test_reply_id_equal_to_request_id_is_refused():
    with pytest.raises(TransportError, match="equals the request id"):
        CanTransport("virtual", "x", reply_id=0x601)


@pytest.mark.skipif(not os.path.exists("/sys/class/net/vcan0"),
                    reason="needs a SocketCAN vcan0 interface (no vcan kernel module here)")
def test_socketcan_vcan0_round_trip():
    with ValveTerminalEmulator("vcan0", interface="socketcan", time_constant_s=0.0), \
            ValveTerminalClient(CanTransport("socketcan", "vcan0")) as client:
        client.start_closed_loop()
        client.set_pressures_mbar([100, 200, 300, 400, 500, 600, 700, 800])
        assert client.get_pressures_mbar() == [100, 200, 300, 400, 500, 600, 700, 800]


def test_vent_and_stop_still_stops_the_loop_when_the_vent_is_refused(emulator, channel):
    with make_client(channel, retries=0) as client:
        client.start_closed_loop()
        emulator.inject(Fault.ERROR_REPLY, command=Command.SET_PRESSURE)
        with pytest.raises(ErrorReply):
            client.vent_and_stop()
        assert not emulator.closed_loop


@pytest.fixture
def slow_emulator(channel):
    """A terminal whose valves take 0.2 s: stopping the loop right after the vent would trap
    the air (with the loop off the terminal holds its pressures)."""
    with ValveTerminalEmulator(channel, time_constant_s=0.2) as emu:
        yield emu


def _pressurise(client, emulator):
    client.start_closed_loop()
    client.set_pressures_mbar([1500, 0, 0, 0, 0, 1200, 0, 0])
    wait_until(lambda: emulator.pressures_mbar()[0] > 1400, 10.0, "channel 1 above 1.4 bar")


def test_clean_close_stops_the_loop_only_once_the_air_is_out(slow_emulator, channel):
    client = make_client(channel)
    _pressurise(client, slow_emulator)
    client.close()
    assert not slow_emulator.closed_loop
    assert slow_emulator.setpoints_mbar == [0] * 8
    assert max(slow_emulator.pressures_mbar()) <= DEFAULT_VENTED_BELOW_MBAR + 0.5  # read-back rounds to 1 mbar


def test_vent_and_stop_names_the_pressures_left_when_they_do_not_fall_in_time(slow_emulator, channel):
    with make_client(channel) as client:
        _pressurise(client, slow_emulator)
        with pytest.raises(NotVented, match=r"still above 20 mbar after 0.05 s \(read-back \d+ "):
            client.vent_and_stop(timeout_s=0.05)
        assert not slow_emulator.closed_loop  # the stop is still sent
