"""The figures of a recorded bag beyond the seed paper's two (bha_ros.analysis.plots):
bellows pressures and tip tracking. matplotlib's object API on the Agg canvas (no pyplot);
each function writes a PNG and returns its path."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bha_ros.names import BELLOWS_NAMES

_DPI = 120


def plot_pressures(measured: tuple[np.ndarray, np.ndarray] | None, setpoint: tuple[np.ndarray, np.ndarray] | None,
                   out_path: Path, title: str) -> Path:
    """Measured (solid) and commanded (dashed) gauge pressure of each bellows, bar, one
    panel per section. Each argument is (time_s (n,), pressures_pa (n, 6)) or None."""
    fig = Figure(figsize=(9.0, 6.0))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(2, 1, k + 1) for k in range(2)]
    colours = ["tab:blue", "tab:orange", "tab:green"]
    for channel, name in enumerate(BELLOWS_NAMES):
        ax = axes[0 if name.startswith("s1") else 1]
        colour = colours[channel % 3]
        for data, style, kind in ((measured, "-", "measured"), (setpoint, "--", "setpoint")):
            if data is not None and not np.all(np.isnan(data[1][:, channel])):
                ax.plot(data[0], data[1][:, channel] / 1e5, style, color=colour, linewidth=1.0,
                        label=f"{name} {kind}")
    for k, ax in enumerate(axes):
        ax.set_ylabel(f"section {k + 1} gauge pressure (bar)")
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc="best", fontsize="x-small", ncol=2)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_path, dpi=_DPI)
    return out_path


def plot_tracking(tip_t: np.ndarray, tip_xyz: np.ndarray, target_t: np.ndarray, target_xyz: np.ndarray,
                  error_m: np.ndarray, out_path: Path, title: str) -> Path:
    """Tip position against the held target per axis (mm), and the distance between them.
    Times in s, positions and `error_m` in m."""
    fig = Figure(figsize=(9.0, 7.0))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(4, 1, k + 1) for k in range(4)]
    held_t = np.append(target_t, max(tip_t[-1], target_t[-1]))
    held = np.vstack([target_xyz, target_xyz[-1:]])
    for k, axis in enumerate("xyz"):
        axes[k].plot(tip_t, 1e3 * tip_xyz[:, k], label=f"tip {axis}")
        axes[k].step(held_t, 1e3 * held[:, k], where="post", linestyle="--", label=f"target {axis}")
        axes[k].set_ylabel(f"{axis} (mm)")
        axes[k].legend(loc="best", fontsize="x-small")
    axes[3].plot(tip_t, 1e3 * error_m, color="tab:red")
    axes[3].set_ylabel("|tip - target| (mm)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_path, dpi=_DPI)
    return out_path
