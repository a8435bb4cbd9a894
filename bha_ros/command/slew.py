"""Rate limiting of the pressure command, per channel.

The output moves toward the target by at most ``rate_pa_per_s * dt`` on every channel, where
dt is the time since the previous update. Call `update` periodically (not only when a new
set-point arrives), or a large step would stop partway.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bha_ros.errors import BhaError

# 0.5 bar per 50 ms, the rate a known controller of this arm used.
DEFAULT_SLEW_RATE_PA_PER_S = 0.5e5 / 0.05


class SlewLimiter:
    """Limits how fast each channel's command may change, Pa/s.

    Args:
        rate_pa_per_s: largest allowed change per second on any one channel, Pa/s.
        initial_pa: output before the first update (default: all channels at 0 Pa, vented),
            one value per channel.
        channels: number of channels when ``initial_pa`` is not given.
    """

    def __init__(self, rate_pa_per_s: float = DEFAULT_SLEW_RATE_PA_PER_S,
                 initial_pa: Sequence[float] | None = None, channels: int = 6) -> None:
        rate = float(rate_pa_per_s)
        if not math.isfinite(rate) or rate <= 0:
            raise BhaError(f"slew rate = {rate_pa_per_s} Pa/s: must be a finite value > 0")
        self.rate_pa_per_s = rate
        self._output = (np.zeros(channels) if initial_pa is None
                        else np.array(initial_pa, dtype=float).reshape(-1))
        self._last_s: float | None = None

    @property
    def output(self) -> np.ndarray:
        """The current limited command, Pa (a copy)."""
        return self._output.copy()

    def reset(self, output_pa: Sequence[float] | np.ndarray, now_s: float) -> None:
        """Jump to ``output_pa`` at ``now_s`` without limiting (e.g. after an emergency vent)."""
        values = np.array(output_pa, dtype=float).reshape(-1)
        self._check_shape(values)
        self._output = values
        self._last_s = float(now_s)

    def update(self, target_pa: Sequence[float] | np.ndarray, now_s: float) -> np.ndarray:
        """Move toward ``target_pa`` by what the rate allows since the last call; return the
        new output (Pa). The first call only anchors the time. A clock that goes backwards
        (e.g. a restarted simulation clock) re-anchors without moving."""
        target = np.asarray(target_pa, dtype=float).reshape(-1)
        self._check_shape(target)
        now = float(now_s)
        dt = 0.0 if self._last_s is None else max(0.0, now - self._last_s)
        self._last_s = now
        step = self.rate_pa_per_s * dt
        delta = target - self._output
        # Land exactly on the target once it is within reach (no floating-point residue).
        self._output = np.where(np.abs(delta) <= step, target,
                                self._output + np.clip(delta, -step, step))
        return self._output.copy()

    def settled(self, target_pa: Sequence[float]) -> bool:
        """True when the output equals ``target_pa`` on every channel."""
        return bool(np.array_equal(self._output, np.asarray(target_pa, dtype=float)))

    def _check_shape(self, values: np.ndarray) -> None:
        if values.shape != self._output.shape:
            raise BhaError(f"slew limiter: {values.size} values given, it limits "
                           f"{self._output.size} channels")
