"""The liveness pieces without ROS: the heartbeat's datagrams, the dead man's switch's
decisions, the watchdog's loop against a gateway end in this process, the supervisor watch."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest

from bha_ros.errors import BhaError
from bha_ros.supervision.deadman import EXIT_CLEAN, EXIT_STOPPED, EXIT_VENTED, DeadMansSwitch, serve
from bha_ros.supervision.heartbeat import Datagram, GatewayHeartbeat, Kind, free_udp_port, ping
from bha_ros.supervision.supervisor import ENV_VAR, SupervisorWatch, process_alive


def test_datagrams_round_trip_and_strangers_are_ignored():
    beat = Datagram(Kind.BEAT, 4242, 7, active=True)
    assert Datagram.decode(beat.encode()) == beat
    assert Datagram.decode(b"hello") is None
    assert Datagram.decode(b"XXXX" + beat.encode()[4:]) is None  # wrong magic
    assert Datagram.decode(beat.encode()[:4] + b"Z" + beat.encode()[5:]) is None  # unknown kind


def test_switch_trips_once_per_silence_and_rearms_on_a_beat():
    switch = DeadMansSwitch(0.5)
    beat = Datagram(Kind.BEAT, 1, 1)
    assert not switch.due(100.0)  # never beaten: nothing to guard yet
    switch.on_beat(beat, 0.0)
    assert not switch.due(0.5)
    assert switch.due(0.51) and not switch.due(5.0)  # once
    assert switch.on_beat(beat, 6.0)  # the gateway resumed (after a freeze)
    assert not switch.due(6.4) and switch.due(6.6) and switch.state.trips == 2
    with pytest.raises(ValueError, match="must be > 0"):
        DeadMansSwitch(0.0)


class _Watchdog:
    """serve() in a thread, with a recording vent."""

    def __init__(self, gateway_alive=lambda pid: True) -> None:
        self.port = free_udp_port()
        self.vents: list[float] = []
        self.lines: list[str] = []
        self._stop = threading.Event()
        self.code: int | None = None

        def vent():
            self.vents.append(time.monotonic())
            return True, "vented"

        def run():
            self.code = serve(self.port, vent, 0.3, self.lines.append, stop=self._stop.is_set,
                              gateway_alive=gateway_alive)

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()
        assert ping(self.port, 5.0), "the watchdog did not listen"

    def stop(self) -> int | None:
        self._stop.set()
        self.thread.join(10.0)
        return self.code


def test_watchdog_answers_beats_and_vents_when_they_stop():
    watchdog = _Watchdog()
    gateway = GatewayHeartbeat(watchdog.port, ack_timeout_s=0.5)
    assert gateway.wait_for_watchdog(5.0) and gateway.answered
    assert not watchdog.vents  # the ping before and the beats keep it quiet
    last = time.monotonic()
    deadline = last + 10.0
    while not watchdog.vents and time.monotonic() < deadline:
        time.sleep(0.01)
    assert watchdog.vents and 0.3 <= watchdog.vents[0] - last < 2.0
    # Beats again (a gateway that was frozen): answered again, and a clean goodbye ends it.
    gateway.beat(True)
    gateway.bye()
    watchdog.thread.join(5.0)
    assert watchdog.code == EXIT_CLEAN and any("beats again" in line for line in watchdog.lines)
    gateway.close()


def test_watchdog_exits_after_its_vent_once_the_gateway_is_gone():
    gone = threading.Event()
    watchdog = _Watchdog(gateway_alive=lambda pid: not gone.is_set())
    gateway = GatewayHeartbeat(watchdog.port)
    gateway.wait_for_watchdog(5.0)
    gone.set()  # crashed: no more beats and no process
    watchdog.thread.join(10.0)
    assert watchdog.code == EXIT_VENTED and len(watchdog.vents) == 1
    gateway.close()


def test_watchdog_asked_to_stop_sees_a_beating_gateway_out_first():
    watchdog = _Watchdog()
    gateway = GatewayHeartbeat(watchdog.port)
    gateway.wait_for_watchdog(5.0)
    stopper = threading.Thread(target=watchdog.stop)
    stopper.start()
    time.sleep(0.1)
    gateway.beat(True)
    gateway.bye()
    stopper.join(10.0)
    assert watchdog.code == EXIT_CLEAN and not watchdog.vents
    idle = _Watchdog()
    assert idle.stop() == EXIT_STOPPED  # no gateway ever beat: nothing to see out
    gateway.close()


def test_gateway_notices_its_watchdog_gone_but_not_its_own_freeze():
    now = [0.0]
    watchdog = _Watchdog()
    gateway = GatewayHeartbeat(watchdog.port, ack_timeout_s=1.0, clock=lambda: now[0])
    assert gateway.wait_for_watchdog(0.0) is False  # the fake clock does not run: no time to wait
    for _ in range(200):  # real time passes, the fake clock stands: answers arrive
        gateway.beat(True)
        if gateway.answered:
            break
        time.sleep(0.01)
    assert gateway.answered and not gateway.watchdog_lost()
    assert watchdog.stop() == EXIT_STOPPED  # it watched the silent gateway out (STOP_WATCH_S), vented, gone
    assert len(watchdog.vents) == 1
    now[0] = 5.0  # 5 s without a beat: this process was frozen; the watchdog gets a fresh chance
    gateway.beat(True)
    assert not gateway.watchdog_lost()
    for t in (5.2, 5.4, 5.6, 5.8, 6.0):  # beating on, no answers: lost once 1 s has passed
        assert not gateway.watchdog_lost()
        now[0] = t
        gateway.beat(True)
    now[0] = 6.1
    assert gateway.watchdog_lost()
    gateway.close()


def test_supervisor_watch():
    assert SupervisorWatch(os.getppid()).alive()
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    assert not process_alive(child.pid)
    with pytest.raises(BhaError, match="no such process"):
        SupervisorWatch(child.pid)
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])
    deadline = time.monotonic() + 10
    while process_alive(zombie.pid) and time.monotonic() < deadline:  # exited, not yet reaped
        time.sleep(0.01)
    assert not process_alive(zombie.pid)
    zombie.wait()


def test_supervisor_from_the_environment(monkeypatch):
    monkeypatch.delenv(ENV_VAR, raising=False)
    assert SupervisorWatch.from_environment() is None
    monkeypatch.setenv(ENV_VAR, "abc")
    with pytest.raises(BhaError, match=r"BHA_SUPERVISOR_PID='abc': not a process id"):
        SupervisorWatch.from_environment()
    monkeypatch.setenv(ENV_VAR, str(os.getppid()))
    assert SupervisorWatch.from_environment().alive()
