"""The pick-and-place scenario's figures (bha demo, scenario pick): per-phase tip errors and a plot.

Input: the samples the demo took of the simulator's arm_state (time s, true tip m, gripper
opening m, rotation angle rad) and the phases' spans (name, start and end s, tip target m).
Drawn with matplotlib's object API on the Agg canvas, as bha_ros.analysis.plots.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

_DPI = 120


@dataclass(frozen=True)
class PhaseSpan:
    """One phase as it ran: name, start and end (s, the samples' clock), tip target (m)."""

    name: str
    start_s: float
    end_s: float
    target_m: np.ndarray


def phase_figures(time_s: np.ndarray, tip_m: np.ndarray, spans: Sequence[PhaseSpan], tolerance_m: float,
                  window_s: float) -> list[dict]:
    """Per phase: the target (mm), the tip error at the phase's end and its largest value over
    the phase's last `window_s` (mm), and whether that stayed within `tolerance_m`.

    Raises:
        ValueError: a phase without samples in its last `window_s`.
    """
    out = []
    for span in spans:
        inside = (time_s > span.end_s - window_s) & (time_s <= span.end_s)
        if not inside.any():
            raise ValueError(f"phase {span.name}: no sample within its last {window_s:g} s")
        error = np.linalg.norm(tip_m[inside] - span.target_m, axis=1)
        out.append({"phase": span.name, "target_mm": [round(float(v) * 1e3, 1) for v in span.target_m],
                    "duration_s": round(span.end_s - span.start_s, 3),
                    "error_end_mm": round(float(error[-1]) * 1e3, 2),
                    f"error_max_last_{window_s:g}s_mm": round(float(error.max()) * 1e3, 2),
                    "within_tolerance": bool(error.max() <= tolerance_m)})
    return out


def pick_place_figure(time_s: np.ndarray, tip_m: np.ndarray, gripper_m: np.ndarray, rotation_rad: np.ndarray,
                      spans: Sequence[PhaseSpan], tolerance_m: float) -> Figure:
    """Three panels over time: the tip's distance from the current phase's target (mm, with
    the tolerance), the gripper opening (mm) and the rotation angle (deg); phases shaded and named."""
    fig = Figure(figsize=(10, 7.5))
    FigureCanvasAgg(fig)
    ax_err, ax_grip, ax_rot = fig.subplots(3, 1, sharex=True)
    error = np.full(len(time_s), np.nan)
    for span in spans:
        inside = (time_s >= span.start_s) & (time_s <= span.end_s)
        error[inside] = np.linalg.norm(tip_m[inside] - span.target_m, axis=1)
    ax_err.plot(time_s, error * 1e3, color="tab:blue", label="tip error")
    ax_err.axhline(tolerance_m * 1e3, color="tab:red", linestyle="--", label=f"{tolerance_m * 1e3:g} mm")
    ax_err.set_ylabel("distance from target, mm")
    ax_err.legend(loc="upper right")
    ax_grip.plot(time_s, gripper_m * 1e3, color="tab:green")
    ax_grip.set_ylabel("gripper opening, mm")
    ax_rot.plot(time_s, np.degrees(rotation_rad), color="tab:purple")
    ax_rot.set_ylabel("rotation, deg")
    ax_rot.set_xlabel("simulated time, s")
    for i, span in enumerate(spans):
        for ax in (ax_err, ax_grip, ax_rot):
            if i % 2:
                ax.axvspan(span.start_s, span.end_s, color="0.92", zorder=0)
        ax_err.annotate(span.name, ((span.start_s + span.end_s) / 2, 1.0), xycoords=("data", "axes fraction"),
                        ha="center", va="bottom", fontsize=8)
    for ax in (ax_err, ax_grip, ax_rot):
        ax.grid(True, alpha=0.3)
    fig.suptitle("Pick and place: tip error per phase, gripper, rotation (full model, true tip)", y=0.995)
    fig.tight_layout()
    return fig


def plot_pick_place(time_s: np.ndarray, tip_m: np.ndarray, gripper_m: np.ndarray, rotation_rad: np.ndarray,
                    spans: Sequence[PhaseSpan], tolerance_m: float, out_path: Path) -> Path:
    """`pick_place_figure` as PNG at `out_path`."""
    pick_place_figure(time_s, tip_m, gripper_m, rotation_rad, spans, tolerance_m).savefig(out_path, dpi=_DPI)
    return out_path
