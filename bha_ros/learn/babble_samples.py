"""The samples `bha babble` writes beside its bag: one row per hold period, as an .npz.

Format `bha_ros.babble/1` (every array named; `np.load(allow_pickle=False)` reads it):

    format          str       "bha_ros.babble/1"
    mode            str       "random" or "goal" (bha_ros.learn.babble)
    seed            int       the babbler's seed
    channels        str (6,)  channel order of the per-channel arrays (s1_b1 ... s2_b3)
    time_s          (n,)      end of the hold, s, on the suite's clock (simulated time in
                              simulation), from the first sample's hold start
    setpoint_pa     (n, 6)    the set-point held, Pa
    pressure_pa     (n, 6)    the measured pressures at the end of the hold (read-back), Pa
    pot_lengths_m   (n, 6)    the string pots' lengths then, m
    tip_estimate_m  (n, 3)    the estimator's tip then, m, base frame (NaN: none heard)
    tip_true_m      (n, 3)    the simulator's tip then (tip_pose; NaN on the real arm)
    goal_m          (n, 3)    the goal babbling aimed at (NaN for random babbling)
    arm             (n,)      which arm (0 on a suite; `bha babble --offline --arms N`: 0..N-1,
                              each arm's rows together, its time from its own start)

A pair (setpoint_pa, tip) is an example of the arm's static map after `hold_s`; the inputs
at the end of one hold and the set-point of the next one are an example of its dynamics.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bha_ros.names import BELLOWS_NAMES

FORMAT = "bha_ros.babble/1"
ARRAYS = (("setpoint_pa", 6), ("pressure_pa", 6), ("pot_lengths_m", 6), ("tip_estimate_m", 3),
          ("tip_true_m", 3), ("goal_m", 3))


@dataclass
class BabbleSamples:
    """Rows gathered during a run; `save` writes them."""

    mode: str
    seed: int
    rows: list[tuple[float, dict[str, np.ndarray]]] = field(default_factory=list)

    def add(self, time_s: float, arm: int = 0, **values: np.ndarray | None) -> None:
        """One row: `time_s`, the arm's index and every array of ARRAYS by name (None: not
        measured, NaN)."""
        unknown = sorted(set(values) - {name for name, _ in ARRAYS})
        if unknown:
            raise ValueError(f"unknown sample array {unknown[0]!r}")
        row = {}
        for name, size in ARRAYS:
            v = values.get(name)
            row[name] = np.full(size, np.nan) if v is None else np.asarray(v, dtype=float).reshape(size)
        row["arm"] = np.array(int(arm))
        self.rows.append((float(time_s), row))

    def save(self, path: str | Path) -> None:
        arrays: dict[str, Any] = {"format": np.array(FORMAT), "mode": np.array(self.mode),
                                         "seed": np.array(self.seed), "channels": np.array(BELLOWS_NAMES),
                                         "time_s": np.array([t for t, _ in self.rows], dtype=float)}
        for name, size in ARRAYS:
            arrays[name] = np.array([r[name] for _, r in self.rows], dtype=float).reshape(-1, size)
        arrays["arm"] = np.array([int(r["arm"]) for _, r in self.rows], dtype=np.int64)
        with open(path, "wb") as f:
            np.savez(f, **arrays)


def load_samples(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a samples file (ValueError naming the file if it is not one)."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    if str(arrays.get("format", "")) != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} samples file")
    return arrays
