"""The figure of `bha workspace`: the full model's reachable tip set from three sides.

matplotlib's object API on the Agg canvas (no pyplot); `workspace_figure` returns the
Figure (tests read its axes), `plot_workspace` writes it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

# Ticks per axis of the 3-D view: more and their labels run into each other.
_TICKS_3D = 4


def workspace_figure(tips_m: np.ndarray, title: str) -> Figure:
    """Top view, side view and a 3-D view of a reachable tip set: `tips_m` (n, 3), m, base
    frame (bha_ros.model.full.workspace: the stable equilibria); drawn in mm, equal scale."""
    tips = 1e3 * np.asarray(tips_m, dtype=float)
    fig = Figure(figsize=(14, 4.8))
    FigureCanvasAgg(fig)
    ax1 = fig.add_subplot(1, 3, 1)
    sc = ax1.scatter(tips[:, 0], tips[:, 1], c=tips[:, 2], s=6, cmap="viridis")
    ax1.set(xlabel="x (mm)", ylabel="y (mm)", title="top view (colour: z)")
    ax1.set_aspect("equal", adjustable="datalim")
    fig.colorbar(sc, ax=ax1, label="z (mm)")
    ax2 = fig.add_subplot(1, 3, 2)
    ax2.scatter(np.hypot(tips[:, 0], tips[:, 1]), tips[:, 2], s=6, c="tab:blue")
    ax2.set(xlabel="distance from the base axis (mm)", ylabel="z (mm)", title="side view (all azimuths)")
    ax2.set_aspect("equal", adjustable="datalim")
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    ax3.scatter(tips[:, 0], tips[:, 1], tips[:, 2], s=3, c=tips[:, 2], cmap="viridis")
    ax3.set_title("3-D view")
    for axis, name in ((ax3.xaxis, "x"), (ax3.yaxis, "y"), (ax3.zaxis, "z")):
        axis.set_major_locator(MaxNLocator(_TICKS_3D))
        axis.set_label_text(f"{name} (mm)")
        axis.labelpad = 6
    ax3.tick_params(labelsize="small", pad=1)
    ax3.set_box_aspect((float(np.ptp(tips[:, 0])) or 1.0, float(np.ptp(tips[:, 1])) or 1.0,
                        float(np.ptp(tips[:, 2])) or 1.0))
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_workspace(tips_m: np.ndarray, path: Path, title: str) -> Path:
    """workspace_figure written to the PNG `path`."""
    # tight: tight_layout does not make room for a 3-D axis' z label, the bounding box does
    workspace_figure(tips_m, title).savefig(path, dpi=120, bbox_inches="tight", pad_inches=0.15)
    return path
