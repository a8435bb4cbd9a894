"""Corotational two-node Hermite beam element in 3-D: energy and end forces, vectorised.

Each element joins two end frames (position x, rotation R whose third column is the beam
tangent t). Its deformation is measured objectively, relative to the chord e = (x2-x1)/l:

* end rotations psi_i = (e x t_i)(5 + c_i)/(3 (1 + c_i)), c_i = e.t_i: the tangent's
  rotation vector relative to the chord, |psi| = 2 tan(a/2)(5 + cos a)/6 for an angle a,
  equal to a up to fifth order and increasing up to a = 180 deg (so an element cannot snap
  into a spurious kinked minimum);
* axial strain eps = l (1 + b) / l0 - 1 with the shallow-arch arc-length term
  b = (2 psi1.psi1 - psi1.psi2 + 2 psi2.psi2) / 30 (the arc length of the Hermite cubic);
* twist tau = ((R1 e2).(R2 e1) - (R1 e1).(R2 e2)) / 2, the sine of the relative twist.

Energy (l0 reference length; the local law is the linear Hermite beam of elements.py):
    E = 2 EI/l0 (psi1^2 + psi1.psi2 + psi2^2) + EA l0 (eps - eps_rest)^2 / 2
        + GJ/(2 l0) tau^2 + N_s (l (1 + b) - (x2 - x1).a)
The last term is the seed paper's axial stiffening tension N_s (pressure minus flow
momentum) acting on the slope relative to the arm's base axis a = z; it vanishes to first
order in the straight state, so it stiffens without changing the equilibrium elongation.

Arrays are component-first for speed: vectors (3, ...), frames (3, 3, ...) with R[:, k]
the k-th column; material arrays broadcast against the trailing dimensions.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ElementMaterial(NamedTuple):
    """Per-element constants, arrays of shape (n,) (SI units); a named tuple, so that the
    compiled kernel takes it as one argument."""

    l0: np.ndarray          # reference (unpressurised) length, m
    ei: np.ndarray          # bending stiffness, N m^2
    gj: np.ndarray          # torsional stiffness, N m^2
    ea: np.ndarray          # axial stiffness EA = k_axial * bellows length, N
    eps_rest: np.ndarray    # active (rest) strain from pressure, -
    n_stiff: np.ndarray     # paper's stiffening tension, N


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of component-first vectors (3, ...)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class _Measures:
    """Chord and end rotations of a batch of elements; pairs (end 1, end 2) are stacked on
    axis 1 so that each vector operation runs once for both ends."""

    def __init__(self, x1, r1, x2, r2) -> None:
        self.c = x2 - x1
        self.l = np.sqrt(dot(self.c, self.c))
        self.e = self.c / self.l
        self.t = np.stack([r1[:, 2], r2[:, 2]], axis=1)          # (3, 2, ...)
        self.s = cross(self.e[:, None], self.t)
        self.k = dot(self.e[:, None], self.t)                       # (2, ...)
        self.g = (5.0 + self.k) / (3.0 * (1.0 + self.k))
        self.p = self.g * self.s
        p1, p2 = self.p[:, 0], self.p[:, 1]
        self.q11, self.q12, self.q22 = dot(p1, p1), dot(p1, p2), dot(p2, p2)
        self.b = (2 * self.q11 - self.q12 + 2 * self.q22) / 30.0
        self.tau = 0.5 * (dot(r1[:, 1], r2[:, 0]) - dot(r1[:, 0], r2[:, 1]))


def element_energy_forces(x1, r1, x2, r2, mat: ElementMaterial) -> tuple[np.ndarray, np.ndarray]:
    """Strain energy (...) J, and its gradient (12, ...): force at end 1 (N), moment at
    end 1 (N m, spatial), force at end 2, moment at end 2."""
    m = _Measures(x1, r1, x2, r2)
    eps = m.l * (1.0 + m.b) / mat.l0 - 1.0
    kb = 2.0 * mat.ei / mat.l0
    energy = (kb * (m.q11 + m.q12 + m.q22) + 0.5 * mat.ea * mat.l0 * (eps - mat.eps_rest) ** 2
              + 0.5 * mat.gj / mat.l0 * m.tau**2 + mat.n_stiff * (m.l * (1.0 + m.b) - m.c[2]))
    total = mat.ea * (eps - mat.eps_rest) + mat.n_stiff  # force conjugate to arc length, N
    arc = total * m.l / 30.0
    p1, p2 = m.p[:, 0], m.p[:, 1]
    # dE/dpsi for both ends, stacked
    grad = np.stack([kb * (2 * p1 + p2) + arc * (4 * p1 - p2),
                     kb * (p1 + 2 * p2) + arc * (4 * p2 - p1)], axis=1)
    gs = dot(grad, m.s) * 4.0 / (3.0 * (1.0 + m.k) ** 2)  # -(dg/dc) (grad . s)
    h_e = (m.g * cross(m.t, grad) - gs * m.t).sum(axis=1)
    e = m.e[:, None]
    h_t = m.g * cross(grad, e) - gs * e
    dc = (h_e - dot(h_e, m.e) * m.e) / m.l + (total * (1.0 + m.b)) * m.e
    dc[2] = dc[2] - mat.n_stiff
    mom = cross(m.t, h_t)
    # twist: d tau / d theta2 = (u2 x v1 + u1 x v2) / 2 = -d tau / d theta1
    pair = cross(np.stack([r2[:, 0], r1[:, 0]], axis=1), np.stack([r1[:, 1], r2[:, 1]], axis=1))
    twist = (mat.gj / mat.l0 * m.tau) * 0.5 * pair.sum(axis=1)
    forces = np.concatenate([-dc, mom[:, 0] - twist, dc, mom[:, 1] + twist])
    return energy, forces


def element_arc_length(x1, r1, x2, r2) -> np.ndarray:
    """Arc length l (1 + b) of each element's Hermite backbone, m."""
    m = _Measures(x1, r1, x2, r2)
    return m.l * (1.0 + m.b)


def element_backbone(x1, r1, x2, r2, samples: int) -> np.ndarray:
    """Points of each element's Hermite backbone at `samples` equal chord fractions
    0 <= xi < 1: (3, samples, n), m. The transverse offset is l (N1 psi1 + N2 psi2) x e with
    the Hermite rotation shapes N1 = xi (1 - xi)^2, N2 = -xi^2 (1 - xi)."""
    m = _Measures(x1, r1, x2, r2)
    xi = (np.arange(samples) / samples)[:, None]
    n1 = xi * (1.0 - xi) ** 2
    n2 = -(xi**2) * (1.0 - xi)
    b1, b2 = cross(m.p[:, 0], m.e), cross(m.p[:, 1], m.e)
    return (x1[:, None] + xi * m.c[:, None]
            + m.l * (n1 * b1[:, None] + n2 * b2[:, None]))
