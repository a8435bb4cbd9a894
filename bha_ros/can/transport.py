"""Request/reply over a python-can bus, and the valve-terminal client built on it.

`CanTransport` owns one python-can Bus: it sends a request, waits for the matching reply
with a time-out, retries a bounded number of times, and counts everything that went wrong
(for /diagnostics). `ValveTerminalClient` offers the terminal's operations in terminal
channel order 1..8 and integer mbar; the channel map and Pa conversion live elsewhere.

Requests are serialised by a lock, so a set-point timer and a poll timer may share a client.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from types import TracebackType

import can

from bha_ros.can.codec import (
    ChannelCode,
    ChecksumError,
    CodecError,
    Command,
    Reply,
    StatusLayout,
    TerminalStatus,
    decode_reply,
    encode_get_pressures,
    encode_set_pressures,
    encode_simple,
    split_command_byte,
    status_byte_of,
)
from bha_ros.can.settings import (
    DEFAULT_BITRATE,
    DEFAULT_REPLY_TIMEOUT_S,
    DEFAULT_REQUEST_ID,
    DEFAULT_RETRIES,
    DEFAULT_START_TIMEOUT_S,
    CanSettings,
)
from bha_ros.errors import BhaError


class TransportError(BhaError):
    """The bus could not be opened, or a request failed after all its attempts."""


class ReplyTimeout(TransportError):
    """No reply arrived within the time-out, on every attempt."""


class ErrorReply(TransportError):
    """The terminal answered the last attempt with an error reply."""


class BadReply(TransportError):
    """The last attempt's reply was corrupt (checksum) or malformed."""


@dataclass
class LinkCounters:
    """Event counts since the transport was opened, for diagnostics."""

    frames_sent: int = 0
    frames_received: int = 0  # frames on the reply id(s), whatever they held
    timeouts: int = 0
    error_replies: int = 0
    checksum_errors: int = 0
    malformed_replies: int = 0
    stale_frames: int = 0  # replies to an earlier request (e.g. late after a time-out)
    send_errors: int = 0
    retries: int = 0
    failed_requests: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def open_bus(interface: str, channel: str, bitrate: int = DEFAULT_BITRATE) -> can.BusABC:
    """Open a python-can bus, turning driver and configuration errors into `TransportError`."""
    try:
        return can.Bus(interface=interface, channel=channel, bitrate=bitrate)
    except (can.CanError, ValueError, OSError, ImportError) as exc:
        first_line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TransportError(f"cannot open CAN interface {interface!r} channel {channel!r} "
                             f"at {bitrate} bit/s: {first_line}") from None


class CanTransport:
    """One python-can bus used for request/reply with the valve terminal.

    Args:
        interface, channel, bitrate: passed to ``can.Bus`` (bitrate in bit/s).
        request_id: standard id of our requests.
        reply_id: standard id of replies; None accepts any standard id except request_id.
    """

    def __init__(self, interface: str, channel: str, *, bitrate: int = DEFAULT_BITRATE,
                 request_id: int = DEFAULT_REQUEST_ID, reply_id: int | None = None) -> None:
        if reply_id is not None and reply_id == request_id:
            raise TransportError(f"reply id 0x{reply_id:X} equals the request id; "
                                 f"replies need their own id")
        self.interface = interface
        self.channel = channel
        self.request_id = request_id
        self.reply_id = reply_id
        self.counters = LinkCounters()
        self._lock = threading.Lock()
        self._bus: can.BusABC | None = open_bus(interface, channel, bitrate)

    def __enter__(self) -> CanTransport:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._bus is not None

    def close(self) -> None:
        """Shut the bus down (idempotent)."""
        with self._lock:
            if self._bus is not None:
                self._bus.shutdown()
                self._bus = None

    def _where(self) -> str:
        reply = "any id" if self.reply_id is None else f"0x{self.reply_id:03X}"
        return (f"{self.interface} {self.channel}, request id 0x{self.request_id:03X}, "
                f"reply id {reply}")

    def _is_reply(self, msg: can.Message) -> bool:
        if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
            return False
        if self.reply_id is None:
            return msg.arbitration_id != self.request_id
        return msg.arbitration_id == self.reply_id

    def request(self, frame: bytes, *, timeout_s: float = DEFAULT_REPLY_TIMEOUT_S,
                retries: int = DEFAULT_RETRIES) -> Reply:
        """Send ``frame`` and return the terminal's echo reply.

        Each attempt waits up to ``timeout_s`` for a reply; a time-out, an error reply or a
        corrupt reply is counted and the request sent again, at most ``retries`` more times.

        Raises:
            ReplyTimeout, ErrorReply, BadReply: the last attempt's failure, after all attempts.
            TransportError: the transport is closed.
        """
        frame = bytes(frame)
        if not frame or retries < 0:
            raise TransportError(f"request {frame.hex().upper() or '(empty)'} with retries={retries}: "
                                 f"needs at least byte 0 and retries >= 0")
        request_byte = frame[0]
        command, channel = split_command_byte(request_byte)
        what = f"{command.label} {channel.label} (0x{request_byte:02X})"
        with self._lock:
            if self._bus is None:
                raise TransportError(f"cannot send {what}: the CAN transport is closed")
            failure: TransportError | None = None
            for attempt in range(retries + 1):
                if attempt:
                    self.counters.retries += 1
                self._discard_pending()
                try:
                    self._bus.send(can.Message(arbitration_id=self.request_id, data=frame,
                                               is_extended_id=False))
                except can.CanError as exc:
                    self.counters.send_errors += 1
                    failure = TransportError(f"sending {what} failed ({self._where()}): {exc}")
                    continue
                self.counters.frames_sent += 1
                data = self._await_reply(request_byte, time.monotonic() + timeout_s)
                if data is None:
                    self.counters.timeouts += 1
                    failure = ReplyTimeout(f"no reply to {what} within {timeout_s * 1e3:.0f} ms "
                                           f"after {attempt + 1} attempt(s) ({self._where()})")
                    continue
                try:
                    reply = decode_reply(request_byte, data)
                except ChecksumError as exc:
                    self.counters.checksum_errors += 1
                    failure = BadReply(f"corrupt reply to {what}: {exc}")
                    continue
                except CodecError as exc:
                    self.counters.malformed_replies += 1
                    failure = BadReply(f"malformed reply to {what}: {exc}")
                    continue
                if reply.is_error:
                    self.counters.error_replies += 1
                    failure = ErrorReply(f"the valve terminal refused {what} "
                                         f"(error reply 0x{data[0]:02X}) after {attempt + 1} "
                                         f"attempt(s)")
                    continue
                return reply
            self.counters.failed_requests += 1
            assert failure is not None
            raise failure

    def _discard_pending(self) -> None:
        """Drop frames already queued (late replies to earlier requests) before sending."""
        assert self._bus is not None
        while (msg := self._bus.recv(timeout=0)) is not None:
            if self._is_reply(msg):
                self.counters.frames_received += 1
                self.counters.stale_frames += 1

    def _await_reply(self, request_byte: int, deadline: float) -> bytes | None:
        """The data of the first reply-id frame that answers ``request_byte``, or None."""
        assert self._bus is not None
        error_byte = 0xFF - request_byte
        while (remaining := deadline - time.monotonic()) > 0:
            msg = self._bus.recv(timeout=remaining)
            if msg is None:
                return None
            if not self._is_reply(msg):
                continue
            self.counters.frames_received += 1
            data = bytes(msg.data)
            if data and data[0] in (request_byte, error_byte):
                return data
            self.counters.stale_frames += 1
        return None


DEFAULT_VENT_TIMEOUT_S = 2.0  # longest wait for the read-back to fall before the loop is stopped
DEFAULT_VENTED_BELOW_MBAR = 20  # every channel at or below this counts as vented
_VENT_POLL_PERIOD_S = 0.05  # the vendor daemon's read-back period


class NotVented(TransportError):
    """The read-back did not fall to the vented threshold in time."""

    def __init__(self, values_mbar: list[int], below_mbar: int, timeout_s: float) -> None:
        super().__init__(f"pressures still above {below_mbar} mbar after {timeout_s:g} s "
                         f"(read-back {' '.join(str(v) for v in values_mbar)} mbar)")
        self.values_mbar = values_mbar


class ValveTerminalClient:
    """The valve terminal's operations: closed loop, group set/get pressure, vent, status.

    Values are integer mbar for terminal channels 1..8, in terminal order (no channel map).
    On close, a terminal whose closed loop this client started is vented (all set-points 0),
    its read-back awaited down to the vented threshold, and then its closed loop stopped,
    before the bus is shut down.

    Args:
        transport: an open `CanTransport` (the client closes it on close).
        reply_timeout_s: time-out per attempt for every request but start closed loop, s.
        start_timeout_s: time-out per attempt for start closed loop, s.
        retries: extra attempts per request.
        status_layout: bit positions of the status flags.
    """

    def __init__(self, transport: CanTransport, *,
                 reply_timeout_s: float = DEFAULT_REPLY_TIMEOUT_S,
                 start_timeout_s: float = DEFAULT_START_TIMEOUT_S,
                 retries: int = DEFAULT_RETRIES,
                 status_layout: StatusLayout | None = None) -> None:
        for name, value in (("reply_timeout_s", reply_timeout_s),
                            ("start_timeout_s", start_timeout_s)):
            if not value > 0:
                raise TransportError(f"{name} = {value} s: must be > 0")
        if retries < 0:
            raise TransportError(f"retries = {retries}: must be >= 0")
        self.transport = transport
        self.reply_timeout_s = reply_timeout_s
        self.start_timeout_s = start_timeout_s
        self.retries = retries
        self.status_layout = status_layout or StatusLayout()
        self.closed_loop_started = False

    @classmethod
    def from_settings(cls, settings: CanSettings) -> ValveTerminalClient:
        """Open the bus described by ``settings`` and wrap it in a client."""
        transport = CanTransport(settings.interface, settings.channel, bitrate=settings.bitrate,
                                 request_id=settings.request_id, reply_id=settings.reply_id)
        return cls(transport, reply_timeout_s=settings.reply_timeout_s,
                   start_timeout_s=settings.start_timeout_s, retries=settings.retries,
                   status_layout=settings.status_layout)

    @property
    def counters(self) -> LinkCounters:
        return self.transport.counters

    def __enter__(self) -> ValveTerminalClient:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            self.close()
        except TransportError:
            if exc is None:
                raise
            # An exception is already on its way out; the shutdown failure is in the counters.

    def _request(self, frame: bytes, timeout_s: float | None = None) -> Reply:
        return self.transport.request(frame, timeout_s=timeout_s or self.reply_timeout_s,
                                      retries=self.retries)

    def start_closed_loop(self) -> None:
        """Switch the terminal's own pressure loop on (all channels)."""
        self._request(encode_simple(Command.START_CLOSED_LOOP, ChannelCode.ALL),
                      self.start_timeout_s)
        self.closed_loop_started = True

    def stop_closed_loop(self) -> None:
        """Switch the terminal's pressure loop off (all channels)."""
        self._request(encode_simple(Command.STOP_CLOSED_LOOP, ChannelCode.ALL))
        self.closed_loop_started = False

    def set_pressures_mbar(self, values_mbar: Sequence[int]) -> None:
        """Send set-points (integer mbar) for terminal channels 1..8: two group set frames.

        Raises:
            CodecError: not 8 integers within -2047..2047 (nothing is sent then).
            TransportError: a frame was not acknowledged after all attempts.
        """
        for frame in encode_set_pressures(values_mbar):
            self._request(frame)

    def get_pressures_mbar(self) -> list[int]:
        """Read the measured pressures of terminal channels 1..8, integer mbar."""
        values: list[int] = []
        for frame in encode_get_pressures():
            reply = self._request(frame)
            if reply.values_mbar is None:
                self.counters.malformed_replies += 1
                raise BadReply(f"{reply.describe()}: carries no pressure values")
            values.extend(reply.values_mbar)
        return values

    def vent(self) -> None:
        """Command 0 mbar on every channel."""
        self.set_pressures_mbar([0] * 8)

    def status(self, channel: ChannelCode = ChannelCode.ALL) -> TerminalStatus:
        """Status flags of one channel or of the terminal (layout: see `StatusLayout`)."""
        reply = self._request(encode_simple(Command.STATUS, channel))
        try:
            return self.status_layout.decode(status_byte_of(reply))
        except CodecError:
            self.counters.malformed_replies += 1
            raise

    def wait_vented(self, *, timeout_s: float = DEFAULT_VENT_TIMEOUT_S,
                    below_mbar: int = DEFAULT_VENTED_BELOW_MBAR,
                    poll_period_s: float = _VENT_POLL_PERIOD_S) -> list[int]:
        """Poll the read-back until every channel is at or below ``below_mbar``; return it.

        The terminal holds its pressures once its closed loop is off, so the loop may only be
        stopped after the air is out. Raises `NotVented` (with the last read-back) after
        ``timeout_s``, and any `TransportError` of the read-back itself.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            values = self.get_pressures_mbar()
            if max(abs(v) for v in values) <= below_mbar:
                return values
            if time.monotonic() >= deadline:
                raise NotVented(values, below_mbar, timeout_s)
            time.sleep(poll_period_s)

    def vent_and_stop(self, *, timeout_s: float = DEFAULT_VENT_TIMEOUT_S) -> None:
        """The safe stop: vent every channel, wait until the read-back has fallen (at most
        ``timeout_s``), then switch the closed loop off.

        Every step is attempted even if an earlier one fails (a terminal whose loop is already
        off refuses the vent, and must still get the stop); the first failure is raised.
        Usable by any client on the bus, also one that did not start the loop (a supervisor).
        """
        failure: TransportError | None = None
        steps = (self.vent, lambda: self.wait_vented(timeout_s=timeout_s), self.stop_closed_loop)
        for step in steps:
            try:
                step()
            except TransportError as exc:
                failure = failure or exc
        if failure is not None:
            raise failure

    def close(self) -> None:
        """`vent_and_stop` (if this client started the closed loop), then shut the bus down;
        a failure of the stop is raised after the bus is closed."""
        try:
            if self.transport.is_open and self.closed_loop_started:
                self.vent_and_stop()
        finally:
            self.transport.close()

