"""The pressure excitation `bha excite` plays for identification (pure: no ROS).

Three parts, in this order, all inside the pressure box [0, max_pressure_pa] per bellows:
- staircase: quasi-static levels spread over the six-dimensional box (a Latin hypercube:
  every channel's range evenly covered), each reached along a minimum-jerk ramp (so the lightly damped trunk hardly
  rings) and then held; the settled end of each hold is one static measurement;
- steps: jumps from the box centre to nearby levels (within +/- step_amplitude of the box)
  and back, each held until the ring-down has settled (damping, masses), so every step
  response starts from rest;
- multisine: around the box centre, each channel a sum of sines at its own frequencies
  (interleaved between channels, random phases), faded in and out.
The set-points are what the user would send to pressure_setpoint; the gateway's slew limit
still applies to them on the way to the arm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from bha_ros.errors import BhaError

CHANNELS = 6
# Shares of the duration: staircase, steps, multisine.
_SHARES = (0.6, 0.25, 0.15)
MIN_DURATION_S = 30.0
MAX_DURATION_S = 7200.0


@dataclass(frozen=True)
class Segment:
    """One part of the excitation: name and [start_s, end_s)."""

    name: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class Excitation:
    """Set-points sampled at `rate_hz`: times_s (n,), setpoints_pa (n, 6), and the parts."""

    rate_hz: float
    times_s: np.ndarray
    setpoints_pa: np.ndarray
    segments: tuple[Segment, ...]

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] + 1.0 / self.rate_hz)

    def at(self, t_s: float) -> np.ndarray:
        """The set-point in force at time t_s (zero-order hold; the last one after the end)."""
        i = int(np.clip(math.floor(t_s * self.rate_hz + 1e-9), 0, len(self.times_s) - 1))
        return self.setpoints_pa[i]


def _min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def design_excitation(duration_s: float, max_pressure_pa: float, seed: int = 0, *, rate_hz: float = 50.0,
                      hold_s: float = 4.0, ramp_s: float = 1.5, step_hold_s: float = 6.0,
                      step_amplitude: float = 0.2,
                      multisine_band_hz: tuple[float, float] = (0.2, 4.0)) -> Excitation:
    """The excitation of `duration_s` seconds in the box [0, max_pressure_pa] per bellows.

    Raises:
        BhaError: an argument is out of range (names it and the allowed range).
    """
    if not (math.isfinite(duration_s) and MIN_DURATION_S <= duration_s <= MAX_DURATION_S):
        raise BhaError(f"excitation duration {duration_s:g} s not allowed: must be within "
                       f"{MIN_DURATION_S:g}..{MAX_DURATION_S:g} s (the staircase needs several holds)")
    if not (math.isfinite(max_pressure_pa) and 0.0 < max_pressure_pa <= 1.5e5):
        raise BhaError(f"excitation max pressure {max_pressure_pa:g} Pa not allowed: must be in (0, 150000] Pa")
    if not (isinstance(seed, int) and seed >= 0):
        raise BhaError(f"excitation seed {seed!r} not allowed: must be an integer >= 0")
    if not 0 < ramp_s < hold_s:
        raise BhaError(f"ramp {ramp_s:g} s must be positive and shorter than the hold {hold_s:g} s")
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate_hz
    centre = np.full(CHANNELS, 0.5 * max_pressure_pa)
    parts: list[np.ndarray] = []
    segments: list[Segment] = []
    t0 = 0.0

    def add(name: str, values: np.ndarray) -> None:
        nonlocal t0
        parts.append(values)
        segments.append(Segment(name, t0, t0 + len(values) * dt))
        t0 += len(values) * dt

    stair_s, step_s, _ = (share * duration_s for share in _SHARES)
    # staircase: start from the vented arm, first level the centre
    stair_levels = max(2, int(stair_s // hold_s))
    spread = qmc.LatinHypercube(CHANNELS, seed=rng).random(stair_levels - 1)
    targets = np.vstack([centre / max_pressure_pa, spread]) * max_pressure_pa
    add("staircase", _ramps_and_holds(np.zeros(CHANNELS), targets, hold_s, ramp_s, dt))
    # steps: centre, level, centre, level, ... (the gateway's slew shapes the jump)
    count = max(1, int(step_s // (2 * step_hold_s)))
    levels = centre + rng.uniform(-step_amplitude, step_amplitude, size=(count, CHANNELS)) * max_pressure_pa
    per_hold = int(round(step_hold_s / dt))
    steps = [np.repeat(row[None], per_hold, axis=0) for level in levels for row in (level, centre)]
    add("steps", np.vstack(steps))
    # multisine around the centre: whatever is left of the duration
    n = int(round(duration_s / dt)) - sum(len(p) for p in parts)
    add("multisine", centre + _multisine(n, dt, multisine_band_hz, 0.45 * max_pressure_pa, rng))
    setpoints = np.vstack(parts)  # inside the box by construction (tested)
    return Excitation(rate_hz, np.arange(len(setpoints)) * dt, setpoints, tuple(segments))


def _ramps_and_holds(start: np.ndarray, targets: np.ndarray, hold_s: float, ramp_s: float, dt: float) -> np.ndarray:
    n_ramp = int(round(ramp_s / dt))
    n_hold = int(round(hold_s / dt)) - n_ramp
    shape = _min_jerk((np.arange(n_ramp) + 1) / n_ramp)[:, None]
    out, previous = [], start
    for target in targets:
        out.append(previous + shape * (target - previous))
        out.append(np.repeat(target[None], n_hold, axis=0))
        previous = target
    return np.vstack(out)


def _multisine(n: int, dt: float, band_hz: tuple[float, float], amplitude_pa: float,
               rng: np.random.Generator) -> np.ndarray:
    """(n, 6) zero-mean multisine, peak exactly `amplitude_pa`, faded in and out over 1 s."""
    t = np.arange(n) * dt
    per_channel = 4
    freqs = np.geomspace(band_hz[0], band_hz[1], per_channel * CHANNELS)
    out = np.zeros((n, CHANNELS))
    for c in range(CHANNELS):
        for f in freqs[c::CHANNELS]:  # interleaved: neighbouring frequencies on other channels
            out[:, c] += np.cos(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    fade = np.minimum(1.0, np.minimum(t, t[-1] - t) / 1.0)[:, None]
    out *= _min_jerk(fade)
    return out * (amplitude_pa / np.max(np.abs(out)))
