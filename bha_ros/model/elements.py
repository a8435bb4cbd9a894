"""Element matrices of the two-node Hermite cubic beam (Euler-Bernoulli, shear neglected).

Degrees of freedom per element, in order: w1, theta1, w2, theta2 (transverse displacement
in m, slope dw/dx in rad). These 4x4 blocks are the building blocks of both models: the
planar `paper` model uses them directly, the 3-D `full` model once per bending plane.
"""
from __future__ import annotations

import numpy as np


def bending_stiffness(ei_nm2: float, length_m: float) -> np.ndarray:
    """Bending stiffness EI/l^3 [...] of one element, N/m (rows/cols w1, th1, w2, th2)."""
    l = length_m
    return (ei_nm2 / l**3) * np.array(
        [
            [12.0, 6 * l, -12.0, 6 * l],
            [6 * l, 4 * l**2, -6 * l, 2 * l**2],
            [-12.0, -6 * l, 12.0, -6 * l],
            [6 * l, 2 * l**2, -6 * l, 4 * l**2],
        ]
    )


def geometric_stiffness(axial_force_n: float, length_m: float) -> np.ndarray:
    """Geometric (axial-force) stiffness N/(30 l) [...] of one element.

    `axial_force_n` > 0 is tension and stiffens; < 0 is compression and softens. In the
    seed paper N = p pi R^2 - rho_f A_f V^2 (pressure stiffens, flow softens).
    """
    l = length_m
    return (axial_force_n / (30.0 * l)) * np.array(
        [
            [36.0, 3 * l, -36.0, 3 * l],
            [3 * l, 4 * l**2, -3 * l, -(l**2)],
            [-36.0, -3 * l, 36.0, -3 * l],
            [3 * l, -(l**2), -3 * l, 4 * l**2],
        ]
    )


def lumped_mass(mass_per_length_kg_m: float, length_m: float) -> np.ndarray:
    """The seed paper's lumped mass (m l / 2) diag(1, l^2/12, 1, l^2/12), kg and kg m^2."""
    l = length_m
    return (mass_per_length_kg_m * l / 2.0) * np.diag([1.0, l**2 / 12.0, 1.0, l**2 / 12.0])


def consistent_mass(mass_per_length_kg_m: float, length_m: float) -> np.ndarray:
    """Consistent (Hermite-interpolated) translational mass m l / 420 [...]."""
    l = length_m
    return (mass_per_length_kg_m * l / 420.0) * np.array(
        [
            [156.0, 22 * l, 54.0, -13 * l],
            [22 * l, 4 * l**2, 13 * l, -3 * l**2],
            [54.0, 13 * l, 156.0, -22 * l],
            [-13 * l, -3 * l**2, -22 * l, 4 * l**2],
        ]
    )


def consistent_load(distributed_n_m: float, length_m: float) -> np.ndarray:
    """Work-equivalent nodal loads of a uniform transverse load q (N/m): forces N, moments N m."""
    l = length_m
    return distributed_n_m * np.array([l / 2.0, l**2 / 12.0, l / 2.0, -(l**2) / 12.0])
