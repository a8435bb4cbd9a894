"""The figures of a recorded bag beyond the seed paper's two (bha_ros.analysis.plots):
bellows pressures and tip tracking. matplotlib's object API on the Agg canvas (no pyplot).

Each `*_figure` function returns the Figure (tests read its axes); `save_figure` writes it.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES

_DPI = 120
# Below this peak, pressures are drawn in kPa (a tenth of a bar shows as 0.00x bar otherwise).
_KPA_BELOW_PA = 1e4
# The error panel's lowest decade, mm: a settled error of exactly 0 is drawn there.
_ERROR_FLOOR_MM = 1e-3


def save_figure(fig: Figure, out_path: Path, source: str = "") -> Path:
    """Write `fig` as PNG; `source` (the bag, the config) goes into the file's metadata, not
    into the figure."""
    fig.savefig(out_path, dpi=_DPI, metadata={"Source": source} if source else None)
    return out_path


def pressure_unit(peak_pa: float) -> tuple[str, float]:
    """(unit name, Pa per unit) to draw pressures that peak at `peak_pa`: bar, or kPa below 0.1 bar."""
    return ("kPa", 1e3) if peak_pa < _KPA_BELOW_PA else ("bar", 1e5)


def pressures_figure(measured: tuple[np.ndarray, np.ndarray] | None,
                     setpoint: tuple[np.ndarray, np.ndarray] | None, title: str) -> Figure:
    """Measured (solid) and commanded (dashed, drawn on top) gauge pressure of each channel,
    one panel per section, and a third for the rotation section and the gripper when the data
    has them. Each argument is (time_s (n,), pressures_pa (n, 6) bellows order or (n, 8)
    CHANNEL_NAMES order) or None."""
    present = [d[1] for d in (measured, setpoint) if d is not None and np.any(np.isfinite(d[1]))]
    peak = max((float(np.nanmax(np.abs(p))) for p in present), default=0.0)
    unit, scale = pressure_unit(peak)
    end_effector = any(d.shape[1] > len(BELLOWS_NAMES) and np.any(np.isfinite(d[:, len(BELLOWS_NAMES):]))
                       for d in present)
    names = CHANNEL_NAMES if end_effector else BELLOWS_NAMES
    panels = 3 if end_effector else 2
    fig = Figure(figsize=(9.0, 3.0 * panels))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(panels, 1, k + 1) for k in range(panels)]
    colours = ["tab:blue", "tab:orange", "tab:green"]
    for channel, name in enumerate(names):
        ax = axes[0 if name.startswith("s1") else 1 if name.startswith("s2") else 2]
        colour = colours[channel % 3] if channel < len(BELLOWS_NAMES) else ("tab:purple", "tab:brown")[channel - 6]
        # The set-point after the measured line and above it: where the two agree the dashes
        # stay visible on the solid line.
        for data, style, kind, width, z in ((measured, "-", "measured", 2.2, 2), (setpoint, "--", "set-point", 1.2, 3)):
            if data is not None and channel < data[1].shape[1] and not np.all(np.isnan(data[1][:, channel])):
                ax.plot(data[0], data[1][:, channel] / scale, style, color=colour, linewidth=width, zorder=z,
                        alpha=0.45 if kind == "measured" else 1.0, label=f"{name} {kind}")
    for k, ax in enumerate(axes):
        ax.set_title(f"section {k + 1}" if k < 2 else "rotation section and gripper", fontsize="medium")
        ax.set_ylabel(f"gauge pressure ({unit})")
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc="best", fontsize="x-small", ncol=2)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_pressures(measured: tuple[np.ndarray, np.ndarray] | None, setpoint: tuple[np.ndarray, np.ndarray] | None,
                   out_path: Path, title: str, source: str = "") -> Path:
    """pressures_figure written to `out_path` (PNG)."""
    return save_figure(pressures_figure(measured, setpoint, title), out_path, source)


def load_label(wrench: ArrayLike) -> str:
    """How a tip load step is marked: its force's size and direction, or its removal."""
    force = np.asarray(wrench, dtype=float)[:3]
    size = float(np.linalg.norm(force))
    if size == 0.0:
        return "load removed"
    axis = int(np.argmax(np.abs(force)))
    sign = "+" if force[axis] > 0 else "-"
    return f"{size:.3g} N push ({sign}{'xyz'[axis]})"


def tracking_figure(tip_t: np.ndarray, tip_xyz: np.ndarray, target_t: np.ndarray, target_xyz: np.ndarray,
                    error_m: np.ndarray, title: str, loads: Sequence[tuple[float, ArrayLike]] = (),
                    tolerance_m: float | None = None) -> Figure:
    """Tip position against the held target per axis (mm), and the distance between them
    on a log scale (settled errors are sub-millimetre, the steps hundreds of mm). Times in s,
    positions and `error_m` in m; `loads` are tip load steps (time_s, wrench), marked on every
    panel; `tolerance_m` is drawn on the error panel."""
    fig = Figure(figsize=(9.0, 7.5))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(4, 1, k + 1) for k in range(4)]
    held_t = np.append(target_t, max(tip_t[-1], target_t[-1]))
    held = np.vstack([target_xyz, target_xyz[-1:]])
    for k, axis in enumerate("xyz"):
        axes[k].plot(tip_t, 1e3 * tip_xyz[:, k], label=f"tip {axis}")
        axes[k].step(held_t, 1e3 * held[:, k], where="post", linestyle="--", label=f"target {axis}")
        axes[k].set_ylabel(f"{axis} (mm)")
    error_mm = 1e3 * np.asarray(error_m, dtype=float)
    axes[3].plot(tip_t, np.maximum(error_mm, _ERROR_FLOOR_MM), color="tab:red", label="|tip - target|")
    axes[3].set_yscale("log")
    axes[3].set_ylim(bottom=_ERROR_FLOOR_MM)
    axes[3].set_ylabel("|tip - target| (mm)")
    axes[3].set_xlabel("time (s)")
    if tolerance_m is not None:
        axes[3].axhline(1e3 * tolerance_m, color="0.4", linestyle=":", linewidth=1.0,
                        label=f"{1e3 * tolerance_m:g} mm tolerance")
    for t, wrench in loads:
        for ax in axes:  # in the legend of the top panel only
            ax.axvline(t, color="tab:purple", linestyle="-.", linewidth=1.0,
                       label=load_label(wrench) if ax is axes[0] else None)
    for ax in axes:
        ax.grid(True, alpha=0.3, which="both" if ax is axes[3] else "major")
        ax.legend(loc="best", fontsize="x-small")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_tracking(tip_t: np.ndarray, tip_xyz: np.ndarray, target_t: np.ndarray, target_xyz: np.ndarray,
                  error_m: np.ndarray, out_path: Path, title: str,
                  loads: Sequence[tuple[float, ArrayLike]] = (), tolerance_m: float | None = None,
                  source: str = "") -> Path:
    """tracking_figure written to `out_path` (PNG)."""
    return save_figure(tracking_figure(tip_t, tip_xyz, target_t, target_xyz, error_m, title, loads, tolerance_m),
                       out_path, source)

