"""The paper model's HHT steps with changing pressures, compiled (numba): `advance` runs a
block of steps, each with its own pressure set, in one call.

Every step rebuilds what the pressures change: the axial forces N_b = p_b pi R^2 - rho_f
A_f V_b^2, the stiffness K = K_bending + sum_b N_b G_b (only the entries of each beam's
geometric stiffness are touched), the effective matrix of newmark.HHTIntegrator and its
banded Cholesky factor (banded LU where it is not positive definite: an unstable arm). The
DOFs are ordered by height along the arm (PaperModel builds the permutation), so that every
matrix is banded with a half bandwidth of about 7 whatever the mesh: a step costs O(n) instead
of the O(n^3) of a dense factorisation.

The arguments: `mats` (PaperMatrices: banded matrices and the geometric entries), `scheme`
(PaperScheme: HHT and Rayleigh coefficients, dt, state bounds) and the state (u, v, a) in
that DOF order, updated in place.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bha_ros.model.banded import AVAILABLE, band_cholesky, band_factor, band_solve, cholesky_solve, njit, row_dot

__all__ = ["AVAILABLE", "PaperMatrices", "PaperScheme", "advance"]


class PaperMatrices(NamedTuple):
    """The paper model's matrices in banded storage (banded.py), DOFs in height order."""

    half: int                  # half bandwidth
    mass: np.ndarray           # (n, 3 half + 1)
    bending: np.ndarray        # (n, 3 half + 1) bending stiffness
    geo_rows: np.ndarray       # (n_e,) row of each beam's geometric-stiffness entry in the storage
    geo_cols: np.ndarray       # (n_e,) its storage column
    geo_beams: np.ndarray      # (n_e,) its beam
    geo_values: np.ndarray     # (n_e,) its value for a unit axial force (1 N) in that beam
    pressure_area: float       # pi R^2, m^2
    flow_force: np.ndarray     # (6,) rho_f A_f V_b^2 per beam, N
    is_slope: np.ndarray       # (n,) True for a theta DOF, False for a w DOF


class PaperScheme(NamedTuple):
    """Time scheme and state bounds of the compiled step (SI units)."""

    dt: float
    alpha: float
    beta: float
    gamma: float
    rayleigh_mass: float       # 1/s
    rayleigh_stiffness: float  # s
    max_slope: float           # |dw/dz|
    max_displacement: float    # |w|, m
    max_speed: float           # |dw/dt|, m/s


@njit(cache=True)
def _stiffness(out, mats, pressures):
    """out <- K at these pressures (banded)."""
    out[:, :] = mats.bending
    n_forces = np.empty(6)
    for b in range(6):
        n_forces[b] = pressures[b] * mats.pressure_area - mats.flow_force[b]
    for e in range(mats.geo_rows.shape[0]):
        out[mats.geo_rows[e], mats.geo_cols[e]] += mats.geo_values[e] * n_forces[mats.geo_beams[e]]


@njit(cache=True)
def _state_ok(u, v, mats, scheme):
    for i in range(u.shape[0]):
        if not (np.isfinite(u[i]) and np.isfinite(v[i])):
            return False
        if mats.is_slope[i]:
            if abs(u[i]) > scheme.max_slope:
                return False
        elif abs(u[i]) > scheme.max_displacement or abs(v[i]) > scheme.max_speed:
            return False
    return True


@njit(cache=True)
def advance(u, v, a, f_old, f_new, pressures, mats, scheme, start, record, record_dofs):
    """Run len(pressures) HHT steps from (u, v, a) in place; f_old: the load of the previous
    step, f_new: the (constant) load of these steps, pressures (steps, 6) Pa. start: the
    state has no acceleration yet (a is then solved from the equation of motion at the
    first step's pressures, as HHTIntegrator.initial_acceleration does). If record has
    rows, record[s] gets u[record_dofs] after step s.

    Returns the number of steps done: fewer than asked if a step's state is not finite or
    outside the bounds (u, v, a are then the state before that step), or -1 if an
    effective matrix is singular."""
    n, half = u.shape[0], mats.half
    al, be, ga, dt = scheme.alpha, scheme.beta, scheme.gamma, scheme.dt
    width = mats.mass.shape[1]
    k = np.empty((n, width))
    c = np.zeros((n, width))
    eff = np.empty((n, width))
    piv = np.empty(n, dtype=np.int64)
    damped = scheme.rayleigh_mass != 0.0 or scheme.rayleigh_stiffness != 0.0
    r = np.empty(n)
    u_mix = np.empty(n)
    v_mix = np.empty(n)
    u_pred = np.empty(n)
    v_pred = np.empty(n)
    for s in range(pressures.shape[0]):
        _stiffness(k, mats, pressures[s])
        if damped:
            for i in range(n):
                for j in range(2 * half + 1):
                    c[i, j] = scheme.rayleigh_mass * mats.mass[i, j] + scheme.rayleigh_stiffness * k[i, j]
        if start and s == 0:
            for i in range(n):
                r[i] = f_new[i] - row_dot(k, i, u, half) - row_dot(c, i, v, half)
            eff[:, :] = mats.mass
            band_factor(eff, piv, half)
            band_solve(eff, piv, r, half)
            a[:] = r
            f_old = f_new
        c_k = (1.0 - al) * be * dt * dt
        c_c = (1.0 - al) * ga * dt
        for i in range(n):
            for j in range(half + 1):  # the lower band: Cholesky reads only that
                eff[i, j] = mats.mass[i, j] + c_k * k[i, j] + c_c * c[i, j]
        positive = band_cholesky(eff, half)
        if not positive:
            for i in range(n):
                for j in range(width):
                    eff[i, j] = mats.mass[i, j] + c_k * k[i, j] + c_c * c[i, j]
            band_factor(eff, piv, half)
            for i in range(n):
                if eff[i, half] == 0.0:
                    return -1
        for i in range(n):
            u_pred[i] = u[i] + dt * v[i] + dt * dt * (0.5 - be) * a[i]
            v_pred[i] = v[i] + dt * (1.0 - ga) * a[i]
            u_mix[i] = (1.0 - al) * u_pred[i] + al * u[i]
            v_mix[i] = (1.0 - al) * v_pred[i] + al * v[i]
        for i in range(n):
            r[i] = (1.0 - al) * f_new[i] + al * f_old[i] - row_dot(k, i, u_mix, half)
            if damped:
                r[i] -= row_dot(c, i, v_mix, half)
        if positive:
            cholesky_solve(eff, r, half)
        else:
            band_solve(eff, piv, r, half)
        for i in range(n):
            u_mix[i] = u_pred[i] + be * dt * dt * r[i]  # the new state, checked first
            v_mix[i] = v_pred[i] + ga * dt * r[i]
        if not _state_ok(u_mix, v_mix, mats, scheme):
            return s
        u[:] = u_mix
        v[:] = v_mix
        a[:] = r
        f_old = f_new
        if record.shape[0] > 0:
            for j in range(record_dofs.shape[0]):
                record[s, j] = u[record_dofs[j]]
    return pressures.shape[0]
