"""The figure of `bha workspace`: the full model's reachable tip set from three sides."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_workspace(tips_m: np.ndarray, path: Path, title: str) -> Path:
    """Top view, side view and a 3-D view of a reachable tip set: `tips_m` (n, 3), m, base
    frame (bha_ros.model.full.workspace: the stable equilibria). Writes the PNG `path`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tips = tips_m
    fig = plt.figure(figsize=(13, 4.4))
    ax1 = fig.add_subplot(1, 3, 1)
    sc = ax1.scatter(tips[:, 0], tips[:, 1], c=tips[:, 2], s=6, cmap="viridis")
    ax1.set(xlabel="x (m)", ylabel="y (m)", title="top view (colour: z)", aspect="equal")
    fig.colorbar(sc, ax=ax1, label="z (m)")
    ax2 = fig.add_subplot(1, 3, 2)
    ax2.scatter(np.hypot(tips[:, 0], tips[:, 1]), tips[:, 2], s=6, c="tab:blue")
    ax2.set(xlabel="distance from the base axis (m)", ylabel="z (m)", title="side view (all azimuths)",
            aspect="equal")
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    ax3.scatter(tips[:, 0], tips[:, 1], tips[:, 2], s=3, c=tips[:, 2], cmap="viridis")
    ax3.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="reachable tip set")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
