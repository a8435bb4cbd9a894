"""Computing a string-pot calibration from readings at rest (pure code).

V0 is the mean voltage of each pot with the arm vented; L_rest its length then (measured by
hand, or the config's). The gain either comes from the pot's travel specification (metres
of string per volt of wiper travel) or from a second length the user measures with the pot
reading there: gain = (L_ref - L_rest) / (V_ref - V0).
"""
from __future__ import annotations

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.sensors.string_pots import PotCalibration

# A reference length closer than this to rest (in counts) gives no usable gain.
MIN_REFERENCE_SPAN_COUNTS = 20.0


def mean_counts(readings: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Mean of (n, pots) raw counts; refuses readings that do not hold still (std > 3 counts)
    or sit at an end of the ADC (a pot off its travel)."""
    r = np.asarray(readings, float)
    if r.ndim != 2 or r.shape[1] != len(names) or r.shape[0] < 1:
        raise BhaError(f"pot readings: need (samples, {len(names)}) counts, got shape {r.shape}")
    spread = r.std(axis=0)
    for name, s in zip(names, spread):
        if s > 3.0:
            raise BhaError(f"pot {name}: readings spread {s:.1f} counts (> 3): the arm is moving; wait and retry")
    return r.mean(axis=0)


def calibrate(base: PotCalibration, rest_counts: np.ndarray, rest_length_m: np.ndarray,
              gain_m_per_v: np.ndarray | None = None, reference_counts: np.ndarray | None = None,
              reference_length_m: np.ndarray | None = None) -> PotCalibration:
    """A new calibration: V0 from `rest_counts` (per pot, mean counts at rest), L_rest given,
    and the gain given (`gain_m_per_v`, from the travel specification) or from a reference
    reading (`reference_counts` at `reference_length_m`). `base` supplies names and ADC.

    Raises:
        BhaError: neither or both gain sources, a length not > 0, a reference too close to rest
            or giving a gain <= 0 (names the pot and the values).
    """
    names = base.names
    rest_length = np.asarray(rest_length_m, float)
    if rest_length.shape != (len(names),) or np.any(~np.isfinite(rest_length)) or np.any(rest_length <= 0):
        raise BhaError(f"rest lengths: need {len(names)} positive lengths in m, got {rest_length_m!r}")
    v0 = np.asarray(rest_counts, float) * base.volts_per_count
    if (gain_m_per_v is None) == (reference_counts is None):
        raise BhaError("pot gain: give either the travel specification or a reference reading, not both or none")
    if gain_m_per_v is not None:
        gain = np.broadcast_to(np.asarray(gain_m_per_v, float), (len(names),)).copy()
        if np.any(~np.isfinite(gain)) or np.any(gain <= 0):
            raise BhaError(f"pot gain from the travel specification: {gain.tolist()} m/V must be > 0")
    else:
        ref_len = np.asarray(reference_length_m, float)
        ref_counts = np.asarray(reference_counts, float)
        if ref_len.shape != (len(names),) or np.any(~np.isfinite(ref_len)) or np.any(ref_len <= 0):
            raise BhaError(f"reference lengths: need {len(names)} positive lengths in m, got {reference_length_m!r}")
        span = ref_counts - np.asarray(rest_counts, float)
        gain = np.empty(len(names))
        for i, name in enumerate(names):
            if abs(span[i]) < MIN_REFERENCE_SPAN_COUNTS:
                raise BhaError(f"pot {name}: reference reading only {span[i]:.1f} counts from rest "
                               f"(need >= {MIN_REFERENCE_SPAN_COUNTS:g}): pressurise that bellows further")
            gain[i] = (ref_len[i] - rest_length[i]) / (span[i] * base.volts_per_count)
            if not gain[i] > 0:
                raise BhaError(f"pot {name}: reference length {ref_len[i]:.4f} m vs rest {rest_length[i]:.4f} m "
                               f"over {span[i]:.1f} counts gives gain {gain[i]:.4g} m/V (must be > 0)")
    return PotCalibration(names, rest_length, v0, gain, base.adc_full_scale_v, base.adc_max_counts)
