"""Stale-command watchdog: trips when no set-point has arrived for ``timeout_s``.

Before the first set-point there is nothing stale to guard (the initial command is the vented
state), so the watchdog only arms on the first `feed`. Once tripped it stays tripped until
the next `feed`. The action (hold the last command, or vent to 0 Pa) is carried here for the
gateway to apply; venting is the default, as the vendor's own daemon zeroes all set-points
when its client goes away.
"""
from __future__ import annotations

import math
from enum import StrEnum

from bha_ros.errors import BhaError

DEFAULT_WATCHDOG_TIMEOUT_S = 1.0


class WatchdogAction(StrEnum):
    """What the gateway does when the watchdog trips."""

    HOLD = "hold"  # keep the last valid command
    VENT = "vent"  # command 0 Pa on every channel

    @classmethod
    def parse(cls, text: str) -> WatchdogAction:
        """The action named ``text`` (``hold`` or ``vent``).

        Raises:
            BhaError: any other text.
        """
        try:
            return cls(text)
        except ValueError:
            allowed = ", ".join(a.value for a in cls)
            raise BhaError(f"watchdog_action = {text!r}: allowed: {allowed}") from None


class Watchdog:
    """Trips after ``timeout_s`` without a `feed`.

    Args:
        timeout_s: longest allowed gap between set-points, s (> 0).
        action: what the gateway should do on a trip.
    """

    def __init__(self, timeout_s: float = DEFAULT_WATCHDOG_TIMEOUT_S,
                 action: WatchdogAction = WatchdogAction.VENT) -> None:
        timeout = float(timeout_s)
        if not math.isfinite(timeout) or timeout <= 0:
            raise BhaError(f"watchdog_timeout = {timeout_s} s: must be a finite value > 0")
        self.timeout_s = timeout
        self.action = WatchdogAction(action)
        self.trip_count = 0
        self.last_feed_s: float | None = None
        self.tripped_at_s: float | None = None

    @property
    def tripped(self) -> bool:
        return self.tripped_at_s is not None

    def feed(self, now_s: float) -> bool:
        """Record a valid set-point at ``now_s``; return True if this ends a trip."""
        was_tripped = self.tripped
        self.last_feed_s = float(now_s)
        self.tripped_at_s = None
        return was_tripped

    def check(self, now_s: float) -> bool:
        """True while tripped: more than ``timeout_s`` since the last feed (the first check
        past the time-out counts one trip)."""
        if self.last_feed_s is None:
            return False
        if not self.tripped and now_s - self.last_feed_s > self.timeout_s:
            self.tripped_at_s = float(now_s)
            self.trip_count += 1
        return self.tripped

    def age_s(self, now_s: float) -> float | None:
        """Seconds since the last set-point, or None before the first."""
        return None if self.last_feed_s is None else float(now_s) - self.last_feed_s

    def counters(self) -> dict[str, int]:
        return {"watchdog_trips": self.trip_count, "watchdog_tripped": int(self.tripped)}
