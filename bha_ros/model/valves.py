"""The valve terminal's pressure response as the simulator sees it.

The real terminal runs its own closed pressure loop, so the measured pressure follows a
set-point with a lag. Modelled per channel as a first-order lag (time constant tau) whose
rate of change is capped (rate limit), integrated exactly for the lag over each step.
"""
from __future__ import annotations

import numpy as np


class ValveModel:
    """First-order lag with rate limit, vectorised over channels.

    Args:
        channels: number of channels.
        time_constant_s: lag time constant, s; 0 means the pressure follows the command at once.
        rate_limit_pa_per_s: largest |dp/dt|, Pa/s; 0 means no limit.
    """

    def __init__(self, channels: int, time_constant_s: float, rate_limit_pa_per_s: float) -> None:
        if time_constant_s < 0 or not np.isfinite(time_constant_s):
            raise ValueError(f"time_constant_s must be >= 0, got {time_constant_s}")
        if rate_limit_pa_per_s < 0 or not np.isfinite(rate_limit_pa_per_s):
            raise ValueError(f"rate_limit_pa_per_s must be >= 0, got {rate_limit_pa_per_s}")
        self.time_constant_s = float(time_constant_s)
        self.rate_limit_pa_per_s = float(rate_limit_pa_per_s)
        self.pressure_pa = np.zeros(channels)

    def reset(self, pressure_pa: np.ndarray | None = None) -> None:
        self.pressure_pa = np.zeros_like(self.pressure_pa) if pressure_pa is None else np.array(pressure_pa, float)

    def step(self, command_pa: np.ndarray, dt_s: float) -> np.ndarray:
        """Advance by dt_s towards `command_pa`; returns the new measured pressure, Pa."""
        command = np.asarray(command_pa, float)
        if self.time_constant_s > 0:
            target = command + (self.pressure_pa - command) * np.exp(-dt_s / self.time_constant_s)
        else:
            target = command
        delta = target - self.pressure_pa
        if self.rate_limit_pa_per_s > 0:
            cap = self.rate_limit_pa_per_s * dt_s
            delta = np.clip(delta, -cap, cap)
        self.pressure_pa = self.pressure_pa + delta
        return self.pressure_pa.copy()
