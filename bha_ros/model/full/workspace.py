"""The arm's reachable tip set: static equilibria over the box of bellows pressures.

Every sample is solved from the zero-pressure rest pose (as if the pressures were ramped up
together from zero), so the result does not depend on the order of the samples.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.newton import ConvergenceError
from bha_ros.names import BELLOWS_NAMES
from bha_ros.progress import track

# The 64 corners of the pressure box, always sampled first.
CORNERS = 64


@dataclass
class Workspace:
    """pressures_pa (n, 6) and tip_m (n, 3) of the solved samples, stable (n,) whether each
    equilibrium is a local energy minimum; failed: the pressures Newton could not solve."""

    pressures_pa: np.ndarray
    tip_m: np.ndarray
    stable: np.ndarray
    failed: list[np.ndarray] = field(default_factory=list)

    def summary(self) -> dict:
        tips = self.tip_m[self.stable]
        return {
            "samples": int(len(self.tip_m) + len(self.failed)),
            "solved": int(len(self.tip_m)),
            "unstable": int((~self.stable).sum()),
            "failed": [(p / 1e5).round(4).tolist() for p in self.failed],
            "tip_min_m": tips.min(axis=0).tolist() if len(tips) else None,
            "tip_max_m": tips.max(axis=0).tolist() if len(tips) else None,
            "max_reach_from_axis_m": float(np.hypot(tips[:, 0], tips[:, 1]).max()) if len(tips) else None,
        }


def sample_pressures(count: int, max_pressure_pa: float, seed: int = 0) -> np.ndarray:
    """`count` points of the box [0, max]^6 (scrambled Sobol sequence, reproducible by seed),
    the 64 corners first so that the extremes are always in. The Sobol points cover the box
    most evenly when there are a power of two of them (`count` = 64 + 2^k)."""
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T
    rest = max(0, count - CORNERS)
    inner = qmc.Sobol(d=6, scramble=True, seed=seed).random(rest) if rest else np.empty((0, 6))
    return max_pressure_pa * np.vstack([corners, inner])[:count]


def sample_workspace(model: FullArmModel, count: int, seed: int = 0, quiet: bool = False) -> Workspace:
    """Solve the static tip position at `count` pressure samples (see sample_pressures),
    with a progress bar on a terminal unless `quiet`."""
    solved, tips, stable, failed = [], [], [], []
    samples = sample_pressures(count, model.params.max_pressure_pa, seed)
    for p in track(samples, len(samples), "bha workspace: static solves", "solve", quiet=quiet):
        model.static(np.zeros(6))
        try:
            snap = model.static(p)
        except ConvergenceError:
            failed.append(p)
            continue
        solved.append(p)
        tips.append(snap.tip_position_m)
        stable.append(bool(snap.extra["stable"]))
    return Workspace(np.array(solved).reshape(-1, 6), np.array(tips).reshape(-1, 3),
                     np.array(stable, dtype=bool), failed)


def write_csv(ws: Workspace, path: Path) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow([f"{n}_bar" for n in BELLOWS_NAMES] + ["tip_x_m", "tip_y_m", "tip_z_m", "stable"])
        for p, tip, ok in zip(ws.pressures_pa, ws.tip_m, ws.stable):
            writer.writerow([f"{v / 1e5:.5f}" for v in p] + [f"{v:.6e}" for v in tip] + [int(ok)])
