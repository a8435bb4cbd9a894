"""The valve terminal's pressure read-back as the host receives it.

The terminal reports each channel's measured pressure as an integer number of mbar; the
host polls it at a fixed rate, and the reply reflects the pressure a little while ago
(sensor filtering and the bus round trip). Modelled as: the true pressure, `delay_s` old,
plus Gaussian noise (standard deviation `noise_mbar`), rounded to `resolution_mbar`,
reported at `rate_hz`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.sensors.sampling import DelayedSampler

PA_PER_MBAR = 100.0


@dataclass(frozen=True)
class PressureReadbackSpec:
    """Figures of the read-back; defaults from the hardware description (20 Hz polling,
    1 mbar integer values), noise and delay are estimates."""

    rate_hz: float = 20.0
    resolution_mbar: float = 1.0
    noise_mbar: float = 2.0
    delay_s: float = 0.02

    def validate(self) -> None:
        for name, lo in (("rate_hz", 0.0), ("resolution_mbar", 0.0)):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > lo):
                raise ValueError(f"pressure read-back {name} = {v}: must be finite and > {lo:g}")
        for name in ("noise_mbar", "delay_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"pressure read-back {name} = {v}: must be finite and >= 0")


class PressureReadback:
    """Turns the true bellows pressures (Pa) into the terminal's reports (Pa, whole
    multiples of the resolution)."""

    def __init__(self, spec: PressureReadbackSpec, seed: int | None = 0) -> None:
        spec.validate()
        self.spec = spec
        self.sampler = DelayedSampler(spec.rate_hz, spec.delay_s)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self.sampler.reset()

    def quantise(self, pressures_pa: np.ndarray) -> np.ndarray:
        """Noise and rounding of one report, Pa in, Pa out."""
        mbar = np.asarray(pressures_pa, float) / PA_PER_MBAR
        if self.spec.noise_mbar > 0:
            mbar = mbar + self.rng.normal(0.0, self.spec.noise_mbar, mbar.shape)
        step = self.spec.resolution_mbar
        return np.round(mbar / step) * step * PA_PER_MBAR

    def offer(self, time_s: float, true_pressures_pa: np.ndarray) -> np.ndarray | None:
        """Offer the true pressures at `time_s`; the report (Pa) when one is due, else None."""
        delayed = self.sampler.offer(time_s, true_pressures_pa)
        return None if delayed is None else self.quantise(delayed)
