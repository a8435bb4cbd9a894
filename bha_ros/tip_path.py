"""The tip's recent path for drawing (pure): the last `duration_s` of points, thinned.

A point is kept only once the tip has moved `min_step_m` from the last kept one, so a
resting arm does not fill the buffer and a viewer gets a short line strip.
"""
from __future__ import annotations

from collections import deque

import numpy as np


class TipPath:
    def __init__(self, duration_s: float = 10.0, min_step_m: float = 5e-4) -> None:
        self.duration_s = duration_s
        self.min_step_m = min_step_m
        self._points: deque[tuple[float, np.ndarray]] = deque()

    def add(self, time_s: float, tip_m: np.ndarray) -> None:
        """A measured tip position (m) at `time_s`; old points beyond the window drop out."""
        tip = np.asarray(tip_m, float)
        if not self._points or np.linalg.norm(tip - self._points[-1][1]) >= self.min_step_m:
            self._points.append((time_s, tip.copy()))
        while self._points and self._points[0][0] < time_s - self.duration_s:
            self._points.popleft()

    def points(self) -> list[np.ndarray]:
        """The kept positions, oldest first, m."""
        return [p for _, p in self._points]
