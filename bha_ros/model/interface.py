"""What every arm model offers to the CLI, the nodes and the controller.

Frames and units: SI throughout; base frame with z along the undeformed arm (the seed
paper's plane of motion is x-z); pressures are gauge, Pa, one per bellows in the order of
`bha_ros.names.BELLOWS_NAMES` (section 1 at the base first); the snapshot they return is
bha_ros.snapshot.ArmSnapshot.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from bha_ros.snapshot import ArmSnapshot

__all__ = ["ArmModel", "Trajectory"]


@dataclass
class Trajectory:
    """What `run` records after every step of a run of `steps` steps.

    Attributes:
        time_s: (steps,) simulated time after each step, s.
        pressures_pa: (steps, 6) the pressures of each step, Pa.
        tip_position_m: (steps, 3) tip (centre of the last plate), m, base frame.
        tip_rotation: (steps, 3, 3) rotation matrix of the tip plate (columns: its axes in
            the base frame; the third is the approach direction).
        bellows_lengths_m: (steps, 6) arc length of each bellows backbone, m.
        end_effector_state: (steps, 4) the end effector's state after each step (as
            ArmSnapshot.end_effector_state); (0, 4) for a model without end effector.
    """

    time_s: np.ndarray
    pressures_pa: np.ndarray
    tip_position_m: np.ndarray
    tip_rotation: np.ndarray
    bellows_lengths_m: np.ndarray
    end_effector_state: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))


@runtime_checkable
class ArmModel(Protocol):
    """A model of the arm that can be solved statically, modally and in time."""

    bellows_names: tuple[str, ...]
    dt_s: float
    pressure_range_pa: tuple[float, float]  # (lowest, highest) gauge pressure it takes, Pa

    def static(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """Equilibrium under the given pressures (Pa, (6,)) plus the configured loads and
        an optional extra tip wrench (6,: force N then moment N m, base frame)."""

    def modes(self, count: int, pressures_pa: np.ndarray | None = None) -> np.ndarray:
        """The lowest `count` natural frequencies, Hz, ascending (about the equilibrium)."""

    def reset(self, pressures_pa: np.ndarray | None = None) -> ArmSnapshot:
        """Return to rest at t = 0 (undeformed, or the static equilibrium if given)."""

    def step(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """Advance the dynamics by one fixed step `dt_s` with these pressures and loads.
        A state that is not finite or outside the model's bounds is never returned: the
        step raises bha_ros.model.health.NumericalFault and the model keeps its last state."""

    def advance(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """len(pressures_pa) steps, step k at pressures_pa[k] ((steps, 6), Pa) with the same
        wrench: the same steps as calling `step` once per row, in one compiled call where the
        model has one; the snapshot after the last step."""

    def run(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> Trajectory:
        """As `advance`, recording the tip and bellows after every step (see Trajectory)."""

    def snapshot(self) -> ArmSnapshot:
        """The current dynamic state."""

    def check_tip_wrench(self, tip_wrench: np.ndarray) -> None:
        """Raise BhaError (saying which component and why) if the model cannot take this
        tip wrench (6,: force N then moment N m, base frame); return None if it can."""
