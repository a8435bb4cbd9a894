"""Constant-curvature kinematics of a section: arcs fitted to the FE backbone, and the
Webster & Jones (2010) arc parameters from the three bellows lengths.

Arc parameters of a section, in the frame of its base plate (z along the plate normal):
length l (m), curvature kappa (1/m, >= 0), bending-plane angle phi (rad, the direction of
the tip's sideways motion, measured from x towards y). The arc starts at the plate centre
tangent to z, and its centre of curvature lies at distance 1/kappa in direction phi.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.model.full.topology import bellows_angles_rad


@dataclass(frozen=True)
class Arc:
    length_m: float
    curvature_1_m: float
    plane_rad: float
    max_deviation_m: float = 0.0  # of the fitted points from the arc

    def as_dict(self) -> dict:
        return {"length_m": self.length_m, "curvature_1_m": self.curvature_1_m,
                "bending_plane_rad": self.plane_rad, "max_deviation_m": self.max_deviation_m}


def arc_from_lengths(lengths_m: np.ndarray, offset_m: float) -> Arc:
    """Webster & Jones: the arc on which three bellows at radius offset_m (angles 0, 120,
    240 deg) have these arc lengths. Each bellows' length is l_i = l (1 - kappa r cos(g_i - phi)),
    so l is their mean and kappa, phi follow from their first Fourier component."""
    lengths = np.asarray(lengths_m, dtype=float)
    g = bellows_angles_rad()
    cx, cy = lengths @ np.cos(g), lengths @ np.sin(g)
    mean = float(lengths.mean())
    kappa = 2.0 * np.hypot(cx, cy) / (3.0 * offset_m * mean)
    phi = float(np.arctan2(-cy, -cx)) if kappa > 0 else 0.0
    return Arc(mean, float(kappa), phi)


def fit_arc(points: np.ndarray) -> Arc:
    """Least-squares constant-curvature arc through points (n, 3) given in the section base
    frame, the first being the base plate centre. The plane contains z (fitted by the
    principal direction of the sideways offsets); the circle passes through the origin
    tangent to z: kappa (xi^2 + zeta^2) = 2 xi, linear in kappa."""
    p = np.asarray(points, dtype=float)
    xy = p[:, :2]
    s = xy.T @ xy
    if np.trace(s) <= 1e-24:
        return Arc(float(p[-1, 2]), 0.0, 0.0, float(np.abs(xy).max()))
    w, v = np.linalg.eigh(s)
    u = v[:, 1]
    if (xy @ u).sum() < 0:
        u = -u
    xi, zeta = xy @ u, p[:, 2]
    off_plane = xy @ np.array([-u[1], u[0]])
    rho2 = xi**2 + zeta**2
    kappa = float(2.0 * (xi @ rho2) / (rho2 @ rho2))
    # distance of each point to the circle, written to stay exact as kappa -> 0
    dist_in = (kappa * rho2 - 2.0 * xi) / (np.hypot(kappa * xi - 1.0, kappa * zeta) + 1.0)
    deviation = float(np.sqrt(dist_in**2 + off_plane**2).max())
    angle = np.arctan2(kappa * zeta[-1], 1.0 - kappa * xi[-1])
    length = float(angle / kappa) if kappa != 0.0 else float(zeta[-1])
    return Arc(length, kappa, float(np.arctan2(u[1], u[0])), deviation)
