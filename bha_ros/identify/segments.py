"""Cutting a recording into what each fitting stage compares with the model.

Static points: every set-point held for at least `min_hold_s`; the measured pressures and
the measured quantity are averaged over the last `average_s` of the hold, and the point is
kept only if the arm had settled there (spread of the measurement below `settle_tol`).
Dynamic segments: the stretches between settled holds, each starting from the static
equilibrium of the hold before it, driven by the measured pressures; the longest ones are
used, up to a total of `budget_s`.
Valve data: the measured pressures against the commands that reached the valves.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.command.slew import SlewLimiter
from bha_ros.errors import BhaError
from bha_ros.identify.recording import Recording, Series

# Two set-points closer than this are the same hold, Pa.
_SAME_SETPOINT_PA = 1.0
_MIN_SAMPLES = 5


@dataclass(frozen=True)
class StaticPoint:
    """One settled hold: averaging window [start_s, end_s), mean pressure (6,), Pa, mean
    measurement (k,), m, and its standard deviation over the window (k,), m."""

    start_s: float
    end_s: float
    pressure_pa: np.ndarray
    measured: np.ndarray
    spread: np.ndarray


@dataclass(frozen=True)
class DynamicSegment:
    """Model-grid times (n,), s, measured pressures (n, 6), Pa, and measurement (n, k);
    the model starts at rest in the equilibrium of start_pa (6,)."""

    times_s: np.ndarray
    pressures_pa: np.ndarray
    measured: np.ndarray
    start_pa: np.ndarray


def holds(setpoint: Series, min_hold_s: float) -> list[tuple[float, float]]:
    """(start, end) of every run of equal set-points lasting at least min_hold_s; a run ends
    when the next different set-point arrives (or with the recording)."""
    v, t = setpoint.values, setpoint.times_s
    change = np.any(np.abs(np.diff(v, axis=0)) > _SAME_SETPOINT_PA, axis=1)
    starts = np.concatenate([[0], np.nonzero(change)[0] + 1])
    ends = np.concatenate([starts[1:], [len(t)]])
    out = []
    for a, b in zip(starts, ends):
        end = t[b] if b < len(t) else t[-1]
        if end - t[a] >= min_hold_s:
            out.append((float(t[a]), float(end)))
    return out


def static_points(rec: Recording, *, min_hold_s: float = 2.0, average_s: float = 1.0,
                  settle_tol_m: float = 2e-3) -> tuple[list[StaticPoint], int]:
    """The settled holds of `rec`, and how many holds were dropped as not settled."""
    points, unsettled = [], 0
    for start, end in holds(rec.setpoint, min_hold_s):
        a = max(start, end - average_s)
        p = rec.pressure.between(a, end)
        m = rec.measured.between(a, end)
        if len(p) < _MIN_SAMPLES or len(m) < _MIN_SAMPLES:
            continue
        spread = m.std(axis=0)
        if np.max(spread) > settle_tol_m:
            unsettled += 1
            continue
        points.append(StaticPoint(a, end, p.mean(axis=0), m.mean(axis=0), spread))
    return points, unsettled


def dynamic_segments(rec: Recording, points: list[StaticPoint], dt_s: float, budget_s: float,
                     max_segment_s: float = 6.0, pressure: Series | None = None) -> list[DynamicSegment]:
    """The longest stretches between consecutive settled holds (and after the last one),
    each cut to `max_segment_s` (a lightly damped arm simulated for long from one start
    depends so sensitively on the parameters that the fit loses its way), up to `budget_s`
    seconds in all. The model input is `pressure` (default: the measured pressures)."""
    pressure = pressure or rec.pressure
    end_of_data = min(rec.pressure.times_s[-1], rec.measured.times_s[-1])
    spans = []
    for i, point in enumerate(points):
        stop = points[i + 1].start_s if i + 1 < len(points) else end_of_data
        if stop - point.end_s >= 10 * dt_s:
            spans.append((min(stop - point.end_s, max_segment_s), point))
    spans.sort(key=lambda s: (-s[0], s[1].end_s))
    out, left = [], budget_s
    for length, point in spans:
        if left < 10 * dt_s:
            break
        n = int(min(length, left) / dt_s) + 1
        times = point.end_s + np.arange(n) * dt_s
        out.append(DynamicSegment(times, pressure.sample(times), rec.measured.sample(times), point.pressure_pa))
        left -= (n - 1) * dt_s
    return out


def valve_data(rec: Recording, slew_rate_pa_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(commands (n, 6), measured pressures (n, 6), start pressure (6,), step dt_s) on the
    pressure topic's sample times: the gateway's output if the bag has it, else the
    set-points through the gateway's slew limiter.

    Raises:
        BhaError: the pressure samples are too irregular to treat as fixed steps.
    """
    t = rec.pressure.times_s
    dts = np.diff(t)
    dt = float(np.median(dts))
    if np.max(np.abs(dts - dt)) > 0.5 * dt:
        raise BhaError(f"bag {rec.bag}: measured pressures are not evenly sampled (median step {dt:g} s, "
                       f"largest {np.max(dts):g} s); the valve fit needs a regular pressure topic")
    if rec.command is not None:
        src = rec.command
        idx = np.searchsorted(src.times_s, t, side="right") - 1
        commands = np.where(idx[:, None] >= 0, src.values[np.clip(idx, 0, None)], 0.0)
    else:
        src = rec.setpoint
        idx = np.searchsorted(src.times_s, t, side="right") - 1
        held = np.where(idx[:, None] >= 0, src.values[np.clip(idx, 0, None)], 0.0)
        slew = SlewLimiter(slew_rate_pa_s, channels=held.shape[1])
        commands = np.array([slew.update(c, float(now)) for c, now in zip(held, t)])
    # Each measured sample is the valves' output after one step under the latest command
    # stamped no later than it.
    return commands[1:], rec.pressure.values[1:], rec.pressure.values[0], dt


def delayed(commands: np.ndarray, steps: float) -> np.ndarray:
    """`commands` shifted later by `steps` samples (the first one repeated at the start).

    A fractional part f mixes the two neighbouring whole shifts, (1 - f) and f: a held command
    delayed by part of a sample acts for that part of the interval with the previous value,
    which a first-order valve over one step sees as that weighted mean.
    """
    if steps < 0:
        raise ValueError(f"delay of {steps:g} samples: must be >= 0")
    whole = int(np.floor(steps))
    fraction = float(steps - whole)

    def shifted(n: int) -> np.ndarray:
        if n == 0:
            return commands
        n = min(n, len(commands))
        return np.vstack([np.repeat(commands[:1], n, axis=0), commands[:len(commands) - n]])

    if fraction < 1e-9:
        return shifted(whole)
    return (1.0 - fraction) * shifted(whole) + fraction * shifted(whole + 1)


# Resolution of the dead-time search, samples: the transport delay (DDS or CAN, the loop phases)
# is rarely a whole number of samples, and what a whole-sample search leaves over goes into the
# fitted time constant instead (0.2 of a 10 ms sample moved it by about 10 %).
DEAD_TIME_RESOLUTION_STEPS = 0.125


def _valve_fit_cost(commands: np.ndarray, measured: np.ndarray, p0: np.ndarray, dt: float,
                    valve: tuple[float, float], taus: np.ndarray, steps: float) -> tuple[float, float]:
    """(least squared error, its time constant) of the valve model over the grid of time
    constants `taus`, with the commands delayed by `steps` samples."""
    u = delayed(commands, steps)
    p = np.repeat(p0[None], len(taus), axis=0)
    decay = np.exp(-dt / taus)[:, None]
    cap = valve[1] * dt
    cost = np.zeros(len(taus))
    for k in range(len(u)):
        delta = (u[k] - p) * (1.0 - decay)
        if cap > 0:
            delta = np.clip(delta, -cap, cap)
        p = p + delta
        cost += np.sum((p - measured[k]) ** 2, axis=1)
    best = int(np.argmin(cost))
    return float(cost[best]), float(taus[best])


def dead_time_steps(commands: np.ndarray, measured: np.ndarray, p0: np.ndarray, dt: float,
                    valve: tuple[float, float], max_steps: int = 6) -> float:
    """The number of samples (a multiple of DEAD_TIME_RESOLUTION_STEPS) by which the measured
    pressures lag the commands beyond the valve model's own lag (transport: DDS or CAN, and the
    loop phases).

    Dead time and lag trade off against each other, so both are searched together, the valve
    model run for a whole grid of time constants at once: whole samples with time constants
    from 1/5 to 5 times `valve`'s (8 % apart), then fractions of a sample around the best one
    with time constants within 10 % of its (0.5 % apart: on the coarse grid a fraction of a
    sample would only make up for the grid's spacing). The dead time of the best pair is returned.
    """
    coarse = valve[0] * np.geomspace(0.2, 5.0, 41) if valve[0] > 0 else np.geomspace(1e-3, 0.5, 41)
    fits = {d: _valve_fit_cost(commands, measured, p0, dt, valve, coarse, d) for d in range(max_steps + 1)}
    whole = min(fits, key=lambda d: fits[d][0])
    fine_taus = fits[whole][1] * np.geomspace(1 / 1.1, 1.1, 41)
    fractions = np.arange(max(0.0, whole - 1.0), min(float(max_steps), whole + 1.0) + 1e-9,
                          DEAD_TIME_RESOLUTION_STEPS)
    return float(min((float(f) for f in fractions),
                     key=lambda f: _valve_fit_cost(commands, measured, p0, dt, valve, fine_taus, f)[0]))


def estimated_pressures(rec: Recording, valve: tuple[float, float], slew_rate_pa_s: float,
                        delay_steps: float = 0.0, cutoff_hz: float = 1.0) -> Series:
    """The bellows pressures as input for time responses: the valve model driven by the
    commands, plus the slow part (zero-phase low-pass at `cutoff_hz`) of what the
    measurement says beyond that model.

    Why not the measured pressures themselves: their sensor noise, fed to the model, shakes
    the lightly damped arm (1 kPa of white noise moves the simulated tip by millimetres),
    which the real arm, driven by the true pressures, never saw.
    """
    from scipy.signal import butter, filtfilt

    from bha_ros.model.valves import ValveModel

    commands, measured, p0, dt = valve_data(rec, slew_rate_pa_s)
    commands = delayed(commands, delay_steps)
    model = ValveModel(commands.shape[1], *valve)
    model.reset(p0)
    predicted = np.array([model.step(c, dt) for c in commands])
    b, a = butter(2, min(cutoff_hz * 2.0 * dt, 0.99))
    correction = filtfilt(b, a, measured - predicted, axis=0) if len(measured) > 15 else np.zeros_like(measured)
    times = rec.pressure.times_s
    return Series(times, np.vstack([p0, predicted + correction]))
