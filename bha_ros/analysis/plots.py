"""The seed paper's two figures, for model runs and for recorded bags.

Drawn with matplotlib's object API on the Agg canvas (no pyplot, so no global figure
state and no display needed). Each `*_figure` function returns the Figure (tests read its
axes); the `plot_*` functions write it as PNG and return the path.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from bha_ros.names import BELLOWS_NAMES

# Out-of-plane motion below this (m) is drawn as planar: no y curve or y-z panel.
_PLANAR_TOLERANCE_M = 1e-9
_DPI = 120
# One marker per bellows of a section (b1, b2, b3); the section is told apart by height.
_BELLOWS_MARKERS = ("o", "s", "^")


def _save(fig: Figure, out_path: str | Path, source: str) -> Path:
    out = Path(out_path)
    fig.savefig(out, dpi=_DPI, metadata={"Source": source} if source else None)
    return out


def tip_response_figure(time_s: np.ndarray, tip_xyz_m: np.ndarray, title: str, legend_label: str) -> Figure:
    """Tip transverse displacement against time (the seed's Fig. 4).

    Args:
        time_s: (n,) time, s.
        tip_xyz_m: (n, 3) tip position in the base frame, m; x (and y when the motion
            leaves the x-z plane) is drawn in mm.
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
    return fig


def plot_tip_response(time_s: np.ndarray, tip_xyz_m: np.ndarray, out_path: str | Path,
                      title: str, legend_label: str, source: str = "") -> Path:
    """tip_response_figure written to `out_path` (PNG; its folder must exist); `source`
    goes into the PNG's metadata."""
    return _save(tip_response_figure(time_s, tip_xyz_m, title, legend_label), out_path, source)


def backbones_figure(frames: Sequence[tuple[float, Sequence[np.ndarray]]], title: str,
                     bellows_names: Sequence[str] | None = None) -> Figure:
    """The backbones' FE nodes at several instants (the seed's Fig. 5): the x-z projection
    (and the y-z one when the arm leaves that plane), every axis in mm at equal scale;
    colour = instant, marker = bellows.

    Args:
        frames: (time_s, backbones) pairs; backbones is one (n_i, 3) array of node
            positions (m, base frame) per bellows.
        title: figure title.
        bellows_names: one per backbone; default BELLOWS_NAMES when there are six, else
            "bellows 1", ...

    Raises:
        ValueError: no frames, or `bellows_names` not one per backbone.
    """
    if not frames:
        raise ValueError("plot_backbones needs at least one frame")
    count = len(frames[0][1])
    if bellows_names is None:
        bellows_names = BELLOWS_NAMES if count == len(BELLOWS_NAMES) else [f"bellows {i + 1}" for i in range(count)]
    if len(bellows_names) != count:
        raise ValueError(f"bellows_names: {len(bellows_names)} names for {count} backbones")
    out_of_plane = max(float(np.max(np.abs(np.asarray(b)[:, 1]))) for _, bones in frames for b in bones)
    panels = [(0, "x", "x-z projection (front view)")]
    if out_of_plane > _PLANAR_TOLERANCE_M:
        panels.append((1, "y", "y-z projection (side view)"))
    fig = Figure(figsize=(4.5 * len(panels) + 2.0, 6.5))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, len(panels), i + 1) for i in range(len(panels))]
    colours = _frame_colours(len(frames))
    for (time_s, bones), colour in zip(frames, colours):
        for ax, (axis, _, _) in zip(axes, panels):
            for i, bone in enumerate(bones):
                b = 1e3 * np.asarray(bone)
                ax.plot(b[:, axis], b[:, 2], marker=_BELLOWS_MARKERS[i % len(_BELLOWS_MARKERS)], markersize=3,
                        linewidth=1.0, color=colour, label=f"t = {time_s:.3f} s" if i == 0 else None)
    for ax, (_, name, panel_title) in zip(axes, panels):
        ax.set_title(panel_title, fontsize="medium")
        ax.set_xlabel(f"{name} (mm)")
        ax.set_ylabel("z along the undeformed arm (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    instants = axes[0].legend(loc="upper left", fontsize="small", title="instant")
    axes[0].add_artist(instants)
    # Which marker is which bellows: b1, b2, b3 of both sections.
    kinds = sorted({name.split("_")[-1] for name in bellows_names}) if count == len(BELLOWS_NAMES) else list(
        bellows_names)
    proxies = [Line2D([], [], color="0.3", marker=_BELLOWS_MARKERS[i % len(_BELLOWS_MARKERS)], linestyle="",
                      label=f"bellows {kind}" if count == len(BELLOWS_NAMES) else kind) for i, kind in enumerate(kinds)]
    axes[-1].legend(handles=proxies, loc="upper right", fontsize="small", title="marker")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_backbones(frames: Sequence[tuple[float, Sequence[np.ndarray]]], out_path: str | Path,
                   title: str, source: str = "") -> Path:
    """backbones_figure written to `out_path` (PNG; its folder must exist).

    Raises:
        ValueError: no frames.
    """
    return _save(backbones_figure(frames, title), out_path, source)


def _frame_colours(count: int) -> list:
    cmap = colormaps["viridis"]
    return [cmap(v) for v in np.linspace(0.0, 0.9, count)]
