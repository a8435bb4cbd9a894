"""A valve-terminal emulator that answers on a python-can bus (normally `virtual`) like the
real terminal, for tests, benchmarks and demos without hardware.

Behaviour (choices where the hardware reference is silent are marked "choice"):
- Every valid request is answered with an echo reply: group set/get echoes carry four values
  (a set echoes the accepted set-points, a get the measured pressures, rounded to 1 mbar), a
  status request gets ``[b0, status byte, checksum]`` (choice, see `StatusLayout`), any other
  command the two-byte echo.
- Start / stop closed loop switch the whole terminal, whatever the channel code (choice).
- Set-points are refused with an error reply while the closed loop is off (the reference implies
  set-points only act in closed loop). With the loop off, pressures hold (valves closed, choice).
- A request with a bad checksum or length but a valid byte 0 gets an error reply; frames whose
  byte 0 is no valid command are ignored.
- In closed loop each channel's pressure follows its set-point as a first-order lag with
  time constant ``time_constant_s``. Other commands (exhaust, outputs, calibration) are
  acknowledged without effect.
- Faults on demand (`inject`): drop the reply, send it late, corrupt its checksum, or answer
  with an error reply (the request then has no effect). `silent` makes the terminal ignore
  every request until it is cleared (a cable pulled); `power_cycle` resets it as switching
  it off and on would: closed loop off, set-points and pressures 0 (vented while off, choice).
"""
from __future__ import annotations

import heapq
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from types import TracebackType

import can

from bha_ros.can.codec import (
    TERMINAL_CHANNELS,
    CodecError,
    Command,
    Request,
    StatusLayout,
    TerminalStatus,
    decode_request,
    encode_error_reply,
    encode_reply,
    split_command_byte,
)
from bha_ros.can.settings import DEFAULT_REQUEST_ID
from bha_ros.errors import BhaError

DEFAULT_EMULATOR_REPLY_ID = 0x581  # the emulator's choice; the real terminal's id is unknown
_IDLE_WAIT_S = 0.05  # longest wait between checks of the stop flag


class Fault(Enum):
    """Faults the emulator can inject into its next replies."""

    DROP = "drop"  # no reply at all
    DELAY = "delay"  # the normal reply, sent delay_s late
    CORRUPT_CHECKSUM = "corrupt_checksum"  # the normal reply with its checksum byte changed
    ERROR_REPLY = "error_reply"  # an error reply; the request is not applied


@dataclass
class _PendingFault:
    fault: Fault
    remaining: int
    delay_s: float
    command: Command | None


class ValveTerminalEmulator:
    """Emulated valve terminal on ``interface``/``channel``, answering in a background thread.

    Args:
        channel: bus channel (for `virtual`, any name; use a unique one per test).
        interface: python-can interface.
        request_id: id it listens on; reply_id: id it answers on.
        time_constant_s: first-order lag of the pressure loop, s (0: pressures jump).
        tolerance_mbar: |pressure - set-point| within which "pressure in tolerance" is set.
        status_layout: bit positions used in status replies.
        clock: time source for the pressure dynamics, s (inject a fake one for exact tests).
    """

    def __init__(self, channel: str, *, interface: str = "virtual",
                 request_id: int = DEFAULT_REQUEST_ID,
                 reply_id: int = DEFAULT_EMULATOR_REPLY_ID,
                 time_constant_s: float = 0.05, tolerance_mbar: float = 20.0,
                 status_layout: StatusLayout | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not (time_constant_s >= 0 and math.isfinite(time_constant_s)):
            raise BhaError(f"emulator time_constant_s = {time_constant_s}: must be finite and >= 0")
        self.interface = interface
        self.channel = channel
        self.request_id = request_id
        self.reply_id = reply_id
        self.time_constant_s = time_constant_s
        self.tolerance_mbar = tolerance_mbar
        self.status_layout = status_layout or StatusLayout()
        self._clock = clock
        self._lock = threading.Lock()
        self._closed_loop = False
        self._setpoints = [0] * TERMINAL_CHANNELS
        self._pressures = [0.0] * TERMINAL_CHANNELS
        self._last_update = clock()
        self._faults: list[_PendingFault] = []
        self._silent = False
        self._requests: list[bytes] = []
        self._replies_sent = 0
        self._scheduled: list[tuple[float, int, bytes]] = []  # (due, seq, data) heap
        self._seq = 0
        self._bus: can.BusABC | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    # --- lifecycle -------------------------------------------------------------------------
    def start(self) -> ValveTerminalEmulator:
        """Open the bus and start answering (the bus is open when this returns)."""
        if self._thread is not None:
            raise BhaError("emulator already started")
        self._bus = can.Bus(interface=self.interface, channel=self.channel)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"vema-emulator-{self.channel}",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop answering, wait for the thread and shut the bus down (idempotent)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def __enter__(self) -> ValveTerminalEmulator:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()

    # --- observation and fault injection (thread-safe) -------------------------------------
    def inject(self, fault: Fault, count: int = 1, *, delay_s: float = 0.0,
               command: Command | None = None) -> None:
        """Apply ``fault`` to the next ``count`` requests (of ``command`` only, if given)."""
        if count < 1:
            raise BhaError(f"fault count {count}: must be >= 1")
        if fault is Fault.DELAY and not delay_s > 0:
            raise BhaError(f"a delay fault needs delay_s > 0, got {delay_s}")
        with self._lock:
            self._faults.append(_PendingFault(fault, count, delay_s, command))

    @property
    def silent(self) -> bool:
        """True while every request is ignored (no reply, no effect)."""
        with self._lock:
            return self._silent

    @silent.setter
    def silent(self, value: bool) -> None:
        with self._lock:
            self._silent = bool(value)

    def power_cycle(self) -> None:
        """Reset as after switching off and on: closed loop off, set-points and pressures 0."""
        with self._lock:
            self._closed_loop = False
            self._setpoints = [0] * TERMINAL_CHANNELS
            self._pressures = [0.0] * TERMINAL_CHANNELS

    @property
    def closed_loop(self) -> bool:
        with self._lock:
            return self._closed_loop

    @property
    def setpoints_mbar(self) -> list[int]:
        with self._lock:
            return list(self._setpoints)

    def pressures_mbar(self) -> list[float]:
        """Current emulated pressures of channels 1..8, mbar (not rounded)."""
        with self._lock:
            self._advance()
            return list(self._pressures)

    @property
    def requests(self) -> list[bytes]:
        """Data of every request frame received on the request id, in order."""
        with self._lock:
            return list(self._requests)

    @property
    def replies_sent(self) -> int:
        with self._lock:
            return self._replies_sent

    # --- the terminal ----------------------------------------------------------------------
    def _advance(self) -> None:
        now = self._clock()
        dt = max(0.0, now - self._last_update)
        self._last_update = now
        if not self._closed_loop:
            return
        keep = math.exp(-dt / self.time_constant_s) if self.time_constant_s > 0 else 0.0
        self._pressures = [sp + (p - sp) * keep for p, sp in zip(self._pressures, self._setpoints)]

    def _status_byte(self) -> int:
        in_tol = all(abs(p - sp) <= self.tolerance_mbar
                     for p, sp in zip(self._pressures, self._setpoints))
        return self.status_layout.encode(TerminalStatus(self._closed_loop, True, in_tol))

    def _take_fault(self, command: Command | None) -> _PendingFault | None:
        for pending in self._faults:
            if pending.command is None or pending.command is command:
                pending.remaining -= 1
                if pending.remaining == 0:
                    self._faults.remove(pending)
                return pending
        return None

    def _apply(self, request: Request) -> bytes:
        """Act on a valid request and return the reply data."""
        b0 = request.byte0
        if request.command is Command.START_CLOSED_LOOP:
            self._closed_loop = True
        elif request.command is Command.STOP_CLOSED_LOOP:
            self._closed_loop = False
        elif request.command is Command.SET_PRESSURE:
            if not self._closed_loop:
                return encode_error_reply(b0)
            assert request.values_mbar is not None
            for ch, value in zip(request.channel.channels, request.values_mbar):
                self._setpoints[ch - 1] = value
            return encode_reply(b0, values_mbar=request.values_mbar)
        elif request.command is Command.GET_PRESSURE:
            measured = [int(round(self._pressures[ch - 1])) for ch in request.channel.channels]
            return encode_reply(b0, values_mbar=measured)
        elif request.command is Command.STATUS:
            return encode_reply(b0, payload=bytes([self._status_byte()]))
        return encode_reply(b0)

    def _handle(self, data: bytes) -> tuple[bytes, float] | None:
        """Reply data and its delay (s) for one request, or None for no reply."""
        with self._lock:
            self._requests.append(data)
            if self._silent:
                return None
            self._advance()
            try:
                request = decode_request(data)
            except CodecError:
                return (encode_error_reply(data[0]), 0.0) if _is_command_byte(data) else None
            fault = self._take_fault(request.command)
            if fault is not None and fault.fault is Fault.DROP:
                return None
            if fault is not None and fault.fault is Fault.ERROR_REPLY:
                return encode_error_reply(request.byte0), 0.0
            reply = self._apply(request)
            if fault is not None and fault.fault is Fault.CORRUPT_CHECKSUM:
                reply = reply[:-1] + bytes([(reply[-1] + 1) & 0xFF])
            delay = fault.delay_s if fault is not None and fault.fault is Fault.DELAY else 0.0
            return reply, delay

    def _send(self, data: bytes) -> None:
        assert self._bus is not None
        self._bus.send(can.Message(arbitration_id=self.reply_id, data=data, is_extended_id=False))
        with self._lock:
            self._replies_sent += 1

    def _run(self) -> None:
        assert self._bus is not None
        while not self._stop.is_set():
            now = time.monotonic()
            while self._scheduled and self._scheduled[0][0] <= now:
                self._send(heapq.heappop(self._scheduled)[2])
            wait = _IDLE_WAIT_S
            if self._scheduled:
                wait = min(wait, max(0.0, self._scheduled[0][0] - now))
            msg = self._bus.recv(timeout=wait)
            if msg is None or msg.is_extended_id or msg.arbitration_id != self.request_id:
                continue
            answer = self._handle(bytes(msg.data))
            if answer is None:
                continue
            reply, delay = answer
            if delay > 0:
                self._seq += 1
                heapq.heappush(self._scheduled, (time.monotonic() + delay, self._seq, reply))
            else:
                self._send(reply)


def _is_command_byte(data: bytes) -> bool:
    """True when ``data`` starts with a byte 0 the terminal understands."""
    if not data:
        return False
    try:
        split_command_byte(data[0])
    except CodecError:
        return False
    return True
