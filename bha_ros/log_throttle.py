"""Per-message warnings without log floods (pure: no rclpy).

A node that warns on every bad message writes 100 lines a second under a 100 Hz bad
publisher, and the one line that matters scrolls away. `LogThrottle` passes the first
warning of each reason at once, then counts the repeats and writes one summary per reason
at most every `period_s` (from the next repeat, or from `flush()` on a timer once repeats
stop). The exact counts belong on /diagnostics; the log says that it keeps happening.

It is the one way the nodes throttle their warnings: rclpy's `throttle_duration_sec` drops
the repeats without saying how many there were.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

DEFAULT_PERIOD_S = 5.0


@dataclass
class _Repeats:
    last_written_s: float
    count: int = 0  # repeats since the last written line
    latest: str = ""


class LogThrottle:
    """Write `message` via `write` the first time a reason occurs, then summaries.

    `clock` returns seconds (monotonic wall time by default: a paused simulation must not
    stop the summaries). Thread-safe: a node's worker thread may warn while its timer
    flushes.
    """

    def __init__(self, write: Callable[[str], object], period_s: float = DEFAULT_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.write = write
        self.period_s = period_s
        self.clock = clock
        self._reasons: dict[str, _Repeats] = {}
        self._lock = threading.Lock()

    def warn(self, reason: str, message: str) -> None:
        """One occurrence of `reason`; `message` describes this one."""
        with self._lock:
            now = self.clock()
            repeats = self._reasons.get(reason)
            if repeats is None:
                self._reasons[reason] = _Repeats(last_written_s=now)
                self.write(message)
                return
            repeats.count += 1
            repeats.latest = message
            if now - repeats.last_written_s >= self.period_s:
                self._summarise(repeats, now)

    def flush(self) -> None:
        """Write the summaries that are due (call it from a timer, e.g. at 1 Hz)."""
        with self._lock:
            now = self.clock()
            for repeats in self._reasons.values():
                if repeats.count and now - repeats.last_written_s >= self.period_s:
                    self._summarise(repeats, now)

    def _summarise(self, repeats: _Repeats, now: float) -> None:
        self.write(f"{repeats.count} more in the last {now - repeats.last_written_s:.1f} s, latest: {repeats.latest}")
        repeats.count, repeats.last_written_s = 0, now
