"""Babbling: the set-points `bha babble` sends to explore the arm for offline learning.

Two ways to choose the next set-point, one per hold period (`hold_s`):

- random ("motor babbling"): every bellows' pressure drawn uniformly in 0..max_pressure_pa;
- goal ("goal babbling", after Rolf, Steil & Gienger 2010): the arm is asked for goals, tip
  positions on straight paths between goals drawn from a goal set, and an inverse model
  learned on the way (pressures as a linear function of the tip, by least squares on every
  (tip reached, set-point) pair seen so far) says which pressures should reach them; noise
  on the pressures (`noise_pa`) explores around it. It starts from the home posture (every
  bellows at `home_pa`). Its set-points are clipped to 0..max_pressure_pa: exploration that
  asks for more than the gateway takes is cut at the limit, on purpose (not input).

`observe(setpoint_pa, tip_m)` tells a babbler where the tip went under the set-point it gave
(the end of the hold); random ignores it. The samples `bha babble` writes: samples.py.
"""
from __future__ import annotations

import numpy as np

MODES = ("random", "goal")


class RandomBabble:
    """Uniform random set-points (Pa), one per call."""

    def __init__(self, rng: np.random.Generator, max_pressure_pa: float, channels: int = 6) -> None:
        self.rng = rng
        self.max_pressure_pa = float(max_pressure_pa)
        self.channels = channels

    def next_setpoint(self) -> np.ndarray:
        return self.rng.uniform(0.0, self.max_pressure_pa, self.channels)

    def observe(self, setpoint_pa: np.ndarray, tip_m: np.ndarray) -> None:
        """Random babbling does not learn."""


class GoalBabble:
    """Goal babbling (module docstring).

    Args:
        rng: the goals' and the noise's generator.
        goals_m: (n, 3) the goal set, m, base frame (e.g. the model's static tips over the
            pressure range: the workspace a learner should cover).
        max_pressure_pa: the set-points' upper bound (the gateway's limit or below).
        noise_pa: standard deviation of the exploration noise on each pressure, Pa.
        steps_per_path: hold periods from one goal to the next.
        home_pa: the home posture's pressure on every bellows, Pa.
    """

    def __init__(self, rng: np.random.Generator, goals_m: np.ndarray, max_pressure_pa: float,
                 noise_pa: float = 1.0e4, steps_per_path: int = 5, home_pa: float = 3.0e4,
                 channels: int = 6) -> None:
        goals = np.asarray(goals_m, dtype=float)
        if goals.ndim != 2 or goals.shape[1] != 3 or len(goals) < 2:
            raise ValueError(f"goals_m has shape {goals.shape}: need (n >= 2, 3)")
        if steps_per_path < 1:
            raise ValueError(f"steps_per_path = {steps_per_path}: must be >= 1")
        self.rng = rng
        self.goals_m = goals
        self.max_pressure_pa = float(max_pressure_pa)
        self.noise_pa = float(noise_pa)
        self.steps_per_path = steps_per_path
        self.home_pa = np.full(channels, float(home_pa))
        self._tips: list[np.ndarray] = []
        self._setpoints: list[np.ndarray] = []
        self._inverse: np.ndarray | None = None  # (4, channels): [tip, 1] @ inverse = pressures
        self._from = self._to = goals[rng.integers(len(goals))]
        self._step = steps_per_path
        self.goal_m = self._from.copy()

    def next_setpoint(self) -> np.ndarray:
        if self._step >= self.steps_per_path:
            self._from, self._to = self._to, self.goals_m[self.rng.integers(len(self.goals_m))]
            self._step = 0
        self._step += 1
        self.goal_m = self._from + (self._to - self._from) * (self._step / self.steps_per_path)
        return np.clip(self.predict(self.goal_m) + self.rng.normal(0.0, self.noise_pa, len(self.home_pa)),
                       0.0, self.max_pressure_pa)

    def predict(self, tip_m: np.ndarray) -> np.ndarray:
        """The inverse model's pressures (Pa) for a tip (m); the home posture until it has
        seen enough (five pairs) to fit."""
        if self._inverse is None:
            return self.home_pa.copy()
        return np.append(np.asarray(tip_m, dtype=float), 1.0) @ self._inverse

    def observe(self, setpoint_pa: np.ndarray, tip_m: np.ndarray) -> None:
        """The tip reached under a set-point: one more pair for the inverse model."""
        self._tips.append(np.asarray(tip_m, dtype=float))
        self._setpoints.append(np.asarray(setpoint_pa, dtype=float))
        if len(self._tips) >= 5:
            design = np.hstack([np.array(self._tips), np.ones((len(self._tips), 1))])
            self._inverse = np.linalg.lstsq(design, np.array(self._setpoints), rcond=None)[0]


def make_babbler(mode: str, rng: np.random.Generator, max_pressure_pa: float,
                 goals_m: np.ndarray | None = None) -> RandomBabble | GoalBabble:
    """The babbler of `mode` (MODES); goal babbling needs `goals_m`."""
    if mode == "random":
        return RandomBabble(rng, max_pressure_pa)
    if mode == "goal":
        if goals_m is None:
            raise ValueError("goal babbling needs a goal set")
        return GoalBabble(rng, goals_m, max_pressure_pa)
    raise ValueError(f"babble mode {mode!r}: allowed {', '.join(MODES)}")
