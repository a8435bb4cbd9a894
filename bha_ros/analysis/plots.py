"""The seed paper's two figures, for model runs and for recorded bags.

Drawn with matplotlib's object API on the Agg canvas (no pyplot, so no global figure
state and no display needed). Both functions write a PNG and return its path.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

# Out-of-plane motion below this (m) is drawn as planar: no y curve or y-z panel.
_PLANAR_TOLERANCE_M = 1e-9
_DPI = 120


def plot_tip_response(time_s: np.ndarray, tip_xyz_m: np.ndarray, out_path: str | Path,
                      title: str, legend_label: str) -> Path:
    """Tip transverse displacement against time (the seed's Fig. 4).

    Args:
        time_s: (n,) time, s.
        tip_xyz_m: (n, 3) tip position in the base frame, m; x (and y when the motion
            leaves the x-z plane) is drawn in mm.
        out_path: PNG file to write (its folder must exist).
        title: figure title.
        legend_label: appended to the curve labels, e.g. the bellows pressures.
    """
    t = np.asarray(time_s, dtype=float)
    tip = np.asarray(tip_xyz_m, dtype=float)
    fig = Figure(figsize=(8.0, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(t, 1e3 * tip[:, 0], label=f"tip x, {legend_label}")
    if np.max(np.abs(tip[:, 1])) > _PLANAR_TOLERANCE_M:
        ax.plot(t, 1e3 * tip[:, 1], label=f"tip y, {legend_label}")
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tip transverse displacement (mm)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    out = Path(out_path)
    fig.savefig(out, dpi=_DPI)
    return out


def plot_backbones(frames: Sequence[tuple[float, Sequence[np.ndarray]]], out_path: str | Path,
                   title: str) -> Path:
    """The backbones' FE nodes at several instants (the seed's Fig. 5).

    Args:
        frames: (time_s, backbones) pairs; backbones is one (n_i, 3) array of node
            positions (m, base frame) per bellows.
        out_path: PNG file to write (its folder must exist).
        title: figure title.

    Raises:
        ValueError: no frames.
    """
    if not frames:
        raise ValueError("plot_backbones needs at least one frame")
    out_of_plane = max(float(np.max(np.abs(np.asarray(b)[:, 1]))) for _, bones in frames for b in bones)
    panels = [(0, "x (mm)")] + ([(1, "y (mm)")] if out_of_plane > _PLANAR_TOLERANCE_M else [])
    fig = Figure(figsize=(5.0 * len(panels) + 1.0, 6.0))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, len(panels), i + 1) for i in range(len(panels))]
    colours = _frame_colours(len(frames))
    for (time_s, bones), colour in zip(frames, colours):
        for ax, (axis, _) in zip(axes, panels):
            for i, bone in enumerate(bones):
                b = np.asarray(bone)
                ax.plot(1e3 * b[:, axis], b[:, 2], marker="o", markersize=3, linewidth=1.0,
                        color=colour, label=f"t = {time_s:.3f} s" if i == 0 else None)
    for ax, (_, label) in zip(axes, panels):
        ax.set_xlabel(label)
        ax.set_ylabel("z along the undeformed arm (m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    out = Path(out_path)
    fig.savefig(out, dpi=_DPI)
    return out


def _frame_colours(count: int) -> list:
    cmap = colormaps["viridis"]
    return [cmap(v) for v in np.linspace(0.0, 0.9, count)]
