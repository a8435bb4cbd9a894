"""The gateway's heartbeat to its independent watchdog, as UDP datagrams on 127.0.0.1.

The gateway sends a beat from the timer that runs its safety logic (so a frozen, deadlocked
or crashed gateway stops beating); the watchdog answers each beat, so the gateway in turn
knows its watchdog is alive. A gateway that stops cleanly (vented) says goodbye first.

Datagram: b"BHA1", kind (1 byte: beat, ack, bye, ping: is anybody listening, without
arming the watchdog), pid (u32), sequence number (u32), flags
(u8: bit 0 = the gateway forwards commands). Plain sockets, no ROS: DDS discovery or a
stopped ROS clock cannot delay it.
"""
from __future__ import annotations

import os
import socket
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

from bha_ros.errors import BhaError

LOOPBACK = "127.0.0.1"
_MAGIC = b"BHA1"
_FORMAT = "!4scIIB"
DATAGRAM_SIZE = struct.calcsize(_FORMAT)
# No answer from the watchdog for this long: it is taken as dead, s.
DEFAULT_ACK_TIMEOUT_S = 1.0
# Own beats this far apart: this process was stopped (frozen) meanwhile, s; the watchdog's
# silence over that gap is not held against it.
FREEZE_GAP_S = 0.25


class Kind(Enum):
    BEAT = b"H"
    ACK = b"A"
    BYE = b"B"
    PING = b"P"


@dataclass(frozen=True)
class Datagram:
    kind: Kind
    pid: int
    seq: int
    active: bool = False

    def encode(self) -> bytes:
        return struct.pack(_FORMAT, _MAGIC, self.kind.value, self.pid, self.seq & 0xFFFFFFFF, int(self.active))

    @staticmethod
    def decode(data: bytes) -> Datagram | None:
        """The datagram, or None for anything that is not one of ours."""
        if len(data) != DATAGRAM_SIZE:
            return None
        magic, kind, pid, seq, flags = struct.unpack(_FORMAT, data)
        if magic != _MAGIC or kind not in {k.value for k in Kind}:
            return None
        return Datagram(Kind(kind), pid, seq, bool(flags & 1))


def free_udp_port() -> int:
    """A UDP port free on 127.0.0.1 right now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((LOOPBACK, 0))
        return int(sock.getsockname()[1])


def check_port(port: int, what: str = "watchdog_port") -> int:
    if not (isinstance(port, int) and 1 <= port <= 65535):
        raise BhaError(f"{what} = {port!r}: must be a UDP port 1..65535 (0 = no watchdog)")
    return port


class GatewayHeartbeat:
    """The gateway's end: beats to 127.0.0.1:`port`, reads the watchdog's answers.

    Args:
        port: the watchdog's UDP port.
        ack_timeout_s: no answer for this long while beating = the watchdog is dead.
        clock: steady time, s.
    """

    def __init__(self, port: int, ack_timeout_s: float = DEFAULT_ACK_TIMEOUT_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.port = check_port(port)
        self.ack_timeout_s = float(ack_timeout_s)
        self._clock = clock
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((LOOPBACK, 0))
        self._sock.setblocking(False)
        self._pid = os.getpid()
        self._seq = 0
        self._last_beat_s: float | None = None
        self._last_ack_s: float | None = None
        self._grace_from_s = clock()

    def beat(self, active: bool) -> None:
        """Send one beat and take the answers that have arrived."""
        now = self._clock()
        if self._last_beat_s is not None and now - self._last_beat_s > FREEZE_GAP_S:
            self._grace_from_s = now  # we were stopped: the watchdog gets a fresh chance to answer
        self._last_beat_s = now
        self._send(Kind.BEAT, active)
        self._drain(now)

    def wait_for_watchdog(self, timeout_s: float) -> bool:
        """Beat until the watchdog answers, at most `timeout_s`; True if it did."""
        deadline = self._clock() + timeout_s
        while self._clock() < deadline:
            self.beat(False)
            if self._last_ack_s is not None:
                return True
            time.sleep(0.02)
        return False

    @property
    def answered(self) -> bool:
        """The watchdog has answered at least once."""
        return self._last_ack_s is not None

    def watchdog_lost(self) -> bool:
        """The watchdog answered before but not for `ack_timeout_s` of beating since."""
        if self._last_ack_s is None:
            return False
        return self._clock() - max(self._last_ack_s, self._grace_from_s) > self.ack_timeout_s

    def bye(self) -> None:
        """Tell the watchdog the gateway stopped cleanly (vented): it need not vent."""
        self._send(Kind.BYE, False)

    def close(self) -> None:
        self._sock.close()

    def _send(self, kind: Kind, active: bool) -> None:
        self._seq += 1
        try:
            self._sock.sendto(Datagram(kind, self._pid, self._seq, active).encode(), (LOOPBACK, self.port))
        except OSError:
            pass  # nobody listens (yet): the missing answers say so

    def _drain(self, now: float) -> None:
        for _ in range(1000):  # what has arrived since the last beat, bounded
            try:
                data = self._sock.recv(64)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # e.g. ECONNREFUSED from an earlier send: nobody listens
                continue
            reply = Datagram.decode(data)
            if reply is not None and reply.kind is Kind.ACK:
                self._last_ack_s = now


def ping(port: int, timeout_s: float) -> bool:
    """True once the watchdog on 127.0.0.1:`port` answers a ping (it does not arm on one)."""
    deadline = time.monotonic() + timeout_s
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((LOOPBACK, 0))
        sock.settimeout(0.05)
        seq = 0
        while time.monotonic() < deadline:
            seq += 1
            try:
                sock.sendto(Datagram(Kind.PING, os.getpid(), seq).encode(), (LOOPBACK, port))
                reply = Datagram.decode(sock.recv(64))
            except (TimeoutError, OSError):
                time.sleep(0.05)
                continue
            if reply is not None and reply.kind is Kind.ACK:
                return True
    return False

