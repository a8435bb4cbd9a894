"""Real-time pacing of a fixed-step simulation: how many steps are due now.

The simulation keeps ``sim_s = sim0 + real_time_factor * (wall_s - wall0)`` from an anchor
(wall0, sim0). At most one publish period of steps is due per call, so the caller handles
its inputs in between; a simulation that has fallen more than ``max_catch_up_periods``
publish periods behind (counted in simulated or in wall time, whichever is longer) gives up
catching up and re-anchors (a stall must not turn into a long burst of steps). Times are
passed in (s), so tests use a fake clock.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from bha_ros.errors import BhaError

DEFAULT_MAX_CATCH_UP_PERIODS = 5


@dataclass(frozen=True)
class StepsDue:
    """The answer of `RealTimePacer.due`: steps to take now, and whether the pacer had to
    re-anchor because the simulation could not keep up."""

    steps: int
    overrun: bool


class RealTimePacer:
    """Steps due for a simulation of step ``dt_s`` published every ``steps_per_publish`` steps.

    Args:
        dt_s: integration step, s (simulated).
        steps_per_publish: steps per publish period (the most that is due per call).
        real_time_factor: simulated s per wall s; 0 = as fast as possible (always a full period).
        max_catch_up_periods: publish periods of lag after which the pacer re-anchors.
    """

    def __init__(self, dt_s: float, steps_per_publish: int, real_time_factor: float,
                 max_catch_up_periods: int = DEFAULT_MAX_CATCH_UP_PERIODS) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise BhaError(f"pacer dt = {dt_s} s: must be finite and > 0")
        if steps_per_publish < 1 or max_catch_up_periods < 1:
            raise BhaError(f"pacer steps_per_publish = {steps_per_publish}, max_catch_up_periods = "
                           f"{max_catch_up_periods}: both must be >= 1")
        self.dt_s = float(dt_s)
        self.steps_per_publish = int(steps_per_publish)
        self.max_catch_up_periods = int(max_catch_up_periods)
        self.real_time_factor = 0.0
        self.set_real_time_factor(real_time_factor)
        self._wall0 = 0.0
        self._sim0 = 0.0

    def set_real_time_factor(self, real_time_factor: float) -> None:
        """Change the factor (re-`anchor` afterwards, or the lag jumps)."""
        if not (math.isfinite(real_time_factor) and real_time_factor >= 0):
            raise BhaError(f"real_time_factor = {real_time_factor}: must be finite and >= 0")
        self.real_time_factor = float(real_time_factor)

    def anchor(self, wall_s: float, sim_s: float) -> None:
        """Start pacing from simulated time ``sim_s`` at wall time ``wall_s``."""
        self._wall0 = float(wall_s)
        self._sim0 = float(sim_s)

    def lag_s(self, wall_s: float, sim_s: float) -> float:
        """How far the simulation is behind where pacing wants it, simulated s (< 0: ahead)."""
        return self._sim0 + self.real_time_factor * (wall_s - self._wall0) - sim_s

    def due(self, wall_s: float, sim_s: float) -> StepsDue:
        """Steps to take now, at wall time ``wall_s`` with the simulation at ``sim_s``."""
        rtf = self.real_time_factor
        if rtf == 0:
            return StepsDue(self.steps_per_publish, False)
        behind = self.lag_s(wall_s, sim_s)
        period_s = self.steps_per_publish * self.dt_s
        overrun = behind > self.max_catch_up_periods * period_s * max(1.0, rtf)
        if overrun:
            # One full period now, then paced from here: the lag before the stall is dropped.
            self.anchor(wall_s, sim_s)
            return StepsDue(self.steps_per_publish, True)
        # The small epsilon keeps a lag of exactly n steps from rounding down to n - 1.
        steps = int(behind / self.dt_s + 1e-9) if behind > 0 else 0
        return StepsDue(min(self.steps_per_publish, steps), False)
