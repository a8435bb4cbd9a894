"""The valve-terminal emulator seen from a raw bus: answers like the protocol says, refuses
what it should, injects faults on demand and stops cleanly."""
import math
import threading
import time
import uuid

import can
import pytest

from bha_ros.can.codec import Command
from bha_ros.can.emulator import DEFAULT_EMULATOR_REPLY_ID, Fault, ValveTerminalEmulator
from bha_ros.errors import BhaError

REPLY_WAIT_S = 5.0  # deadline for an expected reply (generous for a loaded machine)
SILENCE_S = 0.3  # how long "no reply" is watched for


@pytest.fixture
def rig():
    channel = f"emu-{uuid.uuid4().hex}"
    with ValveTerminalEmulator(channel, time_constant_s=0.0) as emu:
        bus = can.Bus(interface="virtual", channel=channel)
        try:
            yield emu, bus
        finally:
            bus.shutdown()


def ask(bus, hex_data, wait_s=REPLY_WAIT_S):
    bus.send(can.Message(arbitration_id=0x601, data=bytes.fromhex(hex_data), is_extended_id=False))
    msg = bus.recv(timeout=wait_s)
    if msg is None:
        return None
    assert msg.arbitration_id == DEFAULT_EMULATOR_REPLY_ID
    return bytes(msg.data).hex().upper()


def test_simple_commands_echo(rig):
    emu, bus = rig
    assert ask(bus, "1FE0") == "1FE0"
    assert emu.closed_loop
    assert ask(bus, "EE11") == "EE11"  # reset error: acknowledged
    assert ask(bus, "2FD0") == "2FD0"
    assert not emu.closed_loop


def test_set_refused_until_closed_loop_started(rig):
    emu, bus = rig
    # error reply to 0x3D: 0xFF - 0x3D = 0xC2, checksum 0x3D
    assert ask(bus, "3D5DC000000000A5") == "C23D"
    assert emu.setpoints_mbar == [0] * 8
    ask(bus, "1FE0")
    assert ask(bus, "3D5DC000000000A5") == "3D5DC000000000A5"
    assert emu.setpoints_mbar == [1500, 0, 0, 0, 0, 0, 0, 0]
    # get channels 1-4 returns the reached pressure (time constant 0: reached at once):
    # 4D 5D C0 00 00 00 00, sum 0x4D + 0x5D + 0xC0 = 0x16A -> 0x6A, checksum 0x95
    assert ask(bus, "4D000000000000B2") == "4D5DC00000000095"


def test_corrupt_request_gets_an_error_reply(rig):
    _, bus = rig
    assert ask(bus, "1FE1") == "E01F"  # bad checksum, valid byte 0 -> error reply to 0x1F


def test_garbage_is_ignored(rig):
    _, bus = rig
    assert ask(bus, "0FF0", wait_s=SILENCE_S) is None  # 0x0 is no command: no reply


def test_status_reply_layout(rig):
    _, bus = rig
    # [0x5F, status, checksum]; loop off, calibration valid (0x02), in tolerance (0x04) -> 0x06,
    # checksum 0xFF - 0x5F - 0x06 = 0x9A
    assert ask(bus, "5FA0") == "5F069A"
    ask(bus, "1FE0")
    assert ask(bus, "5FA0") == "5F0799"  # + closed loop on (0x01)


def test_faults_apply_in_order_then_clear(rig):
    emu, bus = rig
    emu.inject(Fault.DROP)
    emu.inject(Fault.CORRUPT_CHECKSUM)
    emu.inject(Fault.ERROR_REPLY)
    assert ask(bus, "1FE0", wait_s=SILENCE_S) is None
    assert ask(bus, "1FE0") == "1FE1"  # checksum byte + 1
    assert ask(bus, "1FE0") == "E01F"
    assert ask(bus, "1FE0") == "1FE0"


def test_delay_fault_sends_late_without_blocking(rig):
    emu, bus = rig
    emu.inject(Fault.DELAY, delay_s=0.4, command=Command.START_CLOSED_LOOP)
    start = time.monotonic()
    bus.send(can.Message(arbitration_id=0x601, data=bytes.fromhex("1FE0"), is_extended_id=False))
    # a request sent meanwhile is answered first: the delay does not stall the emulator
    assert ask(bus, "EE11") == "EE11"
    late = bus.recv(timeout=REPLY_WAIT_S)
    assert bytes(late.data).hex().upper() == "1FE0"
    assert time.monotonic() - start >= 0.4


def test_bad_fault_arguments():
    emu = ValveTerminalEmulator("unused")
    with pytest.raises(BhaError, match="delay_s > 0"):
        emu.inject(Fault.DELAY)
    with pytest.raises(BhaError, match="count 0"):
        emu.inject(Fault.DROP, count=0)


def test_stop_joins_the_thread():
    channel = f"emu-{uuid.uuid4().hex}"
    emu = ValveTerminalEmulator(channel).start()
    name = f"vema-emulator-{channel}"
    assert any(t.name == name for t in threading.enumerate())
    emu.stop()
    emu.stop()  # idempotent
    assert not any(t.name == name for t in threading.enumerate())


def test_channels_five_to_eight_lag_like_the_others():
    # Rotation (7) and gripper (8) ride in the 5-8 group frame and follow their set-point with
    # the same first-order lag as every channel.
    from bha_ros.can.codec import ChannelCode, encode_group_set, encode_simple

    clock = [0.0]
    channel = f"emu-{uuid.uuid4().hex}"
    with ValveTerminalEmulator(channel, time_constant_s=0.1, clock=lambda: clock[0]) as emu:
        bus = can.Bus(interface="virtual", channel=channel)
        try:
            assert ask(bus, encode_simple(Command.START_CLOSED_LOOP, ChannelCode.ALL).hex()) == "1FE0"
            frame = encode_group_set(ChannelCode.CHANNELS_5_8, [0, 0, 1000, 400])
            assert ask(bus, frame.hex()) == frame.hex().upper()
            assert emu.setpoints_mbar == [0, 0, 0, 0, 0, 0, 1000, 400]
            clock[0] = 0.1  # one time constant: 1 - 1/e of the way
            pressures = emu.pressures_mbar()
            assert pressures[6] == pytest.approx(1000 * (1 - math.exp(-1)))
            assert pressures[7] == pytest.approx(400 * (1 - math.exp(-1)))
            assert pressures[:6] == [0.0] * 6
        finally:
            bus.shutdown()
