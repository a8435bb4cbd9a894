"""Valve-terminal codec: known-answer frames worked out by hand from the protocol description,
an independent bit-field oracle, and property-based round trips."""
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bha_ros.can import codec
from bha_ros.can.codec import ChannelCode, ChecksumError, CodecError, Command

# Same examples on every run (no flaky draws), no per-example deadline on a loaded machine.
PROPERTY = settings(derandomize=True, database=None, deadline=None)

mbar = st.integers(min_value=-2047, max_value=2047)
four_mbar = st.lists(mbar, min_size=4, max_size=4)
eight_mbar = st.lists(mbar, min_size=8, max_size=8)
SIMPLE_COMMANDS = [c for c in Command if c not in (Command.SET_PRESSURE, Command.GET_PRESSURE)]


def oracle_unpack(six: bytes) -> list[int]:
    """Independent reading of bytes 1..6: each 3-byte half is a 24-bit big-endian word made of
    two 12-bit sign-magnitude fields (sign = bit 11, magnitude = bits 10..0). This is the same
    layout as the byte-by-byte description (A: b1 sign 0x80 + bits 10..4, b2 high nibble bits
    3..0; B: b2 low nibble sign 0x08 + bits 10..8, b3 bits 7..0), seen as one word."""
    out = []
    for half in (six[0:3], six[3:6]):
        word = int.from_bytes(half, "big")
        for field in (word >> 12, word & 0xFFF):
            magnitude = field & 0x7FF
            out.append(-magnitude if field & 0x800 else magnitude)
    return out


def oracle_pack(values: list[int]) -> bytes:
    out = b""
    for a, b in (values[0:2], values[2:4]):
        fields = [(0x800 if v < 0 else 0) | abs(v) for v in (a, b)]
        out += ((fields[0] << 12) | fields[1]).to_bytes(3, "big")
    return out


# --- known answers (hand-computed; the arithmetic is in each comment) -----------------------

def test_simple_frames_known_answers():
    # start closed loop, all channels: b0 = 0x1 << 4 | 0xF = 0x1F; b1 = 0xFF - 0x1F = 0xE0
    assert codec.encode_simple(Command.START_CLOSED_LOOP, ChannelCode.ALL) == bytes.fromhex("1FE0")
    # stop closed loop, all: 0x2F, 0xFF - 0x2F = 0xD0
    assert codec.encode_simple(Command.STOP_CLOSED_LOOP, ChannelCode.ALL) == bytes.fromhex("2FD0")
    # status of channel 3: 0x53, 0xFF - 0x53 = 0xAC
    assert codec.encode_simple(Command.STATUS, ChannelCode.CH3) == bytes.fromhex("53AC")
    # reset error, channels 5-8: 0xEE, 0x11
    assert codec.encode_simple(Command.RESET_ERROR, ChannelCode.CHANNELS_5_8) == bytes.fromhex("EE11")


def test_group_set_known_answer_1500_mbar_on_channel_1():
    # 1500 = 0x5DC: b1 = 0x5DC >> 4 = 0x5D (positive: no 0x80); b2 high nibble = 0xC, B = 0 ->
    # b2 = 0xC0; b3..b6 = 0. Sum 0x3D + 0x5D + 0xC0 = 0x15A -> 0x5A; b7 = 0xFF - 0x5A = 0xA5.
    frame = codec.encode_group_set(ChannelCode.CHANNELS_1_4, [1500, 0, 0, 0])
    assert frame == bytes.fromhex("3D5DC000000000A5")


def test_group_set_known_answer_signs_and_extremes():
    # Channels 5-8 = -1, 2047, -2047, 100.
    # A = -1: b1 = 0x80 | (1 >> 4) = 0x80; b2 high = 1. B = 2047 = 0x7FF: b2 low = 0x7 -> b2 = 0x17;
    # b3 = 0xFF. C = -2047: b4 = 0x80 | 0x7F = 0xFF; b5 high = 0xF. D = 100 = 0x064: b5 low = 0 ->
    # b5 = 0xF0; b6 = 0x64. Sum 62+128+23+255+255+240+100 = 1063 = 0x427 -> 0x27; b7 = 0xD8.
    frame = codec.encode_group_set(ChannelCode.CHANNELS_5_8, [-1, 2047, -2047, 100])
    assert frame == bytes.fromhex("3E8017FFFFF064D8")


def test_group_set_known_answer_nibble_boundaries():
    # 1, 16, 256, -300 on channels 1-4.
    # A = 1: b1 = 0x00, b2 high = 0x1. B = 16 = 0x010: b2 low = 0 -> b2 = 0x10; b3 = 0x10.
    # C = 256 = 0x100: b4 = 0x10, b5 high = 0. D = -300, 300 = 0x12C: b5 low = 0x8 | 0x1 = 0x9;
    # b6 = 0x2C. Sum 0x3D+0x10+0x10+0x10+0x09+0x2C = 0xA2; b7 = 0xFF - 0xA2 = 0x5D.
    frame = codec.encode_group_set(ChannelCode.CHANNELS_1_4, [1, 16, 256, -300])
    assert frame == bytes.fromhex("3D00101010092C5D")
    assert codec.decode_request(frame).values_mbar == (1, 16, 256, -300)


def test_group_get_known_answers():
    # value bytes zero: b7 = 0xFF - b0
    assert codec.encode_get_pressures() == (bytes.fromhex("4D000000000000B2"),
                                            bytes.fromhex("4E000000000000B1"))


def test_error_reply_known_answer():
    # error reply to 0x3D: b0 = 0xFF - 0x3D = 0xC2, then the checksum 0xFF - 0xC2 = 0x3D
    assert codec.encode_error_reply(0x3D) == bytes.fromhex("C23D")
    reply = codec.decode_reply(0x3D, bytes.fromhex("C23D"))
    assert reply.is_error and reply.command is Command.SET_PRESSURE


def test_decode_known_request():
    request = codec.decode_request(bytes.fromhex("3E8017FFFFF064D8"))
    assert (request.command, request.channel) == (Command.SET_PRESSURE, ChannelCode.CHANNELS_5_8)
    assert request.values_mbar == (-1, 2047, -2047, 100)


# --- errors ----------------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [2048, -2048, 10_000])
def test_out_of_range_values_refused_not_clamped(bad):
    with pytest.raises(CodecError, match=rf"{bad} mbar is outside the wire range"):
        codec.encode_group_set(ChannelCode.CHANNELS_1_4, [0, bad, 0, 0])


@pytest.mark.parametrize("bad", [1.5, 100.0, True, "5", None])
def test_non_integer_values_refused(bad):
    with pytest.raises(CodecError, match="must be an integer number of mbar"):
        codec.encode_group_set(ChannelCode.CHANNELS_1_4, [0, 0, bad, 0])


def test_set_pressures_names_the_terminal_channel():
    with pytest.raises(CodecError, match="terminal channel 7 = 3000 mbar"):
        codec.encode_set_pressures([0, 0, 0, 0, 0, 0, 3000, 0])
    with pytest.raises(CodecError, match="needs 8 values"):
        codec.encode_set_pressures([0] * 7)


def test_pressure_commands_need_a_group_code():
    with pytest.raises(CodecError, match="no documented frame format"):
        codec.encode_group_set(ChannelCode.CH1, [0, 0, 0, 0])
    with pytest.raises(CodecError, match="group frame"):
        codec.encode_simple(Command.GET_PRESSURE, ChannelCode.CHANNELS_1_4)


@pytest.mark.parametrize("hex_frame, message", [
    ("", "no data bytes"),
    ("0FF0", "0x0 is not a command code"),
    ("F00F", "0xF is not a command code"),
    ("1AE5", "0xA is not a channel code"),
    ("1FE000", "3 bytes; a start-closed-loop request has 2"),
    ("3D00C2", "3 bytes; a set-pressure request has 8"),
    ("1FE1", "sum to 0x00"),
    ("3D5DC000000000A4", "sum to 0xFE"),
])
def test_corrupt_requests_say_what_is_wrong(hex_frame, message):
    with pytest.raises(CodecError, match=message):
        codec.decode_request(bytes.fromhex(hex_frame))


def test_checksum_failure_has_its_own_type():
    with pytest.raises(ChecksumError):
        codec.decode_request(bytes.fromhex("2FD1"))


def test_reply_to_another_request_is_refused():
    with pytest.raises(CodecError, match="answers neither request 0x4D"):
        codec.decode_reply(0x4D, bytes.fromhex("1FE0"))


def test_group_get_reply_of_odd_length_is_refused():
    with pytest.raises(CodecError, match="4 bytes; a get-pressure channels 1-4 reply has 8"):
        codec.decode_reply(0x4D, codec.with_checksum(bytes([0x4D, 0, 0])))


def test_status_layout_rejects_overlapping_bits():
    with pytest.raises(CodecError, match="distinct"):
        codec.StatusLayout(1, 1, 4)
    with pytest.raises(CodecError, match="single bit"):
        codec.StatusLayout(3, 8, 4)


# --- properties ------------------------------------------------------------------------------

@PROPERTY
@given(four_mbar)
def test_pack_matches_independent_oracle(values):
    assert codec.pack_mbar(values) == oracle_pack(values)


@PROPERTY
@given(st.binary(min_size=6, max_size=6))
def test_unpack_matches_independent_oracle(six):
    assert list(codec.unpack_mbar(six)) == oracle_unpack(six)


@PROPERTY
@given(eight_mbar)
def test_set_pressures_round_trip(values):
    decoded = []
    for frame, group in zip(codec.encode_set_pressures(values), codec.GROUPS):
        assert len(frame) == 8 and sum(frame) % 256 == 0xFF
        request = codec.decode_request(frame)
        assert request.command is Command.SET_PRESSURE and request.channel is group
        decoded.extend(request.values_mbar)
    assert decoded == values


@PROPERTY
@given(st.sampled_from(codec.GROUPS), st.sampled_from([0x3, 0x4]), st.binary(min_size=6, max_size=6))
def test_group_frames_reencode_identically(group, command, six):
    # Any checksummed group frame without a "negative zero" field re-encodes byte for byte.
    assume(all(f != 0x800 for f in _fields(six)))
    frame = bytes([command << 4 | group]) + six
    frame += bytes([(0xFF - sum(frame)) % 256])
    request = codec.decode_request(frame)
    if request.command is Command.SET_PRESSURE:
        assert codec.encode_group_set(group, request.values_mbar) == frame
    else:
        assert codec.encode_reply(frame[0], values_mbar=request.values_mbar) == frame


def _fields(six: bytes) -> list[int]:
    words = [int.from_bytes(six[0:3], "big"), int.from_bytes(six[3:6], "big")]
    return [f for w in words for f in (w >> 12, w & 0xFFF)]


@PROPERTY
@given(eight_mbar, st.integers(0, 7), st.integers(0, 7))
def test_any_single_bit_flip_is_detected(values, byte_index, bit):
    # A flip changes the byte sum by +-2**bit, never 0 mod 256, so no corrupted frame passes.
    frame = bytearray(codec.encode_set_pressures(values)[0])
    frame[byte_index] ^= 1 << bit
    expected = ChecksumError if byte_index > 0 else CodecError
    with pytest.raises(expected):
        codec.decode_request(bytes(frame))


@PROPERTY
@given(st.sampled_from(SIMPLE_COMMANDS), st.sampled_from(list(ChannelCode)))
def test_simple_frames_round_trip(command, channel):
    frame = codec.encode_simple(command, channel)
    assert frame == bytes([command << 4 | channel, 0xFF - (command << 4 | channel)])
    request = codec.decode_request(frame)
    assert (request.command, request.channel, request.values_mbar) == (command, channel, None)


@PROPERTY
@given(st.sampled_from(list(Command)), st.sampled_from(list(ChannelCode)),
       st.binary(max_size=6))
def test_replies_and_error_replies_round_trip(command, channel, payload):
    # Pressure echoes are 2 or 8 bytes (payload 0 or 6); other lengths are refused (tested above).
    assume(command not in (Command.SET_PRESSURE, Command.GET_PRESSURE) or len(payload) in (0, 6))
    b0 = command << 4 | channel
    echo = codec.decode_reply(b0, codec.encode_reply(b0, payload=payload))
    error = codec.decode_reply(b0, codec.encode_error_reply(b0, payload))
    assert not echo.is_error and error.is_error
    assert echo.payload == payload and error.payload == payload


@PROPERTY
@given(st.sampled_from(codec.GROUPS), four_mbar)
def test_get_reply_values_round_trip(group, values):
    b0 = Command.GET_PRESSURE << 4 | group
    assert codec.decode_reply(b0, codec.encode_reply(b0, values_mbar=values)).values_mbar == tuple(values)


@PROPERTY
@given(st.booleans(), st.booleans(), st.booleans(),
       st.permutations([1, 2, 4, 8, 16, 32, 64, 128]))
def test_status_bits_round_trip(loop_on, calibrated, in_tolerance, bits):
    layout = codec.StatusLayout(*bits[:3])
    status = codec.TerminalStatus(loop_on, calibrated, in_tolerance)
    assert layout.decode(layout.encode(status)) == status
