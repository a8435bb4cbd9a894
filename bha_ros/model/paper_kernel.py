"""The paper model's HHT steps with changing pressures, compiled (numba): `advance` runs a
block of steps, each with its own pressure set, in one call.

Every step rebuilds what the pressures change: the axial forces N_b = p_b pi R^2 - rho_f
A_f V_b^2, the stiffness K = K_bending + sum_b N_b G_b (only the entries of each beam's
geometric stiffness are touched), the effective matrix of newmark.HHTIntegrator and its
banded Cholesky factor (banded LU where it is not positive definite: an unstable arm). The
DOFs are ordered by height along the arm (PaperModel builds the permutation), so that every
matrix is banded with a half bandwidth of about 7 whatever the mesh: a step costs O(n) instead
of the O(n^3) of a dense factorisation.

Storage for speed (loops of a fixed length the compiler vectorises): the bending stiffness
and the mass by diagonals, products with vectors padded by `half` zeros at both ends; the
effective matrix's lower band by columns, padded by `half` identity rows at the end (so
every column has `half` entries below its diagonal). K itself is never assembled: K w is
K_bending w plus the geometric part, by diagonals scaled per row by the force of the row's
bellows, and the few entries of the plates' rows one by one.

The arguments: `mats` (PaperMatrices: banded matrices and the geometric entries), `scheme`
(PaperScheme: HHT and Rayleigh coefficients, dt, state bounds) and the state (u, v, a) in
that DOF order, updated in place.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bha_ros.model.banded import AVAILABLE, band_factor, band_solve, njit

# The half bandwidth of the DOFs in height order for every mesh (three interleaved bellows):
# the factorisation and its solve get a copy compiled for it, whose fixed trip counts the
# compiler unrolls (they then cost about half; the loops over the whole band, vectorised
# along it already, gain nothing); other values take the generic copy.
COMMON_HALF = 7

# Floating-point reordering allowed in the hot loops (sums of a band row, Cholesky updates):
# results change at round-off level only; no "nnan"/"ninf", the state checks need NaN and inf.
_REORDER = {"reassoc", "contract", "arcp"}

__all__ = ["AVAILABLE", "PaperMatrices", "PaperScheme", "advance"]


class PaperMatrices(NamedTuple):
    """The paper model's matrices, DOFs in height order (n of them; h: half bandwidth)."""

    half: int                  # h
    mass: np.ndarray           # (n, 3 h + 1) banded storage of banded.py
    bending: np.ndarray        # (n, 3 h + 1) bending stiffness, banded storage of banded.py
    mass_diagonals: np.ndarray     # (2 h + 1, n): entry (i, i + d - h) at [d, i], 0 outside the matrix
    bending_diagonals: np.ndarray  # (2 h + 1, n), as mass_diagonals
    effective_base: np.ndarray  # (n + h, h + 1) effective matrix at zero axial force, lower band by
                               # columns: entry (k + d, k) at [k, d]; rows n.. identity
    # The geometric stiffness sum_b N_b G_b, split for vectorised loops: a row of a node
    # inside a bellows holds entries of that bellows only (row_beam; -1 for a plate's rows,
    # shared by the bellows meeting there).
    row_beam: np.ndarray       # (n,) bellows of each row, -1 for a plate's
    geo_diagonals: np.ndarray  # (2 h + 1, n) unit-force G of the bellows rows, by diagonals (plate rows 0)
    plate_rows: np.ndarray     # (n_p,) the plate rows' entries: row,
    plate_cols: np.ndarray     # (n_p,) column in banded.py's storage,
    plate_beams: np.ndarray    # (n_p,) bellows,
    plate_values: np.ndarray   # (n_p,) value at a unit force
    lower_by_row: np.ndarray   # (n + h, h + 1) lower band by columns (effective_base's storage) of the
                               # entries in a bellows row (force: that row's bellows)
    lower_by_col: np.ndarray   # (n + h, h + 1) of the other entries in a bellows column (its bellows)
    shared_k: np.ndarray       # (n_s,) the rest (plate row and column): storage row,
    shared_d: np.ndarray       # (n_s,) storage column,
    shared_beams: np.ndarray   # (n_s,) bellows,
    shared_values: np.ndarray  # (n_s,) value at a unit force
    geo_rows: np.ndarray       # (n_e,) row of each beam's geometric-stiffness entry in the storage
    geo_cols: np.ndarray       # (n_e,) its storage column (of banded.py's storage)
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


def effective_coefficients(scheme: PaperScheme) -> tuple[float, float]:
    """(m, k) with the HHT effective matrix M + (1 - alpha) (beta dt^2 K + gamma dt C) =
    m M + k K for Rayleigh damping C = a M + b K."""
    c_k = (1.0 - scheme.alpha) * scheme.beta * scheme.dt**2
    c_c = (1.0 - scheme.alpha) * scheme.gamma * scheme.dt
    return 1.0 + c_c * scheme.rayleigh_mass, c_k + c_c * scheme.rayleigh_stiffness


def by_diagonals(dense: np.ndarray, half: int) -> np.ndarray:
    """(n, n) matrix -> (2 half + 1, n), entry (i, i + d - half) at [d, i] (0 outside)."""
    n = dense.shape[0]
    out = np.zeros((2 * half + 1, n))
    for d in range(2 * half + 1):
        off = d - half
        rows = np.arange(max(0, -off), min(n, n - off))
        out[d, rows] = dense[rows, rows + off]
    return out


def lower_by_columns(dense: np.ndarray, half: int) -> np.ndarray:
    """(n, n) symmetric matrix -> its lower band by columns, (n + half, half + 1): entry
    (k + d, k) at [k, d] (0 beyond the last row), then `half` identity rows."""
    n = dense.shape[0]
    out = np.zeros((n + half, half + 1))
    for d in range(half + 1):
        out[:n - d, d] = dense[np.arange(d, n), np.arange(n - d)]
    out[n:, 0] = 1.0
    return out


def split_geometric(unit_geometric: list[np.ndarray], half: int) -> dict[str, np.ndarray]:
    """The PaperMatrices fields row_beam .. shared_values from each bellows' (n, n) geometric
    stiffness at a unit axial force (DOFs in the kernel's order)."""
    n = unit_geometric[0].shape[0]
    touched = np.array([np.any(g != 0.0, axis=1) for g in unit_geometric])  # (6, n)
    row_beam = np.where(touched.sum(axis=0) == 1, np.argmax(touched, axis=0), -1)
    geo_diagonals = np.zeros((2 * half + 1, n))
    plate: list[tuple[int, int, int, float]] = []
    lower_by_row, lower_by_col = np.zeros((n + half, half + 1)), np.zeros((n + half, half + 1))
    shared: list[tuple[int, int, int, float]] = []
    for b, g in enumerate(unit_geometric):
        for i, j in zip(*np.nonzero(g)):
            if abs(i - j) > half:
                raise ValueError(f"geometric entry ({i}, {j}) outside the half bandwidth {half}")
            value = float(g[i, j])
            if row_beam[i] == b:
                geo_diagonals[j - i + half, i] += value
            else:
                plate.append((int(i), int(j - i + half), b, value))
            if j > i:
                continue  # lower band only: (i, j) at [j, i - j]
            if row_beam[i] == b:
                lower_by_row[j, i - j] += value
            elif row_beam[j] == b:
                lower_by_col[j, i - j] += value
            else:
                shared.append((int(j), int(i - j), b, value))
    p_rows, p_cols, p_beams, p_values = (np.array(c) for c in zip(*plate)) if plate else (np.zeros(0),) * 4
    s_k, s_d, s_beams, s_values = (np.array(c) for c in zip(*shared)) if shared else (np.zeros(0),) * 4
    return {"row_beam": row_beam.astype(np.int64), "geo_diagonals": geo_diagonals,
            "plate_rows": p_rows.astype(np.int64), "plate_cols": p_cols.astype(np.int64),
            "plate_beams": p_beams.astype(np.int64), "plate_values": p_values.astype(float),
            "lower_by_row": lower_by_row, "lower_by_col": lower_by_col,
            "shared_k": s_k.astype(np.int64), "shared_d": s_d.astype(np.int64),
            "shared_beams": s_beams.astype(np.int64), "shared_values": s_values.astype(float)}


@njit(cache=True)
def _row_forces(out, mats, n_forces):
    """out[i] <- the axial force of row i's bellows (0 for a plate row and beyond row n)."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    for i in range(mats.row_beam.shape[0]):
        if mats.row_beam[i] >= 0:
            out[i] = n_forces[mats.row_beam[i]]


@njit(cache=True)
def _axial_forces(out, mats, pressures):
    """out <- N_b = p_b pi R^2 - rho_f A_f V_b^2 per beam, N."""
    for b in range(6):
        out[b] = pressures[b] * mats.pressure_area - mats.flow_force[b]


@njit(cache=True)
def _stiffness(out, mats, n_forces):
    """out <- K at these axial forces (banded.py's storage)."""
    out[:, :] = mats.bending
    for e in range(mats.geo_rows.shape[0]):
        out[mats.geo_rows[e], mats.geo_cols[e]] += mats.geo_values[e] * n_forces[mats.geo_beams[e]]


@njit(cache=True, fastmath=_REORDER)
def _diagonals_times(out, diagonals, padded, half):
    """out <- A x for A by diagonals; padded: x with `half` zeros on either side."""
    n = out.shape[0]
    for i in range(n):
        out[i] = 0.0
    for d in range(2 * half + 1):
        diagonal = diagonals[d]
        for i in range(n):
            out[i] += diagonal[i] * padded[i + d]


@njit(inline="always", fastmath=_REORDER)
def _factor_body(lower, inv_diag, n, half):
    for k in range(n):
        col = lower[k]
        d = col[0]
        if not d > 0.0:
            return False
        inv = 1.0 / d
        inv_diag[k] = inv
        for t in range(1, half + 1):
            a_tk = col[t]
            if a_tk == 0.0:  # most of the band of three interleaved bellows stays zero
                continue
            l_tk = a_tk * inv
            target = lower[k + t]
            for q in range(t, half + 1):
                target[q - t] -= col[q] * l_tk  # A(k+q, k+t) -= L(k+t, k) D(k) L(k+q, k)
        for t in range(1, half + 1):
            col[t] *= inv
    return True


@njit(cache=True, fastmath=_REORDER)
def _factor(lower, inv_diag, n, half):
    """A = L D L^T (L unit lower triangular, D diagonal) of A given by its lower band
    (effective_base's storage), in place: L below the diagonal, D on it, column by column;
    inv_diag[:n] <- 1 / D. No square roots: one division per column is all that lies on
    the chain from one column to the next. False if A is not positive definite (some
    D <= 0; lower is then partly overwritten)."""
    if half == COMMON_HALF:
        return _factor_body(lower, inv_diag, n, COMMON_HALF)
    return _factor_body(lower, inv_diag, n, half)


@njit(inline="always", fastmath=_REORDER)
def _factor_solve_body(lower, inv_diag, rhs, n, half):
    for k in range(n):
        y = rhs[k]
        col = lower[k]
        for t in range(1, half + 1):
            rhs[k + t] -= col[t] * y
        rhs[k] = y * inv_diag[k]
    for k in range(n - 1, -1, -1):
        col = lower[k]
        acc = 0.0
        for t in range(1, half + 1):
            acc += col[t] * rhs[k + t]
        rhs[k] -= acc


@njit(cache=True, fastmath=_REORDER)
def _factor_solve(lower, inv_diag, rhs, n, half):
    """rhs[:n] <- A^-1 rhs[:n] with the factors of _factor (L y = rhs, D z = y, L^T x = z);
    rhs has `half` zeros after its n values."""
    if half == COMMON_HALF:
        _factor_solve_body(lower, inv_diag, rhs, n, COMMON_HALF)
    else:
        _factor_solve_body(lower, inv_diag, rhs, n, half)


@njit(cache=True, fastmath=_REORDER)
def _effective_lower(lower, mats, n_forces, row_forces, coef_k):
    """lower <- lower band of m M + k K in effective_base's storage (what _factor reads):
    effective_base plus the geometric entries, each at its bellows' axial force."""
    half = mats.half
    for k in range(lower.shape[0]):
        base, by_row, by_col, out = mats.effective_base[k], mats.lower_by_row[k], mats.lower_by_col[k], lower[k]
        col_force = coef_k * row_forces[k]
        for d in range(half + 1):
            out[d] = base[d] + coef_k * row_forces[k + d] * by_row[d] + col_force * by_col[d]
    for e in range(mats.shared_k.shape[0]):
        lower[mats.shared_k[e], mats.shared_d[e]] += coef_k * mats.shared_values[e] * n_forces[mats.shared_beams[e]]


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
def _rest_of_load(r, f, mats, scheme, n_forces, row_forces, u, v, padded, scratch, scratch2):
    """r[:n] <- f - K u - C v with C = a M + b K: f - K (u + b v) - a M v (padded: zeros at
    both ends, scratch, scratch2: any n values)."""
    n, half = u.shape[0], mats.half
    for i in range(n):
        padded[half + i] = u[i] + scheme.rayleigh_stiffness * v[i]
    _diagonals_times(scratch, mats.bending_diagonals, padded, half)
    _diagonals_times(scratch2, mats.geo_diagonals, padded, half)
    for e in range(mats.plate_rows.shape[0]):
        i = mats.plate_rows[e]
        scratch[i] += mats.plate_values[e] * n_forces[mats.plate_beams[e]] * padded[i + mats.plate_cols[e]]
    for i in range(n):
        r[i] = f[i] - (scratch[i] + row_forces[i] * scratch2[i])
    if scheme.rayleigh_mass != 0.0:
        for i in range(n):
            padded[half + i] = v[i]
        _diagonals_times(scratch, mats.mass_diagonals, padded, half)
        for i in range(n):
            r[i] -= scheme.rayleigh_mass * scratch[i]


@njit(cache=True)
def advance(u, v, a, f_old, f_new, pressures, mats_fields, scheme_fields, start, record, record_dofs):
    """_advance with mats and scheme given as plain tuples, tuple(PaperMatrices) and
    tuple(PaperScheme): a call's arguments are typed several microseconds faster than
    with the NamedTuples themselves (this runs once per block of steps)."""
    return _advance(u, v, a, f_old, f_new, pressures, PaperMatrices(*mats_fields), PaperScheme(*scheme_fields),
                    start, record, record_dofs)


@njit(cache=True)
def _advance(u, v, a, f_old, f_new, pressures, mats, scheme, start, record, record_dofs):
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
    coef_m = 1.0 + (1.0 - al) * ga * dt * scheme.rayleigh_mass
    coef_k = (1.0 - al) * be * dt * dt + (1.0 - al) * ga * dt * scheme.rayleigh_stiffness
    width = mats.mass.shape[1]
    eff = np.empty((n, width))  # banded LU storage, for the mass and an unstable arm
    lower = np.empty((n + half, half + 1))
    piv = np.empty(n, dtype=np.int64)
    inv_diag = np.empty(n)
    n_forces = np.empty(6)
    row_forces = np.empty(n + 2 * half)
    scratch2 = np.empty(n)
    r = np.zeros(n + half)
    padded = np.zeros(n + 2 * half)
    scratch = np.empty(n)
    u_mix = np.empty(n)
    v_mix = np.empty(n)
    u_pred = np.empty(n)
    v_pred = np.empty(n)
    f_mix = np.empty(n)
    for s in range(pressures.shape[0]):
        _axial_forces(n_forces, mats, pressures[s])
        _row_forces(row_forces, mats, n_forces)
        if start and s == 0:
            _rest_of_load(r, f_new, mats, scheme, n_forces, row_forces, u, v, padded, scratch, scratch2)
            eff[:, :] = mats.mass
            band_factor(eff, piv, half)
            band_solve(eff, piv, r[:n], half)
            a[:] = r[:n]
            f_old = f_new
        _effective_lower(lower, mats, n_forces, row_forces, coef_k)
        positive = _factor(lower, inv_diag, n, half)
        if not positive:  # an unstable arm: banded LU of the whole band
            _stiffness(eff, mats, n_forces)
            for i in range(n):
                for j in range(width):
                    eff[i, j] = coef_m * mats.mass[i, j] + coef_k * eff[i, j]
            band_factor(eff, piv, half)
            for i in range(n):
                if eff[i, half] == 0.0:
                    return -1
        for i in range(n):
            u_pred[i] = u[i] + dt * v[i] + dt * dt * (0.5 - be) * a[i]
            v_pred[i] = v[i] + dt * (1.0 - ga) * a[i]
            u_mix[i] = (1.0 - al) * u_pred[i] + al * u[i]
            v_mix[i] = (1.0 - al) * v_pred[i] + al * v[i]
            f_mix[i] = (1.0 - al) * f_new[i] + al * f_old[i]
        _rest_of_load(r, f_mix, mats, scheme, n_forces, row_forces, u_mix, v_mix, padded, scratch, scratch2)
        if positive:
            _factor_solve(lower, inv_diag, r, n, half)
        else:
            band_solve(eff, piv, r[:n], half)
        for i in range(n):
            u_mix[i] = u_pred[i] + be * dt * dt * r[i]  # the new state, checked first
            v_mix[i] = v_pred[i] + ga * dt * r[i]
        if not _state_ok(u_mix, v_mix, mats, scheme):
            return s
        u[:] = u_mix
        v[:] = v_mix
        a[:] = r[:n]
        f_old = f_new
        if record.shape[0] > 0:
            for j in range(record_dofs.shape[0]):
                record[s, j] = u[record_dofs[j]]
    return pressures.shape[0]
