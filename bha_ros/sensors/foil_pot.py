"""The board's foil potentiometer (the vendor's `foilPot`): gripper opening to ADC counts and back.

What it measures is not documented; ASSUMED here (docs/hardware.md): a resistive flex ("foil")
sensor along one gripper finger in a voltage divider, so its wiper voltage follows the finger's
bend, i.e. the gripper's opening between the fingertips. Known: the LPC board reads it with
the string pots on the same 10-bit ADC on a 5 V reference (volts = counts * 5 / 1023), raw and
uncalibrated. Assumed: a linear law between two calibration readings,

    opening = open_opening_m * (V - closed_volts) / (open_volts - closed_volts)

taken with the fingers closed (opening 0) and at a measured opening `open_opening_m`
(`calibrate_foil_pot`). The sensor model runs it backwards (true opening -> volts -> counts),
adds noise in counts, rounds and clips at the ADC's ends, like the string pots.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bha_ros.sensors.sampling import DelayedSampler
from bha_ros.sensors.string_pots import ADC_FULL_SCALE_V, ADC_MAX_COUNTS

# Two calibration readings closer than this (counts) give no usable gain.
MIN_CALIBRATION_SPAN_COUNTS = 20.0


@dataclass(frozen=True)
class FoilPotCalibration:
    """Linear calibration of the foil pot.

    Attributes:
        closed_volts: wiper voltage with the fingers closed (opening 0 m), V.
        open_volts: wiper voltage at `open_opening_m`, V (either side of closed_volts).
        open_opening_m: the opening of the second reading, m (> 0).
        adc_full_scale_v, adc_max_counts: the ADC (volts = counts * full_scale / max_counts).
    """

    closed_volts: float
    open_volts: float
    open_opening_m: float
    adc_full_scale_v: float = ADC_FULL_SCALE_V
    adc_max_counts: int = ADC_MAX_COUNTS

    def __post_init__(self) -> None:
        if not (self.adc_full_scale_v > 0 and self.adc_max_counts > 0):
            raise ValueError(f"foil pot ADC: full scale {self.adc_full_scale_v} V and max counts "
                             f"{self.adc_max_counts} must be > 0")
        for name in ("closed_volts", "open_volts"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= self.adc_full_scale_v):
                raise ValueError(f"foil pot {name} = {v} V: allowed 0 .. {self.adc_full_scale_v:g} V")
        if not (math.isfinite(self.open_opening_m) and self.open_opening_m > 0):
            raise ValueError(f"foil pot open_opening = {self.open_opening_m} m: must be finite and > 0")
        if abs(self.open_volts - self.closed_volts) < MIN_CALIBRATION_SPAN_COUNTS * self.volts_per_count:
            raise ValueError(f"foil pot open_volts {self.open_volts} V and closed_volts {self.closed_volts} V: "
                             f"need >= {MIN_CALIBRATION_SPAN_COUNTS:g} counts apart")

    @property
    def volts_per_count(self) -> float:
        return self.adc_full_scale_v / self.adc_max_counts

    @property
    def metres_per_volt(self) -> float:
        """Gain of the law, m/V (negative when the voltage falls as the gripper opens)."""
        return self.open_opening_m / (self.open_volts - self.closed_volts)

    def volts(self, counts: float) -> float:
        """Wiper voltage of a raw reading, V."""
        return float(counts) * self.volts_per_count

    def opening_m(self, counts: float) -> float:
        """Calibrated gripper opening (m) from a raw reading (any real value; not clipped)."""
        return (self.volts(counts) - self.closed_volts) * self.metres_per_volt

    def counts(self, opening_m: float) -> float:
        """Ideal (unrounded, unclipped) counts of this opening, m."""
        return (self.closed_volts + float(opening_m) / self.metres_per_volt) / self.volts_per_count


def calibrate_foil_pot(closed_counts: float, open_counts: float, open_opening_m: float,
                       adc_full_scale_v: float = ADC_FULL_SCALE_V,
                       adc_max_counts: int = ADC_MAX_COUNTS) -> FoilPotCalibration:
    """The calibration from two mean raw readings: fingers closed, and at `open_opening_m`
    (measured between the fingertips, m).

    Raises:
        ValueError: readings outside the ADC, too close together, or an opening not > 0 (names them).
    """
    for name, c in (("closed_counts", closed_counts), ("open_counts", open_counts)):
        if not (math.isfinite(c) and 0 <= c <= adc_max_counts):
            raise ValueError(f"foil pot {name} = {c}: allowed 0 .. {adc_max_counts}")
    volts_per_count = adc_full_scale_v / adc_max_counts
    return FoilPotCalibration(closed_counts * volts_per_count, open_counts * volts_per_count, open_opening_m,
                              adc_full_scale_v, adc_max_counts)


@dataclass(frozen=True)
class FoilPotSpec:
    """Figures of the read-out: the ADC from the hardware description (it streams with the
    string pots); rate, noise and delay are estimates."""

    rate_hz: float = 20.0
    noise_counts: float = 0.5
    delay_s: float = 0.0

    def validate(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"foil pot rate = {self.rate_hz} Hz: must be finite and > 0")
        for name in ("noise_counts", "delay_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"foil pot {name} = {v}: must be finite and >= 0")


class FoilPot:
    """True gripper opening (m) -> raw counts (int) as the board reports them."""

    def __init__(self, calibration: FoilPotCalibration, spec: FoilPotSpec, seed: int | None = 0) -> None:
        spec.validate()
        self.calibration = calibration
        self.spec = spec
        self.sampler = DelayedSampler(spec.rate_hz, spec.delay_s)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self.sampler.reset()

    def read(self, opening_m: float) -> int:
        """One reading of this true opening: whole counts, clipped to the ADC's range."""
        ideal = self.calibration.counts(opening_m)
        if self.spec.noise_counts > 0:
            ideal += float(self.rng.normal(0.0, self.spec.noise_counts))
        return int(np.clip(np.round(ideal), 0, self.calibration.adc_max_counts))

    def offer(self, time_s: float, opening_m: float) -> int | None:
        """Offer the true opening at `time_s`; raw counts when a reading is due, else None."""
        delayed = self.sampler.offer(time_s, np.array([opening_m]))
        return None if delayed is None else self.read(float(delayed[0]))
