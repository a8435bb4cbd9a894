"""Periodic sampling of a signal seen through a transport delay.

A sensor reports at a fixed rate the value its input had `delay_s` earlier. The input is
offered at the simulator's step times; `DelayedSampler` keeps just enough history to look
back by the delay and says when the next report is due.
"""
from __future__ import annotations

from collections import deque

import numpy as np


class DelayedSampler:
    """Sample-and-hold at `rate_hz` of the input delayed by `delay_s` (both in s of the
    caller's clock, normally simulated time).

    Args:
        rate_hz: reports per second, > 0.
        delay_s: how old the reported value is, >= 0 (rounded down to the offered times).
    """

    def __init__(self, rate_hz: float, delay_s: float) -> None:
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be finite and > 0, got {rate_hz}")
        if not (np.isfinite(delay_s) and delay_s >= 0):
            raise ValueError(f"delay_s must be finite and >= 0, got {delay_s}")
        self.period_s = 1.0 / float(rate_hz)
        self.delay_s = float(delay_s)
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._next_s: float | None = None

    def reset(self) -> None:
        self._history.clear()
        self._next_s = None

    def offer(self, time_s: float, value: np.ndarray) -> np.ndarray | None:
        """Record the input at `time_s`; return the delayed value if a report is due now,
        else None. Times must not decrease (a reset starts over)."""
        self._history.append((float(time_s), np.array(value, dtype=float)))
        # Keep the newest entry that is at least `delay_s` old, and everything after it.
        while len(self._history) > 1 and self._history[1][0] <= time_s - self.delay_s + 1e-12:
            self._history.popleft()
        if self._next_s is None:
            self._next_s = float(time_s)
        if time_s + 1e-9 < self._next_s:
            return None
        # Several periods may have passed (a coarse caller): report once, keep the phase.
        self._next_s += self.period_s * max(1, int(np.floor((time_s - self._next_s) / self.period_s + 1e-9)) + 1)
        return self._history[0][1].copy()
