"""How a tip follows step targets and rejects load steps: per-event figures (pure numpy).

A run of step targets is judged per target, over its hold (from the step to the next
event): the error left at the end of the hold, the time after which the error stays within
a tolerance, the overshoot past the target along the direction of travel, and how far the
tip strays from the straight segment between where it was at the step and the target (a
dip of the tip during a sideways move, which a gripper above a table would hit it with). A load step
(a push on the tip) is judged by the largest deviation from the held target and the time
until the deviation stays within the tolerance. An RMS over a whole run of steps mostly
measures the size of the steps, so it is not reported.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.errors import BhaError

DEFAULT_TOLERANCE_M = 2e-3


@dataclass(frozen=True)
class StepMetrics:
    """One step target over its hold (metres, seconds from the step)."""

    step_m: float  # distance from the tip at the step to the target
    settled_error_m: float  # |tip - target| at the last sample of the hold
    time_to_tolerance_s: float | None  # error within the tolerance from then to the end; None: not settled
    overshoot_m: float  # largest excursion past the target along the direction of travel, >= 0
    path_deviation_m: float  # largest distance from the straight segment tip-at-the-step -> target


@dataclass(frozen=True)
class DisturbanceMetrics:
    """One load step over the time until the next event (metres, seconds from the step)."""

    peak_deviation_m: float  # largest |tip - reference| in the window
    recovery_time_s: float | None  # deviation within the tolerance from then to the end; None: not recovered
    final_deviation_m: float  # |tip - reference| at the last sample of the window


def _window(time_s: np.ndarray, tip_xyz_m: np.ndarray, start_s: float, end_s: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time_s, dtype=float)
    tip = np.asarray(tip_xyz_m, dtype=float)
    if t.ndim != 1 or tip.shape != (len(t), 3):
        raise BhaError(f"need times (n,) and tip positions (n, 3), got {t.shape} and {tip.shape}")
    if not end_s > start_s:
        raise BhaError(f"the window must end after it starts, got {start_s} .. {end_s} s")
    inside = (t >= start_s) & (t < end_s)
    if np.count_nonzero(inside) < 2:
        raise BhaError(f"fewer than 2 tip samples in {start_s:.3f} .. {end_s:.3f} s")
    return t[inside], tip[inside]


def _time_within(t: np.ndarray, error: np.ndarray, start_s: float, tolerance_m: float) -> float | None:
    """Time from `start_s` to the first sample after which `error` stays within the
    tolerance up to the window's end; None when the last sample is outside."""
    outside = np.flatnonzero(error > tolerance_m)
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(error) - 1:
        return None
    return float(t[outside[-1] + 1] - start_s)


def step_metrics(time_s: np.ndarray, tip_xyz_m: np.ndarray, target_xyz_m: np.ndarray, start_s: float,
                 end_s: float, tolerance_m: float = DEFAULT_TOLERANCE_M) -> StepMetrics:
    """Figures of one step target held from `start_s` to `end_s` (samples at or after
    `start_s` and before `end_s`; the first of them is the tip at the step).

    Raises:
        BhaError: fewer than two samples in the window, or malformed arrays.
    """
    t, tip = _window(time_s, tip_xyz_m, start_s, end_s)
    target = np.asarray(target_xyz_m, dtype=float)
    error = np.linalg.norm(tip - target, axis=1)
    travel = target - tip[0]
    step = float(np.linalg.norm(travel))
    # Past the target along the way it came; a step too small to have a direction has none.
    overshoot = max(0.0, float(np.max((tip - target) @ (travel / step)))) if step > 1e-9 else 0.0
    return StepMetrics(step_m=step, settled_error_m=float(error[-1]),
                       time_to_tolerance_s=_time_within(t, error, start_s, tolerance_m), overshoot_m=overshoot,
                       path_deviation_m=segment_distance_m(tip, tip[0], target))


def segment_distance_m(points_m: np.ndarray, start_m: np.ndarray, end_m: np.ndarray) -> float:
    """Largest distance (m) of `points_m` (n, 3) from the segment start-end (a point if they meet)."""
    points, start = np.asarray(points_m, float), np.asarray(start_m, float)
    line = np.asarray(end_m, float) - start
    length = float(np.linalg.norm(line))
    if length <= 1e-12:
        return float(np.linalg.norm(points - start, axis=1).max())
    along = np.clip((points - start) @ line / length, 0.0, length)
    return float(np.linalg.norm(points - start - np.outer(along, line / length), axis=1).max())


def disturbance_metrics(time_s: np.ndarray, tip_xyz_m: np.ndarray, reference_xyz_m: np.ndarray, start_s: float,
                        end_s: float, tolerance_m: float = DEFAULT_TOLERANCE_M) -> DisturbanceMetrics:
    """Figures of a load step at `start_s` while the tip should stay at `reference_xyz_m`.

    Raises:
        BhaError: fewer than two samples in the window, or malformed arrays.
    """
    t, tip = _window(time_s, tip_xyz_m, start_s, end_s)
    deviation = np.linalg.norm(tip - np.asarray(reference_xyz_m, dtype=float), axis=1)
    return DisturbanceMetrics(peak_deviation_m=float(np.max(deviation)),
                              recovery_time_s=_time_within(t, deviation, start_s, tolerance_m),
                              final_deviation_m=float(deviation[-1]))
