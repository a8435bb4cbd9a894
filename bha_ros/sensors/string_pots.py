"""String potentiometers on the bellows: lengths to ADC counts and back.

Each pot's wiper voltage is read by a 10-bit ADC on a 5 V reference (volts = counts * 5 /
1023). A per-pot linear calibration maps volts to the bellows length:
    L = L_rest + (V - V0) * gain
with L_rest the length at rest (m), V0 the voltage at rest (V) and gain in m/V. The
sensor model runs that backwards (true length -> volts -> counts), adds noise in counts,
rounds to whole counts and optionally clips at the ADC's ends of travel (0 and 1023).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.sensors.sampling import DelayedSampler

ADC_MAX_COUNTS = 1023
ADC_FULL_SCALE_V = 5.0


@dataclass(frozen=True)
class PotCalibration:
    """Calibration of a set of pots (one entry per bellows, in `names` order).

    Attributes:
        names: bellows names, e.g. s1_b1.
        rest_length_m: L_rest per pot, m.
        rest_volts: V0 per pot, V.
        gain_m_per_v: gain per pot, m/V (> 0).
        adc_full_scale_v, adc_max_counts: the ADC (volts = counts * full_scale / max_counts).
    """

    names: tuple[str, ...]
    rest_length_m: np.ndarray
    rest_volts: np.ndarray
    gain_m_per_v: np.ndarray
    adc_full_scale_v: float = ADC_FULL_SCALE_V
    adc_max_counts: int = ADC_MAX_COUNTS

    def __post_init__(self) -> None:
        n = len(self.names)
        for name in ("rest_length_m", "rest_volts", "gain_m_per_v"):
            v = np.asarray(getattr(self, name), float)
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise ValueError(f"pot calibration {name}: need {n} finite values, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if np.any(self.gain_m_per_v <= 0):
            raise ValueError(f"pot calibration gain_m_per_v: {self.gain_m_per_v.tolist()} must all be > 0")
        if not (self.adc_full_scale_v > 0 and self.adc_max_counts > 0):
            raise ValueError("pot calibration: ADC full scale and counts must be > 0")

    @property
    def volts_per_count(self) -> float:
        return self.adc_full_scale_v / self.adc_max_counts

    @property
    def metres_per_count(self) -> np.ndarray:
        """Length resolution of each pot, m per count."""
        return self.gain_m_per_v * self.volts_per_count

    def lengths_m(self, counts: np.ndarray) -> np.ndarray:
        """Calibrated lengths (m) from raw counts (any real values)."""
        volts = np.asarray(counts, float) * self.volts_per_count
        return self.rest_length_m + (volts - self.rest_volts) * self.gain_m_per_v

    def counts(self, lengths_m: np.ndarray) -> np.ndarray:
        """Ideal (unrounded, unclipped) counts of these lengths, m."""
        volts = self.rest_volts + (np.asarray(lengths_m, float) - self.rest_length_m) / self.gain_m_per_v
        return volts / self.volts_per_count


@dataclass(frozen=True)
class PotSensorSpec:
    """Figures of the pot read-out. Resolution (10 bits on 5 V) from the hardware
    description; rate, noise and delay are estimates."""

    rate_hz: float = 50.0
    noise_counts: float = 0.5
    delay_s: float = 0.0
    saturate: bool = True

    def validate(self) -> None:
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"pot rate_hz = {self.rate_hz}: must be finite and > 0")
        for name in ("noise_counts", "delay_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"pot {name} = {v}: must be finite and >= 0")


class StringPots:
    """True bellows lengths (m) -> raw counts (integers) as the pot driver reads them."""

    def __init__(self, calibration: PotCalibration, spec: PotSensorSpec, seed: int | None = 0) -> None:
        spec.validate()
        self.calibration = calibration
        self.spec = spec
        self.sampler = DelayedSampler(spec.rate_hz, spec.delay_s)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self.sampler.reset()

    def read(self, lengths_m: np.ndarray) -> np.ndarray:
        """One reading of these true lengths: integer counts (int64 array)."""
        ideal = self.calibration.counts(lengths_m)
        if self.spec.noise_counts > 0:
            ideal = ideal + self.rng.normal(0.0, self.spec.noise_counts, ideal.shape)
        counts = np.round(ideal)
        if self.spec.saturate:
            counts = np.clip(counts, 0, self.calibration.adc_max_counts)
        return counts.astype(np.int64)

    def offer(self, time_s: float, lengths_m: np.ndarray) -> np.ndarray | None:
        """Offer the true lengths at `time_s`; raw counts when a reading is due, else None."""
        delayed = self.sampler.offer(time_s, lengths_m)
        return None if delayed is None else self.read(delayed)
