"""Valve-terminal frames as text and bus traffic described frame by frame (candump style
``ID#HEX``, e.g. ``601#1FE0``): what `bha can decode` and `bha can monitor` print."""
from __future__ import annotations

import time
from typing import TextIO

import can

from bha_ros.can.channel_map import ChannelMap
from bha_ros.can.codec import CodecError, decode_reply, decode_request
from bha_ros.can.settings import DEFAULT_REQUEST_ID, MAX_STANDARD_ID
from bha_ros.errors import BhaError

_RECV_POLL_S = 0.2  # how often the monitor loop looks at its stop conditions


def format_frame(arbitration_id: int, data: bytes) -> str:
    """Candump style ``ID#HEX``: three hex digits of id, upper-case data bytes."""
    return f"{arbitration_id:03X}#{bytes(data).hex().upper()}"


def parse_frame(text: str) -> tuple[int, bytes]:
    """Parse ``ID#HEX`` (standard id, up to 8 data bytes, optional '.' between bytes).

    Raises:
        BhaError: naming what is wrong with ``text``.
    """
    ident, sep, payload = text.strip().partition("#")
    if not sep:
        raise BhaError(f"frame {text!r}: expected ID#HEX, e.g. 601#1FE0")
    if len(ident) > 3:
        raise BhaError(f"frame {text!r}: id {ident!r} is not a standard 11-bit id (1-3 hex "
                       f"digits); the valve terminal uses standard ids")
    try:
        arbitration_id = int(ident, 16)
    except ValueError:
        raise BhaError(f"frame {text!r}: id {ident!r} is not hexadecimal") from None
    if arbitration_id > MAX_STANDARD_ID:
        raise BhaError(f"frame {text!r}: id 0x{arbitration_id:X} above 0x7FF")
    digits = payload.replace(".", "")
    if digits.upper().startswith("R"):
        raise BhaError(f"frame {text!r}: remote frames carry no data to decode")
    if len(digits) % 2:
        raise BhaError(f"frame {text!r}: data {payload!r} has an odd number of hex digits")
    try:
        data = bytes.fromhex(digits)
    except ValueError:
        raise BhaError(f"frame {text!r}: data {payload!r} is not hexadecimal bytes") from None
    if len(data) > 8:
        raise BhaError(f"frame {text!r}: {len(data)} data bytes; a CAN frame has at most 8")
    return arbitration_id, data


def describe_reply_candidates(data: bytes) -> list[str]:
    """Every reading of a reply frame when the request is not known: as an echo of its own
    byte 0, and as an error reply to ``0xFF - byte 0``.

    Raises:
        CodecError: neither reading is a valid reply (the echo reading's problem is given).
    """
    if not data:
        raise CodecError("frame has no data bytes")
    readings, first_error = [], None
    for request_byte in (data[0], 0xFF - data[0]):
        try:
            readings.append(decode_reply(request_byte, data).describe())
        except CodecError as exc:
            first_error = first_error or exc
    if not readings:
        assert first_error is not None
        raise first_error
    return readings


class TrafficDecoder:
    """Describes bus traffic frame by frame, matching replies to the last request seen.

    Args:
        request_id: id of host requests.
        reply_id: id of terminal replies, or None for any other id.
        channel_map: names the terminal channels' values (``ch7/rotation=300``); None: numbers only.
    """

    def __init__(self, request_id: int = DEFAULT_REQUEST_ID, reply_id: int | None = None,
                 channel_map: ChannelMap | None = None) -> None:
        self.request_id = request_id
        self.reply_id = reply_id
        self.labels = {} if channel_map is None else {c: n for n, c in channel_map.as_dict().items()}
        self._last_request: int | None = None

    def describe(self, arbitration_id: int, data: bytes) -> str:
        """One line for the frame: ``ID#HEX  <what it is>``, never raising for bad frames."""
        head = format_frame(arbitration_id, data)
        try:
            if arbitration_id == self.request_id:
                request = decode_request(data)
                self._last_request = request.byte0
                return f"{head}  request: {request.describe(self.labels)}"
            if self.reply_id is not None and arbitration_id != self.reply_id:
                return f"{head}  (not a valve-terminal id)"
            if self._last_request is not None:
                try:
                    return f"{head}  {decode_reply(self._last_request, data).describe(self.labels)}"
                except CodecError:
                    pass  # not an answer to the last request: fall back to every reading
            return f"{head}  " + " | or: ".join(describe_reply_candidates(data))
        except CodecError as exc:
            return f"{head}  invalid: {exc}"


def run_monitor(bus: can.BusABC, decoder: TrafficDecoder, out: TextIO,
                duration_s: float | None = None, count: int | None = None) -> int:
    """Print every frame on ``bus`` until ``duration_s`` passes or ``count`` frames were
    shown (either None: no limit). Returns the number of frames shown."""
    start = time.monotonic()
    shown = 0
    while count is None or shown < count:
        if duration_s is not None and time.monotonic() - start >= duration_s:
            break
        msg = bus.recv(timeout=_RECV_POLL_S)
        if msg is None or msg.is_error_frame:
            continue
        if msg.is_extended_id:
            out.write(f"{msg.timestamp:.6f}  {msg.arbitration_id:08X}#{bytes(msg.data).hex().upper()}"
                      f"  (extended id, not valve-terminal traffic)\n")
        else:
            out.write(f"{msg.timestamp:.6f}  {decoder.describe(msg.arbitration_id, bytes(msg.data))}\n")
        out.flush()
        shown += 1
    return shown
