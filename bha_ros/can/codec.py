"""Pure encoding and decoding of the Festo valve terminal ("VEMA") CAN payloads.

Byte 0 of every frame is a command in the high nibble and a channel code in the low nibble.
The last byte of every frame is a checksum chosen so that all bytes sum to 0xFF (mod 256);
a two-byte "simple" frame ``[b0, 0xFF - b0]`` is the shortest case of that rule.

Group pressure frames (set or get of terminal channels 1-4 or 5-8) are eight bytes: byte 0,
four 12-bit sign-magnitude values in mbar packed into bytes 1..6, and the checksum in byte 7.
Replies echo the request's byte 0; an error reply carries ``0xFF - b0`` in byte 0 instead.

Formats the hardware reference does not give are refused rather than guessed: a single-channel
or all-channel set/get pressure frame, and the status bit positions (see `StatusLayout`).
Every function here works on bytes; nothing touches a bus.
"""
from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum

from bha_ros.errors import BhaError

MAX_MBAR = 2047  # 11 magnitude bits
TERMINAL_CHANNELS = 8
SIMPLE_FRAME_LENGTH = 2
GROUP_FRAME_LENGTH = 8
_SIGN_A = 0x80  # sign of the first value of a pair, in its first byte
_SIGN_B = 0x08  # sign of the second value of a pair, in the shared middle byte


class CodecError(BhaError):
    """A value cannot be encoded, or a frame is not a valid valve-terminal frame."""


class ChecksumError(CodecError):
    """A frame's bytes do not sum to 0xFF (mod 256)."""


class Command(IntEnum):
    """Command codes (high nibble of byte 0)."""

    START_CLOSED_LOOP = 0x1
    STOP_CLOSED_LOOP = 0x2
    SET_PRESSURE = 0x3
    GET_PRESSURE = 0x4
    STATUS = 0x5
    ERROR = 0x6
    PRESSURISE = 0x7
    EXHAUST = 0x8
    CLOSE_VALVE = 0x9
    SET_DIGITAL_OUTPUT = 0xA
    RESET_DIGITAL_OUTPUT = 0xB
    # The reference lists 0xC and 0xD both as "calibration" without telling them apart.
    CALIBRATION_C = 0xC
    CALIBRATION_D = 0xD
    RESET_ERROR = 0xE

    @property
    def label(self) -> str:
        """Lower-case, dash-separated name, as the CLI prints it (e.g. ``set-pressure``)."""
        return self.name.lower().replace("_", "-")


class ChannelCode(IntEnum):
    """Channel codes (low nibble of byte 0): one terminal channel, a group, or all."""

    CH1 = 0x1
    CH2 = 0x2
    CH3 = 0x3
    CH4 = 0x4
    CH5 = 0x5
    CH6 = 0x6
    CH7 = 0x7
    CH8 = 0x8
    CHANNELS_1_4 = 0xD
    CHANNELS_5_8 = 0xE
    ALL = 0xF

    @property
    def channels(self) -> tuple[int, ...]:
        """Terminal channels (1..8) this code addresses."""
        if self <= ChannelCode.CH8:
            return (int(self),)
        if self is ChannelCode.CHANNELS_1_4:
            return (1, 2, 3, 4)
        if self is ChannelCode.CHANNELS_5_8:
            return (5, 6, 7, 8)
        return tuple(range(1, TERMINAL_CHANNELS + 1))

    @property
    def label(self) -> str:
        """Human-readable channel range, e.g. ``channels 1-4`` or ``channel 3``."""
        chans = self.channels
        return f"channel {chans[0]}" if len(chans) == 1 else f"channels {chans[0]}-{chans[-1]}"


GROUPS: tuple[ChannelCode, ChannelCode] = (ChannelCode.CHANNELS_1_4, ChannelCode.CHANNELS_5_8)
_PRESSURE_COMMANDS = (Command.SET_PRESSURE, Command.GET_PRESSURE)


def command_byte(command: Command, channel: ChannelCode) -> int:
    """Byte 0 of a request: command in the high nibble, channel code in the low nibble."""
    return (int(Command(command)) << 4) | int(ChannelCode(channel))


def split_command_byte(b0: int) -> tuple[Command, ChannelCode]:
    """Split byte 0 into its command and channel code.

    Raises:
        CodecError: either nibble is not a code the terminal knows.
    """
    high, low = b0 >> 4, b0 & 0x0F
    try:
        command = Command(high)
    except ValueError:
        raise CodecError(f"byte 0 = 0x{b0:02X}: 0x{high:X} is not a command code "
                         f"(known: 0x1..0xE)") from None
    try:
        channel = ChannelCode(low)
    except ValueError:
        raise CodecError(f"byte 0 = 0x{b0:02X}: 0x{low:X} is not a channel code "
                         f"(known: 0x1..0x8, 0xD, 0xE, 0xF)") from None
    return command, channel


def checksum(body: bytes) -> int:
    """The byte that makes ``body`` plus itself sum to 0xFF (mod 256)."""
    return (0xFF - sum(body)) & 0xFF


def with_checksum(body: bytes) -> bytes:
    """``body`` followed by its checksum byte."""
    return bytes(body) + bytes([checksum(body)])


def verify_checksum(frame: bytes) -> None:
    """Raise `ChecksumError` unless all bytes of ``frame`` sum to 0xFF (mod 256)."""
    total = sum(frame) & 0xFF
    if total != 0xFF:
        raise ChecksumError(f"frame {frame.hex().upper()}: bytes sum to 0x{total:02X} "
                            f"(mod 256), a valid frame sums to 0xFF")


def _check_mbar(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise CodecError(f"{what} = {value!r} ({type(value).__name__}): "
                         f"must be an integer number of mbar")
    v = int(value)
    if not -MAX_MBAR <= v <= MAX_MBAR:
        raise CodecError(f"{what} = {v} mbar is outside the wire range "
                         f"-{MAX_MBAR}..{MAX_MBAR} mbar")
    return v


def pack_mbar(values: Sequence[int]) -> bytes:
    """Pack four pressures (integer mbar, -2047..2047) into the six bytes 1..6 of a group frame.

    Each pair of values (A, B) takes three bytes: A's sign (0x80) and magnitude bits 10..4 in
    the first, A's bits 3..0 in the high nibble and B's sign (0x08) and bits 10..8 in the low
    nibble of the second, and B's bits 7..0 in the third.

    Raises:
        CodecError: not four values, a value out of range, or a value that is not an integer.
    """
    if len(values) != 4:
        raise CodecError(f"a group frame carries 4 pressure values, got {len(values)}")
    checked = [_check_mbar(v, f"pressure value {i + 1}") for i, v in enumerate(values)]
    out = bytearray()
    for a, b in (checked[0:2], checked[2:4]):
        mag_a, mag_b = abs(a), abs(b)
        out.append((_SIGN_A if a < 0 else 0) | (mag_a >> 4))
        out.append(((mag_a & 0x0F) << 4) | (_SIGN_B if b < 0 else 0) | (mag_b >> 8))
        out.append(mag_b & 0xFF)
    return bytes(out)


def unpack_mbar(data: bytes) -> tuple[int, int, int, int]:
    """Inverse of `pack_mbar` for bytes 1..6 of a group frame. A negative zero decodes as 0."""
    if len(data) != 6:
        raise CodecError(f"packed pressures take 6 bytes, got {len(data)}")
    values: list[int] = []
    for first, middle, last in (data[0:3], data[3:6]):
        mag_a = ((first & 0x7F) << 4) | (middle >> 4)
        mag_b = ((middle & 0x07) << 8) | last
        values.append(-mag_a if first & _SIGN_A else mag_a)
        values.append(-mag_b if middle & _SIGN_B else mag_b)
    return values[0], values[1], values[2], values[3]


def _require_group(command: Command, channel: ChannelCode) -> None:
    if channel not in GROUPS:
        raise CodecError(f"{command.label} for {channel.label} (code 0x{int(channel):X}) has no "
                         f"documented frame format; use channels 1-4 (0xD) or 5-8 (0xE)")


def encode_simple(command: Command, channel: ChannelCode = ChannelCode.ALL) -> bytes:
    """Two-byte request ``[b0, 0xFF - b0]`` for every command except set/get pressure.

    Raises:
        CodecError: the command is set or get pressure (those use group frames).
    """
    command, channel = Command(command), ChannelCode(channel)
    if command in _PRESSURE_COMMANDS:
        raise CodecError(f"{command.label} uses a group frame (channels 1-4 or 5-8), "
                         f"not a simple frame")
    return with_checksum(bytes([command_byte(command, channel)]))


def encode_group_set(channel: ChannelCode, values_mbar: Sequence[int]) -> bytes:
    """Eight-byte set-pressure request for terminal channels 1-4 or 5-8 (values in mbar)."""
    channel = ChannelCode(channel)
    _require_group(Command.SET_PRESSURE, channel)
    body = bytes([command_byte(Command.SET_PRESSURE, channel)]) + pack_mbar(values_mbar)
    return with_checksum(body)


def encode_group_get(channel: ChannelCode) -> bytes:
    """Eight-byte get-pressure request for terminal channels 1-4 or 5-8 (value bytes zero)."""
    channel = ChannelCode(channel)
    _require_group(Command.GET_PRESSURE, channel)
    body = bytes([command_byte(Command.GET_PRESSURE, channel)]) + bytes(6)
    return with_checksum(body)


def encode_set_pressures(values_mbar: Sequence[int]) -> tuple[bytes, bytes]:
    """The two group set frames for terminal channels 1..8 (mbar, in terminal order)."""
    if len(values_mbar) != TERMINAL_CHANNELS:
        raise CodecError(f"set pressure needs {TERMINAL_CHANNELS} values (terminal channels "
                         f"1..8), got {len(values_mbar)}")
    checked = [_check_mbar(v, f"terminal channel {i + 1}") for i, v in enumerate(values_mbar)]
    return (encode_group_set(ChannelCode.CHANNELS_1_4, checked[:4]),
            encode_group_set(ChannelCode.CHANNELS_5_8, checked[4:]))


def encode_get_pressures() -> tuple[bytes, bytes]:
    """The two group get frames (channels 1-4, then 5-8)."""
    return encode_group_get(ChannelCode.CHANNELS_1_4), encode_group_get(ChannelCode.CHANNELS_5_8)


@dataclass(frozen=True)
class Request:
    """A decoded host-to-terminal request.

    Attributes:
        command, channel: the two nibbles of byte 0.
        values_mbar: the four pressures of a group set frame (zeros for a group get), else None.
    """

    command: Command
    channel: ChannelCode
    values_mbar: tuple[int, ...] | None = None

    @property
    def byte0(self) -> int:
        return command_byte(self.command, self.channel)

    def describe(self, labels: Mapping[int, str] | None = None) -> str:
        """One line: command, channels and values, e.g. ``set-pressure channels 1-4: ...``;
        ``labels`` names terminal channels (1..8) in the values (``ch7/rotation=300``)."""
        text = f"{self.command.label} {self.channel.label} (0x{self.byte0:02X})"
        if self.values_mbar is not None and self.command is Command.SET_PRESSURE:
            text += ": " + _describe_values(self.channel, self.values_mbar, labels)
        return text


def _describe_values(channel: ChannelCode, values: Sequence[int], labels: Mapping[int, str] | None) -> str:
    labels = labels or {}
    return " ".join(f"ch{c}/{labels[c]}={v}" if c in labels else f"ch{c}={v}"
                    for c, v in zip(channel.channels, values)) + " mbar"


def _frame_error(frame: bytes, what: str) -> CodecError:
    return CodecError(f"frame {frame.hex().upper() or '(empty)'}: {what}")


def decode_request(frame: bytes) -> Request:
    """Decode a request frame (as sent to id 0x601).

    Raises:
        CodecError: empty, wrong length for its command, unknown codes, or a group set/get
            pressure frame for a channel code other than 1-4 / 5-8.
        ChecksumError: the bytes do not sum to 0xFF.
    """
    frame = bytes(frame)
    if not frame:
        raise _frame_error(frame, "no data bytes")
    command, channel = split_command_byte(frame[0])
    if command in _PRESSURE_COMMANDS:
        _require_group(command, channel)
        expected = GROUP_FRAME_LENGTH
    else:
        expected = SIMPLE_FRAME_LENGTH
    if len(frame) != expected:
        raise _frame_error(frame, f"{len(frame)} bytes; a {command.label} request has {expected}")
    verify_checksum(frame)
    values = unpack_mbar(frame[1:7]) if expected == GROUP_FRAME_LENGTH else None
    return Request(command, channel, values)


@dataclass(frozen=True)
class Reply:
    """A decoded terminal-to-host reply to a known request.

    Attributes:
        request_byte: byte 0 of the request this answers.
        is_error: byte 0 was ``0xFF - request_byte`` (the terminal refused the request).
        payload: bytes between byte 0 and the checksum (empty for a two-byte reply).
        values_mbar: the four pressures of an eight-byte echo of a group set/get, else None.
    """

    request_byte: int
    is_error: bool
    payload: bytes = b""
    values_mbar: tuple[int, ...] | None = None

    @property
    def command(self) -> Command:
        return split_command_byte(self.request_byte)[0]

    @property
    def channel(self) -> ChannelCode:
        return split_command_byte(self.request_byte)[1]

    def describe(self, labels: Mapping[int, str] | None = None) -> str:
        """One line, e.g. ``error reply to set-pressure channels 1-4 (0x3D)``; ``labels`` as
        for `Request.describe`."""
        command, channel = split_command_byte(self.request_byte)
        kind = "error reply to" if self.is_error else "reply to"
        text = f"{kind} {command.label} {channel.label} (0x{self.request_byte:02X})"
        if self.values_mbar is not None:
            text += ": " + _describe_values(channel, self.values_mbar, labels)
        elif self.payload:
            text += f", payload {self.payload.hex().upper()}"
        return text


def decode_reply(request_byte: int, frame: bytes) -> Reply:
    """Decode ``frame`` as the terminal's answer to the request whose byte 0 is ``request_byte``.

    Raises:
        CodecError: the frame is empty, longer than 8 bytes, answers a different request, or
            is a group pressure echo that is neither 2 nor 8 bytes.
        ChecksumError: the bytes do not sum to 0xFF.
    """
    frame = bytes(frame)
    command, channel = split_command_byte(request_byte)
    if not frame:
        raise _frame_error(frame, "no data bytes")
    if len(frame) > GROUP_FRAME_LENGTH:
        raise _frame_error(frame, f"{len(frame)} bytes; a classic CAN frame has at most 8")
    error_byte = 0xFF - request_byte
    if frame[0] not in (request_byte, error_byte):
        raise _frame_error(frame, f"byte 0 = 0x{frame[0]:02X} answers neither request "
                                  f"0x{request_byte:02X} (echo) nor is its error reply "
                                  f"(0x{error_byte:02X})")
    if len(frame) == 1:
        raise _frame_error(frame, "1 byte; a reply has at least byte 0 and a checksum")
    verify_checksum(frame)
    is_error = frame[0] == error_byte
    payload = frame[1:-1]
    values = None
    if not is_error and command in _PRESSURE_COMMANDS:
        if len(frame) == GROUP_FRAME_LENGTH:
            values = unpack_mbar(payload)
        elif len(frame) != SIMPLE_FRAME_LENGTH:
            raise _frame_error(frame, f"{len(frame)} bytes; a {command.label} {channel.label} "
                                      f"reply has 8 (or 2 without values)")
    return Reply(request_byte, is_error, payload, values)


def encode_reply(request_byte: int, *, values_mbar: Sequence[int] | None = None,
                 payload: bytes = b"") -> bytes:
    """An echo reply to ``request_byte``: values for a group set/get, or a raw payload."""
    split_command_byte(request_byte)
    if values_mbar is not None:
        payload = pack_mbar(values_mbar)
    if len(payload) > GROUP_FRAME_LENGTH - 2:
        raise CodecError(f"reply payload of {len(payload)} bytes does not fit a CAN frame "
                         f"(at most {GROUP_FRAME_LENGTH - 2})")
    return with_checksum(bytes([request_byte]) + bytes(payload))


def encode_error_reply(request_byte: int, payload: bytes = b"") -> bytes:
    """An error reply to ``request_byte``: byte 0 is ``0xFF - request_byte``."""
    split_command_byte(request_byte)
    if len(payload) > GROUP_FRAME_LENGTH - 2:
        raise CodecError(f"error payload of {len(payload)} bytes does not fit a CAN frame")
    return with_checksum(bytes([0xFF - request_byte]) + bytes(payload))


@dataclass(frozen=True)
class TerminalStatus:
    """Decoded status flags of the terminal (or of one channel)."""

    closed_loop_on: bool
    calibration_valid: bool
    pressure_in_tolerance: bool


@dataclass(frozen=True)
class StatusLayout:
    """Bit masks of the status flags in the status byte.

    The reference names the flags but not their bit positions: the defaults (bits 0, 1, 2)
    are this project's assumption, used by the emulator; set the real ones in config/can.yaml
    once read off a terminal.
    """

    closed_loop_on: int = 0x01
    calibration_valid: int = 0x02
    pressure_in_tolerance: int = 0x04

    def __post_init__(self) -> None:
        masks = (self.closed_loop_on, self.calibration_valid, self.pressure_in_tolerance)
        for mask in masks:
            if mask not in (1, 2, 4, 8, 16, 32, 64, 128):
                raise CodecError(f"status bit mask 0x{mask:X} must be a single bit of one byte")
        if len(set(masks)) != len(masks):
            raise CodecError("status bit masks must be distinct bits")

    def decode(self, status_byte: int) -> TerminalStatus:
        return TerminalStatus(bool(status_byte & self.closed_loop_on),
                              bool(status_byte & self.calibration_valid),
                              bool(status_byte & self.pressure_in_tolerance))

    def encode(self, status: TerminalStatus) -> int:
        return ((self.closed_loop_on if status.closed_loop_on else 0)
                | (self.calibration_valid if status.calibration_valid else 0)
                | (self.pressure_in_tolerance if status.pressure_in_tolerance else 0))


def status_byte_of(reply: Reply) -> int:
    """The status byte of an echo reply to a status request (assumed layout: ``[b0, S, cs]``).

    Raises:
        CodecError: the reply is an error, not a status reply, or carries no status byte.
    """
    if reply.command is not Command.STATUS:
        raise CodecError(f"{reply.describe()} is not a status reply")
    if reply.is_error:
        raise CodecError(f"{reply.describe()}: the terminal refused the status request")
    if len(reply.payload) != 1:
        raise CodecError(f"{reply.describe()}: a status reply carries 1 status byte, "
                         f"got {len(reply.payload)}")
    return reply.payload[0]
