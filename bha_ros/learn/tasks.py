"""What the tip should do: the target of the Reach and Track tasks, drawn at each reset.

Reach: one target for the whole episode, the plant's own static tip at pressures drawn
uniformly in 0..`reach_max_pa` per bellows (so it is reachable; 1 bar, as the closed-loop
tests draw theirs). Track: a circle in the horizontal plane through the static tip with
every bellows at `centre_pa`, radius, period, phase and direction drawn; the target moves
along it from t = 0.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from bha_ros.model.full.model import FullArmModel


class Task(Protocol):
    name: str
    episode_s: float

    def reset(self, rng: np.random.Generator, plant: FullArmModel) -> None:
        """Draw this episode's target(s); `plant` may be used for static solves (it is
        reset afterwards)."""

    def target_m(self, time_s: float) -> np.ndarray:
        """The target tip at `time_s` (s since reset), m, base frame, (3,)."""


@dataclass
class ReachTask:
    """A fixed target per episode (module docstring)."""

    episode_s: float = 3.0
    reach_max_pa: float = 1.0e5
    name: str = "reach"

    def reset(self, rng: np.random.Generator, plant: FullArmModel) -> None:
        self._target = plant.static(rng.uniform(0.0, self.reach_max_pa, 6)).tip_position_m.copy()

    def target_m(self, time_s: float) -> np.ndarray:
        return self._target.copy()


@dataclass
class TrackTask:
    """A target on a circle (module docstring); radius (m) and period (s) drawn uniformly
    from the given ranges."""

    episode_s: float = 6.0
    centre_pa: float = 0.6e5
    radius_m: tuple[float, float] = (0.02, 0.04)
    period_s: tuple[float, float] = (3.0, 6.0)
    name: str = "track"

    def reset(self, rng: np.random.Generator, plant: FullArmModel) -> None:
        self._centre = plant.static(np.full(6, self.centre_pa)).tip_position_m.copy()
        self._radius = float(rng.uniform(*self.radius_m))
        self._omega = float(rng.choice([-1.0, 1.0])) * 2.0 * np.pi / float(rng.uniform(*self.period_s))
        self._phase = float(rng.uniform(0.0, 2.0 * np.pi))

    def target_m(self, time_s: float) -> np.ndarray:
        a = self._phase + self._omega * time_s
        return self._centre + self._radius * np.array([np.cos(a), np.sin(a), 0.0])
