"""The gateway's independent watchdog ("dead man's switch"): a process of its own that vents
the valve terminal when the gateway's heartbeat stops.

It answers every beat (the gateway vents and exits when the answers stop), and when no beat
has come for `timeout_s` after the first (gateway crashed, frozen, deadlocked) it sends the
terminal the vent and stop-closed-loop with a CAN client of its own (bha_ros.can.failsafe),
whatever happened to the supervisor that started it. It keeps listening after a trip: a
gateway that resumes (after a freeze) is answered again; once the gateway's process is gone
the watchdog exits after its vent (status 1, or 4 if the vent was incomplete). A gateway that
says goodbye has vented itself: the watchdog then exits 0. Started by `bha bringup` and the launch file on the
CAN backend, in a session of its own (a closed terminal does not stop it); its command line is
bha_ros/gateway_watchdog.py.

Bus sharing: the watchdog opens the bus when it trips. On socketcan and python-can-remote a
second client may share the bus with a frozen gateway; a PEAK adapter driven through
python-can's `pcan` interface admits one client per channel, so there a trip can vent only
once the gateway's process has released the bus (crashed or killed).
"""
from __future__ import annotations

import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from bha_ros.supervision.heartbeat import LOOPBACK, Datagram, Kind, check_port
from bha_ros.supervision.supervisor import process_alive

DEFAULT_TIMEOUT_S = 0.5
_POLL_S = 0.02
# Asked to stop (SIGINT, SIGTERM) while a gateway beats, the watchdog first sees that gateway
# out (its goodbye, or its silence and the vent), at most this long, s: a supervisor that
# stops everything at once (ros2 launch) does not leave the gateway's last moments unwatched.
STOP_WATCH_S = 5.0
# Exit statuses: the gateway stopped cleanly; tripped and vented; stopped by a signal; the vent
# was incomplete (a supervisor should try its own).
EXIT_CLEAN, EXIT_VENTED, EXIT_STOPPED, EXIT_VENT_INCOMPLETE = 0, 1, 3, 4


@dataclass
class SwitchState:
    """What the watchdog knows of the gateway."""

    last_beat_s: float | None = None
    gateway_pid: int = 0
    tripped: bool = False
    trips: int = 0


class DeadMansSwitch:
    """The watchdog's decisions, with time passed in (no sockets, no bus).

    Args:
        timeout_s: no beat for this long after one = the gateway is gone, s.
    """

    def __init__(self, timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        if not timeout_s > 0:
            raise ValueError(f"timeout = {timeout_s} s: must be > 0")
        self.timeout_s = float(timeout_s)
        self.state = SwitchState()

    def on_beat(self, beat: Datagram, now_s: float) -> bool:
        """A beat arrived; True if it re-arms a tripped switch (the gateway resumed)."""
        resumed = self.state.tripped
        self.state.last_beat_s = now_s
        self.state.gateway_pid = beat.pid
        self.state.tripped = False
        return resumed

    def due(self, now_s: float) -> bool:
        """True once per silence: the beats stopped for `timeout_s` (vent now)."""
        s = self.state
        if s.tripped or s.last_beat_s is None or now_s - s.last_beat_s <= self.timeout_s:
            return False
        s.tripped = True
        s.trips += 1
        return True


def serve(port: int, vent: Callable[[], tuple[bool, str]], timeout_s: float = DEFAULT_TIMEOUT_S,
          say: Callable[[str], None] = print, clock: Callable[[], float] = time.monotonic,
          stop: Callable[[], bool] = lambda: False,
          gateway_alive: Callable[[int], bool] = process_alive) -> int:
    """Answer beats (and pings) on 127.0.0.1:`port` and `vent()` (-> ok, report) when they stop.

    Returns EXIT_CLEAN after the gateway's goodbye, EXIT_VENTED (EXIT_VENT_INCOMPLETE) once it
    has vented for a gateway whose process is gone, EXIT_STOPPED when `stop()` ends it (with
    no gateway beating, or STOP_WATCH_S after it).
    """
    switch = DeadMansSwitch(timeout_s)
    vented_ok = True
    stop_by: float | None = None  # asked to stop while a gateway beats: watch it out first
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOOPBACK, check_port(port, "--port")))
    sock.settimeout(_POLL_S)
    say(f"watching the gateway's heartbeat on {LOOPBACK}:{port} (vent after {timeout_s:g} s of silence)")
    try:
        while True:
            if stop_by is None and stop():
                if switch.state.last_beat_s is None or switch.state.tripped:
                    return EXIT_STOPPED
                say("asked to stop: watching until the gateway has stopped (at most "
                    f"{STOP_WATCH_S:g} s)")
                stop_by = clock() + STOP_WATCH_S
            if stop_by is not None and clock() > stop_by:
                return EXIT_STOPPED
            try:
                data, sender = sock.recvfrom(64)
            except TimeoutError:
                data, sender = b"", None
            now = clock()
            beat = Datagram.decode(data) if data else None
            if beat is not None and beat.kind in (Kind.BEAT, Kind.PING):
                if beat.kind is Kind.BEAT and switch.on_beat(beat, now):
                    say(f"gateway (pid {beat.pid}) beats again: watching")
                sock.sendto(Datagram(Kind.ACK, beat.pid, beat.seq).encode(), sender)
            elif beat is not None and beat.kind is Kind.BYE:
                say(f"gateway (pid {beat.pid}) stopped cleanly")
                return EXIT_CLEAN
            if switch.due(now):
                silent = now - (switch.state.last_beat_s or now)
                say(f"no heartbeat from the gateway (pid {switch.state.gateway_pid}) for {silent:.2f} s: "
                    "venting the terminal")
                vented_ok, report = vent()
                say(f"vent {'done' if vented_ok else 'INCOMPLETE'}: {report}")
            if switch.state.tripped and not gateway_alive(switch.state.gateway_pid):
                say(f"gateway (pid {switch.state.gateway_pid}) is gone: exiting")
                return EXIT_VENTED if vented_ok else EXIT_VENT_INCOMPLETE
    finally:
        sock.close()
