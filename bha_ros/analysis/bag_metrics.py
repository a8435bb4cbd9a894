"""Figures of a recorded run's response, from the series of a bag (bag_series): the tip's
dominant period, the tracking error, and per step target and per tip load step the metrics
of bha_ros.analysis.step_response, as summary entries rounded to what they mean (ms, 0.01 mm).
"""
from __future__ import annotations

import numpy as np

from bha_ros.analysis.bag_series import TopicSeries
from bha_ros.analysis.signal import dominant_period_s
from bha_ros.analysis.step_response import DEFAULT_TOLERANCE_M, disturbance_metrics, step_metrics
from bha_ros.errors import BhaError


def rounded(value: float | None, decimals: int) -> float | None:
    """`value` to `decimals` places for the summary (None stays None)."""
    return None if value is None else round(float(value), decimals)


def mm(value_m: float | None) -> float | None:
    """Metres as millimetres to 0.01 mm, for the summary."""
    return None if value_m is None else round(float(value_m) * 1e3, 2) + 0.0  # + 0.0: no -0.0


def tip_period(time_s: np.ndarray, tip_xyz_m: np.ndarray) -> tuple[float | None, str, str]:
    """Dominant period (s) of the tip coordinate that moves most, that coordinate's name,
    and "" or why no period could be found.

    Samples sharing a time stamp (a paused simulator repeats its state) count once, the
    last of them.
    """
    spread = np.std(tip_xyz_m, axis=0)
    axis = int(np.argmax(spread))
    last_of_stamp = np.append(np.diff(time_s) > 0, True)
    try:
        return dominant_period_s(time_s[last_of_stamp], tip_xyz_m[last_of_stamp, axis]), "xyz"[axis], ""
    except BhaError as exc:
        return None, "xyz"[axis], str(exc)


def tracking_error(tip_t: np.ndarray, tip_xyz: np.ndarray, target_t: np.ndarray, target_xyz: np.ndarray
                   ) -> np.ndarray:
    """Distance (m) from each tip sample to the latest target at or before it; NaN before
    the first target. Targets are held (a step setpoint) until the next one."""
    index = np.searchsorted(target_t, tip_t, side="right") - 1
    error = np.full(len(tip_t), np.nan)
    valid = index >= 0
    error[valid] = np.linalg.norm(tip_xyz[valid] - target_xyz[index[valid]], axis=1)
    return error


def change_indices(values: np.ndarray, initial: np.ndarray | None = None) -> list[int]:
    """Indices of the messages that change the value (the first one always, unless it
    equals `initial`); repeats of the same value are one event."""
    previous = initial
    out = []
    for i, v in enumerate(values):
        if previous is None or not np.allclose(v, previous, equal_nan=True):
            out.append(i)
        previous = v
    return out


def forcing(series: dict[str, TopicSeries]) -> str:
    """What makes the run more than a free vibration ("" when nothing does): step targets,
    tip load changes or a set-point that changes."""
    reasons = []
    target, wrench, setpoint = (series.get(k) for k in ("tip_target", "tip_wrench", "pressure_setpoint"))
    if target is not None and target.values:
        reasons.append("step targets")
    if wrench is not None and wrench.values and change_indices(np.asarray(wrench.values), np.zeros(6)):
        reasons.append("tip load changes")
    if setpoint is not None and len(change_indices(np.asarray(setpoint.values))) > 1:
        reasons.append("set-point changes")
    return ", ".join(reasons)


def load_steps(series: dict[str, TopicSeries], t_of: dict[str, np.ndarray]) -> list[tuple[float, np.ndarray]]:
    """Every change of the tip load: (time_s, wrench (6,): force N then torque N m), the
    first one counted from no load."""
    wrench = series.get("tip_wrench")
    if wrench is None or not wrench.values:
        return []
    return [(float(t_of[wrench.topic][i]), np.asarray(wrench.values[i]))
            for i in change_indices(np.asarray(wrench.values), np.zeros(6))]


def response_report(tip_t: np.ndarray, tip_xyz: np.ndarray, series: dict[str, TopicSeries],
                    t_of: dict[str, np.ndarray], tolerance_m: float = DEFAULT_TOLERANCE_M) -> dict:
    """Per step target and per tip load step, from its time to the next event (or the end of
    the record): summary entries "targets" and "tip_loads" (empty runs give none)."""
    target = series.get("tip_target")
    targets = [] if target is None or not target.values else [
        (float(t_of[target.topic][i]), np.asarray(target.values[i]))
        for i in change_indices(np.asarray(target.values))]
    loads = load_steps(series, t_of)
    events = sorted([t for t, _ in targets] + [t for t, _ in loads])
    record_end = float(tip_t[-1]) + 1e-9

    def next_event(t: float) -> float:
        return min([e for e in events if e > t] + [record_end])

    report: dict = {}
    rows = []
    for t, xyz in targets:
        if np.count_nonzero((tip_t >= t) & (tip_t < next_event(t))) < 2:
            continue
        step = step_metrics(tip_t, tip_xyz, xyz, t, next_event(t), tolerance_m)
        rows.append({"at_s": rounded(t, 3), "target_mm": [mm(v) for v in xyz],
                     "hold_s": rounded(next_event(t) - t, 3),
                     "step_mm": mm(step.step_m), "settled_error_mm": mm(step.settled_error_m),
                     f"time_to_{tolerance_m * 1e3:g}mm_s": rounded(step.time_to_tolerance_s, 3),
                     "overshoot_mm": mm(step.overshoot_m), "path_deviation_mm": mm(step.path_deviation_m)})
    if rows:
        report["targets"] = rows
    rows = []
    for t, wrench_values in loads:
        if np.count_nonzero((tip_t >= t) & (tip_t < next_event(t))) < 2:
            continue
        held = [xyz for tt, xyz in targets if tt <= t]
        # With no target the tip should stay where the load found it.
        reference = held[-1] if held else tip_xyz[np.searchsorted(tip_t, t)]
        load = disturbance_metrics(tip_t, tip_xyz, reference, t, next_event(t), tolerance_m)
        rows.append({"at_s": rounded(t, 3), "force_n": [rounded(v, 3) for v in wrench_values[:3]],
                     "peak_deviation_mm": mm(load.peak_deviation_m),
                     f"recovery_to_{tolerance_m * 1e3:g}mm_s": rounded(load.recovery_time_s, 3),
                     "final_deviation_mm": mm(load.final_deviation_m)})
    if rows:
        report["tip_loads"] = rows
    return report
