"""Natural modes: the generalized symmetric eigenproblem K phi = omega^2 M phi."""
from __future__ import annotations

import numpy as np
import scipy.linalg


def eigenvalues_rad2_s2(stiffness: np.ndarray, mass: np.ndarray, count: int) -> np.ndarray:
    """The lowest `count` eigenvalues omega^2, rad^2/s^2, ascending.

    A negative value means the structure is statically unstable (buckling or divergence):
    that mode grows instead of oscillating.
    """
    if not 1 <= count <= len(mass):
        raise ValueError(f"count must be between 1 and {len(mass)}, got {count}")
    return scipy.linalg.eigh(stiffness, mass, eigvals_only=True, subset_by_index=[0, count - 1])


def frequencies_hz(eigenvalues: np.ndarray) -> np.ndarray:
    """omega^2 (rad^2/s^2) -> f = omega / (2 pi), Hz; requires omega^2 > 0."""
    return np.sqrt(eigenvalues) / (2.0 * np.pi)


def mass_normalised_modes(stiffness: np.ndarray, mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All eigenvalues omega^2 (ascending) and mode shapes Phi with Phi^T M Phi = I."""
    return scipy.linalg.eigh(stiffness, mass)
