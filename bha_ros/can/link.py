"""The gateway's link to the valve terminal: all CAN I/O in one worker thread, and recovery.

The node never waits on the bus: it hands the latest set-point over (`submit`), picks up the
latest read-back (`take_readback`) and the link's state (`status`), all without touching the
bus. The worker applies the newest set-point, polls the pressures, and asks for the status
every ``status_period_s``. Its states:

- ``running``: closed loop on, set-points applied.
- ``no_reply``: a request failed after the transport's own retries (silence, corrupt or error
  replies). The terminal is probed (status request) with exponential back-off; when it answers
  with its loop on, the link runs again and re-sends the current set-point.
- ``restarting``: the terminal's closed loop is off (status says so, e.g. after a power
  cycle). The link starts the loop, vents, and flags the restart (`take_restarted`), so the
  gateway ramps its command from 0 Pa up to the current target at the slew rate; it does not
  apply older set-points in between. Failed starts back off like probes.
- ``failed``: ``max_attempts`` probes or starts in a row failed. The link stops trying (ERROR on
  /diagnostics) until `rearm` is called.
- ``closed``: `stop` was called.

Time comes from ``clock`` (s, monotonic), so back-off is deterministic in tests.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum

from bha_ros.can.codec import TERMINAL_CHANNELS
from bha_ros.can.transport import ErrorReply, TransportError, ValveTerminalClient
from bha_ros.errors import BhaError

DEFAULT_STATUS_PERIOD_S = 0.5
DEFAULT_FIRST_BACKOFF_S = 0.1
# Probes of a silent terminal at most 0.5 s apart: once it answers again, the command in
# force (a vent by then, if the set-points stopped) reaches it within half a second; a probe
# is one status request, so a long outage costs the bus 2 frames a second.
DEFAULT_MAX_BACKOFF_S = 0.5
DEFAULT_MAX_ATTEMPTS = 20  # 0.1 + 0.2 + 0.4 + 17 x 0.5 s: about 9 s of trying
_IDLE_WAIT_S = 0.05  # longest sleep of the worker between checks


class LinkState(StrEnum):
    RUNNING = "running"
    NO_REPLY = "no_reply"
    RESTARTING = "restarting"
    FAILED = "failed"
    CLOSED = "closed"


@dataclass(frozen=True)
class LinkStatus:
    """A snapshot for diagnostics."""

    state: LinkState
    message: str  # what the link is doing or the last failure, one line
    restarts: int  # closed-loop restarts since start
    attempt: int  # probes or starts failed in a row (0 while running)


class Backoff:
    """Delays of ``first_s * 2**k`` capped at ``max_s``; ``max_attempts`` of them, then spent."""

    def __init__(self, first_s: float = DEFAULT_FIRST_BACKOFF_S, max_s: float = DEFAULT_MAX_BACKOFF_S,
                 max_attempts: int = DEFAULT_MAX_ATTEMPTS) -> None:
        if not (0 < first_s <= max_s) or max_attempts < 1:
            raise BhaError(f"back-off first {first_s} s, max {max_s} s, {max_attempts} attempts: "
                           f"need 0 < first <= max and at least 1 attempt")
        self.first_s, self.max_s, self.max_attempts = first_s, max_s, max_attempts
        self.failed = 0

    def reset(self) -> None:
        self.failed = 0

    @property
    def spent(self) -> bool:
        return self.failed >= self.max_attempts

    def fail(self) -> float:
        """Count a failed attempt; return the delay before the next one, s."""
        self.failed += 1
        return min(self.max_s, self.first_s * 2 ** (self.failed - 1))


class TerminalLink:
    """Runs the CAN side of the gateway in a worker thread; see the module docstring.

    Args:
        client: an open client whose terminal is in closed loop (the node started it).
        poll_period_s: read-back period, s.
        status_period_s: period of status requests while running, s (finds a loop turned off).
        backoff: the recovery schedule.
        clock: monotonic time, s.
    """

    def __init__(self, client: ValveTerminalClient, *, poll_period_s: float,
                 status_period_s: float = DEFAULT_STATUS_PERIOD_S, backoff: Backoff | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.client = client
        self.poll_period_s = float(poll_period_s)
        self.status_period_s = float(status_period_s)
        self.backoff = backoff or Backoff()
        self._clock = clock
        self._lock = threading.Lock()  # guards the fields below; never held during bus I/O
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._desired: list[int] | None = None
        self._applied: list[int] | None = None
        self._readback: list[int] | None = None
        self._restarted = False
        self._state = LinkState.RUNNING
        self._message = "running"
        self._restarts = 0
        self._thread: threading.Thread | None = None
        now = clock()
        self._next_poll_s = now
        self._next_status_s = now + self.status_period_s
        self._next_attempt_s = now

    # --- the node's side: never waits on the bus --------------------------------------------
    def start(self) -> TerminalLink:
        if self._thread is not None:
            raise BhaError("terminal link already started")
        self._thread = threading.Thread(target=self._run, name="bha-terminal-link", daemon=True)
        self._thread.start()
        return self

    def submit(self, values_mbar: Sequence[int]) -> None:
        """The set-point to apply (8 integer mbar, terminal order); replaces any not yet sent."""
        with self._lock:
            self._desired = list(values_mbar)
        self._wake.set()

    def take_readback(self) -> list[int] | None:
        """The newest read pressures (mbar, terminal order) since the last call, or None."""
        with self._lock:
            values, self._readback = self._readback, None
            return values

    def take_restarted(self) -> bool:
        """True once after each closed-loop restart (the terminal is vented at 0 mbar then);
        older set-points are dropped and new ones are applied from this call on."""
        with self._lock:
            restarted, self._restarted = self._restarted, False
            if restarted:
                self._desired = None
            return restarted

    def status(self) -> LinkStatus:
        with self._lock:
            return LinkStatus(self._state, self._message, self._restarts,
                              0 if self._state is LinkState.RUNNING else self.backoff.failed)

    def rearm(self) -> None:
        """After `failed`: start probing again with a fresh back-off."""
        with self._lock:
            if self._state is LinkState.FAILED:
                self.backoff.reset()
                self._set(LinkState.NO_REPLY, "probing again (re-armed)")
                self._next_attempt_s = self._clock()
        self._wake.set()

    def stop(self) -> None:
        """Stop the worker and wait for it (at most one request's time-outs); idempotent.
        The client stays open: its owner vents and closes it."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        with self._lock:
            self._set(LinkState.CLOSED, "closed")

    # --- the worker -------------------------------------------------------------------------
    def _set(self, state: LinkState, message: str) -> None:
        self._state, self._message = state, message

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                wait = self.step()
                self._wake.wait(wait)
                self._wake.clear()
        except BaseException as exc:
            # A bug must not leave a dead link that diagnostics call healthy.
            with self._lock:
                self._set(LinkState.FAILED, f"link worker stopped: {type(exc).__name__}: {exc}")
            raise

    def step(self) -> float:
        """One round of the worker: at most one piece of bus I/O; return how long to sleep, s.
        Public so that tests can drive the link without its thread."""
        now = self._clock()
        with self._lock:
            state = self._state
        if state is LinkState.RUNNING:
            return self._step_running(now)
        if state in (LinkState.NO_REPLY, LinkState.RESTARTING):
            with self._lock:
                due_s = self._next_attempt_s
            if now < due_s:
                return min(_IDLE_WAIT_S, due_s - now)
            if state is LinkState.NO_REPLY:
                self._probe()
            else:
                self._restart()
            return 0.0
        return _IDLE_WAIT_S

    def _step_running(self, now: float) -> float:
        with self._lock:
            desired = None if self._restarted else self._desired
            send = desired is not None and desired != self._applied
        try:
            if send:
                assert desired is not None
                self.client.set_pressures_mbar(desired)
                with self._lock:
                    self._applied = desired
                return 0.0
            if now >= self._next_poll_s:
                self._next_poll_s = now + self.poll_period_s
                values = self.client.get_pressures_mbar()
                with self._lock:
                    self._readback = values
                return 0.0
            if now >= self._next_status_s:
                self._next_status_s = now + self.status_period_s
                if not self.client.status().closed_loop_on:
                    self._enter_restart("the terminal reports its closed loop off")
                return 0.0
        except ErrorReply as exc:
            # Refused: most often because the loop is off (a power cycle); ask at once.
            self._lost(f"{exc}", probe_now=True)
            return 0.0
        except TransportError as exc:
            self._lost(f"{exc}", probe_now=False)
            return 0.0
        return max(0.0, min(_IDLE_WAIT_S, self._next_poll_s - now, self._next_status_s - now))

    def _lost(self, why: str, *, probe_now: bool) -> None:
        with self._lock:
            self._applied = None  # re-send the set-point once the terminal is back
            self.backoff.reset()
            self._set(LinkState.NO_REPLY, f"terminal not answering: {why}")
            self._next_attempt_s = self._clock() + (0.0 if probe_now else self.backoff.first_s)

    def _schedule_retry(self, message: str) -> None:
        with self._lock:
            delay = self.backoff.fail()
            if self.backoff.spent:
                self._set(LinkState.FAILED, f"gave up after {self.backoff.failed} attempts: {message}")
            else:
                self._message = f"{message}; attempt {self.backoff.failed + 1} in {delay:.1f} s"
                self._next_attempt_s = self._clock() + delay

    def _probe(self) -> None:
        try:
            status = self.client.status()
        except TransportError as exc:
            self._schedule_retry(f"terminal not answering: {exc}")
            return
        if status.closed_loop_on:
            with self._lock:
                self.backoff.reset()
                self._set(LinkState.RUNNING, "running (terminal answered again)")
        else:
            self._enter_restart("the terminal reports its closed loop off")

    def _enter_restart(self, why: str) -> None:
        with self._lock:
            self._applied = None
            self.backoff.reset()
            self._set(LinkState.RESTARTING, f"{why}: restarting it")
            self._next_attempt_s = self._clock()

    def _restart(self) -> None:
        try:
            self.client.start_closed_loop()
            self.client.vent()
        except TransportError as exc:
            self._schedule_retry(f"restart of the closed loop failed: {exc}")
            return
        with self._lock:
            self._applied = [0] * TERMINAL_CHANNELS  # the vent just sent
            self._restarted = True
            self._restarts += 1
            self.backoff.reset()
            self._set(LinkState.RUNNING, f"running (closed loop restarted, {self._restarts} so far)")
