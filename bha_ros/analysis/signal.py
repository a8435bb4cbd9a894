"""Time-series measures shared by the model CLI and the bag tools."""
from __future__ import annotations

import numpy as np
import scipy.optimize

from bha_ros.errors import BhaError

# Zero padding of the coarse spectrum: its peak then lies within a fraction of one
# record-length bin of the true frequency, well inside the refinement bracket.
_PAD_FACTOR = 8


def dominant_period_s(time_s: np.ndarray, values: np.ndarray) -> float:
    """Period (s) of the strongest oscillation in a signal.

    Method: the signal is resampled onto a uniform grid at its median step (bag time
    stamps jitter), the mean is removed and the peak of the zero-padded FFT gives a first
    frequency f0. That is refined on the original samples by a least-squares fit of
    offset + a cos(2 pi f t) + b sin(2 pi f t), maximising the explained variance over
    f0 +- 1/T (T = record length). Unlike a spectral peak alone, the result is not tied to
    the 1/T bin width: for a noise-free sinusoid of at least one cycle (any phase, any
    offset) the relative error is below 1e-6; with several components it returns the one
    the fit explains best, and components closer than ~1/T in frequency merge.

    Args:
        time_s: (n,) strictly increasing sample times, s.
        values: (n,) samples (any unit).

    Raises:
        BhaError: fewer than 8 samples, times not increasing, non-finite values, a
            constant signal, or less than one cycle of the oscillation in the record.
    """
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(values, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or len(t) < 8:
        raise BhaError(f"need at least 8 samples of time and value of equal length, got {t.shape} and {y.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise BhaError("time and values must be finite")
    steps = np.diff(t)
    if np.any(steps <= 0):
        raise BhaError("sample times must be strictly increasing")
    span = t[-1] - t[0]
    y = y - y.mean()
    if np.ptp(y) <= 1e-12 * max(1.0, np.max(np.abs(values))):
        raise BhaError("the signal is constant: it has no period")

    dt = float(np.median(steps))
    grid = t[0] + dt * np.arange(int(span / dt) + 1)
    resampled = np.interp(grid, t, y)
    n_fft = _PAD_FACTOR * len(grid)
    spectrum = np.abs(np.fft.rfft(resampled - resampled.mean(), n_fft))
    freqs = np.fft.rfftfreq(n_fft, dt)
    f0 = freqs[1 + int(np.argmax(spectrum[1:]))]

    centred = t - t[0]

    def unexplained(f: float) -> float:
        basis = np.column_stack([np.ones_like(centred), np.cos(2 * np.pi * f * centred),
                                 np.sin(2 * np.pi * f * centred)])
        _, residual, _, _ = np.linalg.lstsq(basis, y, rcond=None)
        return float(residual[0]) if residual.size else 0.0

    lower, upper = max(f0 - 1.0 / span, 0.25 / span), f0 + 1.0 / span
    best = scipy.optimize.minimize_scalar(unexplained, bounds=(lower, upper), method="bounded",
                                          options={"xatol": 1e-9 * upper})
    frequency = float(best.x)
    if frequency * span < 1.0:
        raise BhaError(f"the record ({span:.3g} s) is shorter than one period of its dominant "
                       f"oscillation (~{1.0 / frequency:.3g} s): record longer")
    return 1.0 / frequency
