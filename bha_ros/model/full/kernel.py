"""Compiled assembly of the corotational elements (numba), the fast path of Structure.

The elements of element_kernel.py (energy, forces and the closed-form tangent in master
coordinates of corotational.py's element), written as scalar loops so that numba compiles
them once (cached on disk) and a force evaluation of the whole arm costs microseconds
instead of a few hundred numpy calls.
hht_step runs a whole time step (its mass and damping matrices, Newton, banded elimination)
in one call, so that a step of a small structure costs tens of microseconds.
`AVAILABLE` is False without numba; Structure then uses the numpy implementation, and a
test checks that both give the same numbers.

Arguments come grouped in named tuples built once per structure or step (numba compiles
them as typed records): `mesh` (Structure.kernel_mesh: element ends, offsets, DOF map),
`inertia` (Structure.kernel_inertia), `mat` (an ElementMaterial), `loads`
(dynamics.StepLoads), `settings` (dynamics.StepSettings) and the `state` of the step
(dynamics.DynamicState). A Python loop calling once per step passes them as plain tuples
instead (dynamics.step_at_pressures), which numba converts several times faster.

Matrices of the time step are banded (an element couples two neighbouring masters, so
entry (i, j) is zero for |i - j| > mesh.half_band, whatever the mesh size): they are stored
as (ndof, 3 half + 1) arrays with entry (i, j) at [i, j - i + half], room for the fill of
the banded LU with row pivoting (j - i up to 2 half). Every loop of a step then runs over
the band only, so its cost grows linearly with the mesh. The static solver's matrices
(assemble) stay dense.
"""
from __future__ import annotations

from enum import IntEnum

import numpy as np

from bha_ros.model.banded import AVAILABLE as AVAILABLE  # re-exported: Structure reads kernel.AVAILABLE
from bha_ros.model.banded import _ix, band_factor, band_solve, njit, row_dot
from bha_ros.model.full.element_kernel import (
    _col,
    _cross,
    _dot,
    _lin,
    _rotate,
    element_arc,
    element_master,
    element_tangent,
)

# hht_step recomputes its Jacobian after this many iterations with one (a slowly
# converging kept Jacobian costs more residual evaluations than a fresh tangent)
_KEPT_ITERATIONS = 8
# ... and evaluates the tangent with the residual when the residual expected there (the last
# one times the last reduction) is below this many tolerances; a tangent at an iterate whose
# residual was below _NEAR tolerances serves as the end state's (the iterates after it move
# by Newton corrections of that size: about 1e-8 m here)
_LAST_GUESS = 1.0
_NEAR = 10.0


class Outcome(IntEnum):
    """How a compiled step or run of steps ended; the kernels return the int value (numba
    compiles the members as constants), Python reads it as Outcome(value)."""

    DONE = 0           # every step taken, each new state within the bounds
    NOT_CONVERGED = 1  # the compiled Newton did not converge: take the step the safeguarded way
    OUT_OF_BOUNDS = 2  # the new state is outside the bounds: NumericalFault, the state before kept


# band_factor keeps a diagonal pivot of the step's Jacobian that is at least this fraction
# of the largest entry below it in its column (the multipliers then at most 10)
_PIVOT_THRESHOLD = 0.1


@njit(inline="always", cache=True)
def _at(row, col, half):
    """Storage column of matrix entry (row, col): dense if half < 0, else banded with half
    bandwidth `half` (entry at [row, col - row + half]; see the module docstring)."""
    return col if half < 0 else col - row + half



@njit(cache=True)
def assemble(x, q, mesh, mat, tangent):
    """Energy (J), force vector (ndof,) and, if `tangent`, the tangent (ndof, ndof) of all
    elements."""
    force = np.empty(mesh.ndof)
    stiff = np.empty((mesh.ndof, mesh.ndof) if tangent else (0, 0))
    total = assemble_into(force, stiff, x, q, mesh, mat, tangent, -1)
    return total, force, stiff


@njit(cache=True)
def assemble_into(force, stiff, x, q, mesh, mat, tangent, half):
    """assemble() into given arrays (overwritten; stiff untouched unless `tangent`; stiff
    dense if half < 0, else banded), so that the time step reuses its work arrays; returns
    the energy (J). One loop over the elements per case, so that the residual's does not
    carry the tangent's code and work arrays."""
    end_master, offsets = mesh.end_master, mesh.offsets
    force[:] = 0.0
    f0 = np.empty(12)
    total = 0.0
    if not tangent:
        for n in range(end_master.shape[0]):
            m1, m2 = end_master[n, 0], end_master[n, 1]
            total += element_master(x[m1], q[m1], offsets[n, 0], x[m2], q[m2], offsets[n, 1], mat, n, f0)
            _add_element(force, stiff, mesh.dofs, n, f0, f0, False, half)
        return total
    stiff[:, :] = 0.0
    k_el = np.empty((12, 12))
    grad = np.empty((5, 12))
    hess = np.empty((4, 12))
    mats = np.empty((11, 3, 3))
    lin = np.empty((3, 3, 12))
    for n in range(end_master.shape[0]):
        m1, m2 = end_master[n, 0], end_master[n, 1]
        total += element_tangent(x[m1], q[m1], offsets[n, 0], x[m2], q[m2], offsets[n, 1], mat, n, f0, k_el,
                                 grad, hess, mats, lin)
        _add_element(force, stiff, mesh.dofs, n, f0, k_el, True, half)
    return total


@njit(inline="always", cache=True)
def _add_element(force, stiff, dofs, n, f0, k_el, tangent, half):
    """Add element n's end forces f0 (12,) to force and, if `tangent`, its tangent k_el
    (12, 12) to stiff (dense if half < 0, else banded); an end's six DOF are consecutive
    from dofs[n, 6 side] (or clamped)."""
    for si in range(2):
        bi = dofs[n, 6 * si]
        if bi < 0:
            continue
        for r in range(6):
            force[bi + r] += f0[6 * si + r]
        if tangent:
            for sj in range(2):
                bj = dofs[n, 6 * sj]
                if bj >= 0:
                    _add_block6(stiff, bi, bj, k_el, 6 * si, 6 * sj, half)


@njit(inline="always", cache=True)
def _add_block6(out, bi, bj, blk, r0, c0, half):
    """out[bi + r, bj + c] += blk[r0 + r, c0 + c] for r, c < 6 (out dense if half < 0, else
    banded): one master pair's block of an element matrix, the columns of a row adjacent in
    either storage (unsigned indices, see banded._ix: a vectorised row)."""
    for r in range(6):
        row = bi + r
        first = _ix(_at(row, bj, half))
        for c in range(_ix(6)):
            out[row, first + c] += blk[r0 + r, _ix(c0) + c]


@njit(cache=True)
def update(x, q, free, delta):
    """New (x, q): X += dx, Q = exp(dtheta) Q on the free masters (Rodrigues, series near 0)."""
    x = x.copy()
    q = q.copy()
    update_into(x, q, free, delta)
    return x, q


@njit(cache=True)
def update_into(x, q, free, delta):
    """update() in place."""
    rot = np.empty((3, 3))
    for j in range(free.shape[0]):
        m = free[j]
        for i in range(3):
            x[m, i] += delta[6 * j + i]
        tx, ty, tz = delta[6 * j + 3], delta[6 * j + 4], delta[6 * j + 5]
        a2 = tx * tx + ty * ty + tz * tz
        if a2 < 1e-8:
            a = 1.0 - a2 / 6.0
            b = 0.5 - a2 / 24.0
        else:
            ang = np.sqrt(a2)
            a = np.sin(ang) / ang
            b = (1.0 - np.cos(ang)) / a2
        t = (tx, ty, tz)
        for i in range(3):
            for k in range(3):
                rot[i, k] = b * t[i] * t[k]
            rot[i, i] += 1.0 - b * a2
        rot[0, 1] -= a * tz
        rot[1, 0] += a * tz
        rot[0, 2] += a * ty
        rot[2, 0] -= a * ty
        rot[1, 2] -= a * tx
        rot[2, 1] += a * tx
        old = (q[m, 0, 0], q[m, 0, 1], q[m, 0, 2], q[m, 1, 0], q[m, 1, 1], q[m, 1, 2], q[m, 2, 0], q[m, 2, 1],
               q[m, 2, 2])
        for i in range(3):
            for k in range(3):
                q[m, i, k] = rot[i, 0] * old[k] + rot[i, 1] * old[3 + k] + rot[i, 2] * old[6 + k]


@njit(cache=True)
def mass_blocks(out, q, inertia, half):
    """Write the rotation-dependent blocks of the spatial mass matrix into out (dense if
    half < 0, else banded): -[Q s]x, [Q s]x and Q J Q^T for each master in inertia.rotating."""
    masters, j_master = inertia.rotating, inertia.inertia
    for j in range(masters.shape[0]):
        m = masters[j]
        i0 = 6 * inertia.dof_of_master[m]
        qm = q[m]
        a = _rotate(qm, inertia.first_moment[m])
        sk = ((0.0, -a[2], a[1]), (a[2], 0.0, -a[0]), (-a[1], a[0], 0.0))
        for r in range(3):
            for c in range(3):
                out[i0 + r, _at(i0 + r, i0 + 3 + c, half)] = -sk[r][c]
                out[i0 + 3 + r, _at(i0 + 3 + r, i0 + c, half)] = sk[r][c]
                acc = 0.0
                for u in range(3):
                    for v in range(3):
                        acc += qm[r, u] * j_master[m, u, v] * qm[c, v]
                out[i0 + 3 + r, _at(i0 + 3 + r, i0 + 3 + c, half)] = acc


@njit(cache=True)
def geometry(x, q, mesh):
    """End positions (n_el, 2, 3) and Hermite arc lengths (n_el,) of all elements, m."""
    end_master = mesh.end_master
    n_el = end_master.shape[0]
    ends = np.empty((n_el, 2, 3))
    arc = np.empty(n_el)
    for n in range(n_el):
        for side in range(2):
            m = end_master[n, side]
            a = _rotate(q[m], mesh.offsets[n, side])
            for i in range(3):
                ends[n, side, i] = x[m, i] + a[i]
        x1 = (ends[n, 0, 0], ends[n, 0, 1], ends[n, 0, 2])
        x2 = (ends[n, 1, 0], ends[n, 1, 1], ends[n, 1, 2])
        arc[n] = element_arc(x1, q[end_master[n, 0]], x2, q[end_master[n, 1]])
    return ends, arc


@njit(inline="always", cache=True)
def _add_translation_block(out, i0, j0, p, q, e, mirror, half):
    """Add the (translation, translation) block p e e^T + q I of an element's consistent
    correction at matrix rows i0.., columns j0.. (see consistent_correction), kg; also its
    transpose at (j0, i0) if `mirror`. The storage indices unsigned (fewer instructions,
    see banded._ix), as in the other blocks."""
    for r in range(3):
        first = _ix(_at(i0 + r, j0, half))
        for c in range(3):
            val = p * e[r] * e[c] + (q if r == c else 0.0)
            out[i0 + r, first + _ix(c)] += val
            if mirror:
                out[j0 + c, _ix(_at(j0 + c, i0 + r, half))] += val


@njit(inline="always", cache=True)
def _add_coupling_block(out, i0, j0, p, q, w, e, a, g, half):
    """Add the (translation of end i, rotation of end j) block -w [e]x - p e g^T - q [a]x
    = -[w e + q a]x - p e g^T (a = a_j, g = e x a_j) at rows i0.., columns j0.., and its
    transpose, kg m."""
    s = _lin(w, e, q, a)
    sx = ((0.0, s[2], -s[1]), (-s[2], 0.0, s[0]), (s[1], -s[0], 0.0))  # -[s]x
    for r in range(3):
        pe = p * e[r]
        first = _ix(_at(i0 + r, j0, half))
        for c in range(3):
            val = sx[r][c] - pe * g[c]
            out[i0 + r, first + _ix(c)] += val
            out[j0 + c, _ix(_at(j0 + c, i0 + r, half))] += val


@njit(inline="always", cache=True)
def _add_rotation_block(out, i0, j0, p, q, w_ij, w_ji, t, e, a_i, a_j, g_i, g_j, mirror, half):
    """Add the (rotation of end i, rotation of end j) block, kg m^2,
    (t + w_ji e.a_j + w_ij e.a_i + q a_i.a_j) I - t e e^T - w_ji a_j e^T - w_ij e a_i^T
    + p g_i g_j^T - q a_j a_i^T
    = diag I - e (t e + w_ij a_i)^T - a_j (w_ji e + q a_i)^T + p g_i g_j^T,
    at rows i0.., columns j0.. (and transposed if `mirror`)."""
    diag = t + w_ji * _dot(e, a_j) + w_ij * _dot(e, a_i) + q * _dot(a_i, a_j)
    h = _lin(t, e, w_ij, a_i)
    k = _lin(w_ji, e, q, a_i)
    for r in range(3):
        er, ar, pg = e[r], a_j[r], p * g_i[r]
        first = _ix(_at(i0 + r, j0, half))
        for c in range(3):
            val = (diag if r == c else 0.0) - er * h[c] - ar * k[c] + pg * g_j[c]
            out[i0 + r, first + _ix(c)] += val
            if mirror:
                out[j0 + c, _ix(_at(j0 + c, i0 + r, half))] += val


@njit(cache=True)
def consistent_correction(out, x, q, mesh, element_mass, half):
    """Add, per element, consistent minus lumped mass in master coordinates to out (dense
    if half < 0, else banded; see Structure._consistent_correction for the blocks).

    In closed form: with e the chord direction, a_i the end offsets in the base frame and
    S_i = [a_i]x, the element blocks in end coordinates are uu_ij = p_ij e e^T + q_ij I,
    ut_ij = -w_ij [e]x and tt_ij = t_ij (I - e e^T); the master coordinates
    (u_end = u_master - S_i th_master) turn them into
      (u_i, u_j):   p_ij e e^T + q_ij I
      (u_i, th_j):  -w_ij [e]x - p_ij e g_j^T - q_ij S_j                     (g_j = e x a_j)
      (th_i, th_j): t_ij (I - e e^T) - w_ji (a_j e^T - (e.a_j) I) - w_ij (e a_i^T - (e.a_i) I)
                    + p_ij g_i g_j^T - q_ij (a_j a_i^T - (a_i.a_j) I)
    ([a]x [b]x = b a^T - (a.b) I), the rest by symmetry: the 3 x 3 products of the
    transformation T^T blk T written out, no 12 x 12 matrix (a third of the work). An end's
    DOF are its master's six, consecutive from mesh.dofs[n, 6 i] (or all clamped), as
    mass_blocks has them."""
    end_master, offsets, dofs = mesh.end_master, mesh.offsets, mesh.dofs
    for n in range(end_master.shape[0]):
        m1, m2 = end_master[n, 0], end_master[n, 1]
        a1 = _rotate(q[m1], offsets[n, 0])
        a2 = _rotate(q[m2], offsets[n, 1])
        c = (x[m2, 0] + a2[0] - x[m1, 0] - a1[0], x[m2, 1] + a2[1] - x[m1, 1] - a1[1],
             x[m2, 2] + a2[2] - x[m1, 2] - a1[2])
        l = np.sqrt(_dot(c, c))
        e = (c[0] / l, c[1] / l, c[2] / l)
        g1, g2 = _cross(e, a1), _cross(e, a2)
        m = element_mass[n]
        k = m / 420.0
        kl = k * l
        # translations: axial m/6 [2 1; 1 2], transverse m/420 [156 54; 54 156], minus m/2 I
        p_d, q_d = m / 3.0 - 156.0 * k, 156.0 * k - m / 2.0
        p_o, q_o = m / 6.0 - 54.0 * k, 54.0 * k
        # rotations: m l^2/420 [4 -3; -3 4] minus the lumped m l^2/24 (transverse only)
        t_d, t_o = 4.0 * kl * l - m * l * l / 24.0, -3.0 * kl * l
        # translation-rotation: Hermite w_i theta_j coefficients [22 -13; 13 -22] m l/420
        w11, w12, w21, w22 = 22.0 * kl, -13.0 * kl, 13.0 * kl, -22.0 * kl
        b1, b2 = dofs[n, 0], dofs[n, 6]  # first DOF of each end, -1 if clamped
        if b1 >= 0:
            _add_translation_block(out, b1, b1, p_d, q_d, e, False, half)
            _add_coupling_block(out, b1, b1 + 3, p_d, q_d, w11, e, a1, g1, half)
            _add_rotation_block(out, b1 + 3, b1 + 3, p_d, q_d, w11, w11, t_d, e, a1, a1, g1, g1, False, half)
        if b2 >= 0:
            _add_translation_block(out, b2, b2, p_d, q_d, e, False, half)
            _add_coupling_block(out, b2, b2 + 3, p_d, q_d, w22, e, a2, g2, half)
            _add_rotation_block(out, b2 + 3, b2 + 3, p_d, q_d, w22, w22, t_d, e, a2, a2, g2, g2, False, half)
        if b1 >= 0 and b2 >= 0:
            _add_translation_block(out, b1, b2, p_o, q_o, e, True, half)
            _add_coupling_block(out, b1, b2 + 3, p_o, q_o, w12, e, a2, g2, half)
            _add_coupling_block(out, b2, b1 + 3, p_o, q_o, w21, e, a1, g1, half)
            _add_rotation_block(out, b1 + 3, b2 + 3, p_o, q_o, w12, w21, t_o, e, a1, a2, g1, g2, True, half)


@njit(cache=True)
def _gravity_residual(r, q, free, inertia, g_vec):
    """Subtract from the residual r the rotation-dependent gravity moments of the masses
    off a master point (inertia.offset_masses: free-DOF index; offset_moments, kg m)."""
    g_masters = inertia.offset_masses
    for j in range(g_masters.shape[0]):
        i0 = 6 * g_masters[j]
        arm = _rotate(q[free[g_masters[j]]], inertia.offset_moments[j])
        mom = _cross(arm, (g_vec[0], g_vec[1], g_vec[2]))
        for u in range(3):
            r[i0 + 3 + u] -= mom[u]


@njit(cache=True)
def _gravity_tangent(kt, q, free, inertia, g_vec, half):
    """Add the derivative of those moments' residual, a g^T - (a.g) I with a = Q s, to the
    banded kt."""
    g_masters = inertia.offset_masses
    for j in range(g_masters.shape[0]):
        i0 = 6 * g_masters[j]
        arm = _rotate(q[free[g_masters[j]]], inertia.offset_moments[j])
        ag = _dot(arm, g_vec)
        for u in range(3):
            kt[i0 + 3 + u, half] += ag
            for w in range(3):
                kt[i0 + 3 + u, w - u + half] -= arm[u] * g_vec[w]



@njit(cache=True)
def _step_jacobian(jac, piv, lead, kt, alpha, half):
    """jac = lead + (1 + alpha) kt (banded), factorised with threshold pivoting: the
    mass over beta dt^2 makes the diagonal strong (on the default mesh every pivot is more
    than a sixth of its column's largest entry), so the pivots stand without swaps or fill
    and the LU costs about half that of classic partial pivoting; on fine meshes the few
    weaker rotation pivots are swapped."""
    for i in range(jac.shape[0]):
        for c in range(np.uint64(2 * half + 1)):  # unsigned: vectorised (see banded._ix)
            jac[i, c] = lead[i, c] + (1.0 + alpha) * kt[i, c]
        for c in range(np.uint64(2 * half + 1), np.uint64(jac.shape[1])):
            jac[i, c] = 0.0
    band_factor(jac, piv, half, _PIVOT_THRESHOLD)


@njit(cache=True)
def _end_point(x, q, m, offset):
    """World position of an element end at offset (m, master frame) from master m."""
    a = _rotate(q[m], offset)
    return (x[m, 0] + a[0], x[m, 1] + a[1], x[m, 2] + a[2])


@njit(cache=True)
def _element_arcs(x, q, end_master, offsets):
    """(n_el,) Hermite arc length of each element, m."""
    arcs = np.empty(end_master.shape[0])
    for n in range(end_master.shape[0]):
        m1, m2 = end_master[n, 0], end_master[n, 1]
        arcs[n] = element_arc(_end_point(x, q, m1, offsets[n, 0]), q[m1], _end_point(x, q, m2, offsets[n, 1]), q[m2])
    return arcs


@njit(cache=True)
def _extremes(arcs, q, v, end_master, l0):
    """state_extremes of a finite state whose element arc lengths are arcs."""
    low, high, turn = np.inf, -np.inf, 0.0
    for n in range(end_master.shape[0]):
        strain = arcs[n] / l0[n] - 1.0
        low = min(low, strain)
        high = max(high, strain)
        c = _dot(_col(q[end_master[n, 0]], 2), _col(q[end_master[n, 1]], 2))
        turn = max(turn, np.arccos(min(1.0, max(-1.0, c))))
    speed = 0.0
    for j in range(v.shape[0] // 6):
        speed = max(speed, np.sqrt(v[6 * j] ** 2 + v[6 * j + 1] ** 2 + v[6 * j + 2] ** 2))
    return True, low, high, turn, speed


@njit(cache=True)
def _finite(x, q, v):
    return np.isfinite(x).all() and np.isfinite(q).all() and np.isfinite(v).all()


@njit(cache=True)
def state_extremes(x, q, v, end_master, offsets, l0):
    """(finite, smallest and largest element strain, largest element bend (rad), largest
    node speed (m/s)) of a state: strain = Hermite arc length / l0 - 1, bend = angle
    between an element's end tangents, speed of the masters' translation (v may be empty).
    end_master, offsets: as KernelMesh's (plain arrays: a Python caller per step)."""
    if not _finite(x, q, v):
        return False, 0.0, 0.0, 0.0, 0.0
    return _extremes(_element_arcs(x, q, end_master, offsets), q, v, end_master, l0)


@njit(cache=True)
def within_bounds(extremes, bounds):
    """Whether a state with these state_extremes is within bounds: (smallest strain,
    largest strain, largest bend (rad), largest node speed (m/s)), a tuple of floats.
    The one check of every path: compiled in the kernels, its Python original
    (`within_bounds.py_func`) where Python checks extremes a kernel returned."""
    finite, low, high, turn, speed = extremes
    return finite and bounds[0] <= low and high <= bounds[1] and turn <= bounds[2] and speed <= bounds[3]


@njit(inline="always", cache=True)
def step_matrices(state, inertia, mesh, settings):
    """The banded matrices hht_step builds at the start of a step from `state`: the mass
    matrix (inertia.base_mass plus the rotation-dependent blocks, plus the consistent-mass
    correction if inertia.element_mass is not empty), Rayleigh damping
    C = damping_mass M + damping_stiffness sym(tangent) and the lead matrix
    c_a M + (1 + alpha) c_v C of the Newmark increment (c_a = 1 / (beta dt^2),
    c_v = gamma / (beta dt))."""
    x0, q0, _, _, _, k0 = state
    ndof, half = mesh.ndof, mesh.half_band
    dt, alpha = settings.dt, settings.alpha
    mass = inertia.base_mass.copy()
    mass_blocks(mass, q0, inertia, half)
    if inertia.element_mass.shape[0] > 0:
        consistent_correction(mass, x0, q0, mesh, inertia.element_mass, half)
    beta = 0.25 * (1.0 - alpha) ** 2
    c_a = 1.0 / (beta * dt * dt)
    c_v = (0.5 - alpha) / (beta * dt)
    b_half = settings.damping_stiffness * 0.5
    width = k0.shape[1]
    damp = np.zeros((ndof, width))
    lead = np.zeros((ndof, width))
    for i in range(ndof):
        for c in range(max(0, half - i), min(2 * half + 1, ndof - i + half)):
            j = i + c - half
            damp[i, c] = settings.damping_mass * mass[i, c] + b_half * (k0[i, c] + k0[j, i - j + half])
            lead[i, c] = c_a * mass[i, c] + (1.0 + alpha) * c_v * damp[i, c]
    return mass, damp, lead


@njit(cache=True)
def hht_step(state, k_before, inertia, mesh, loads, settings):
    """One HHT-alpha step by Newton with a kept Jacobian (the fast path of
    dynamics.hht_step) from `state` (x, q, v, a, static residual, banded static tangent)
    under the end-of-step `loads` (material, gravity field, dead external forces on the
    DOF; the gravity of the master masses is added here).

    Builds the step's matrices as the Python path does (step_matrices: mass, damping, lead
    at the start of the step, banded). Newton starts with the
    state's tangent in its Jacobian and recomputes it only when an iteration fails to cut
    the residual by settings.contraction or after _KEPT_ITERATIONS iterations with it (a
    tangent costs several residual evaluations: most steps then need none but the one at the
    end, which the next step's damping and first Jacobian need). That one is evaluated with
    the residual when the evaluation is expected to be the last (the residual converges
    linearly with a kept Jacobian: the last reduction predicts the next); should it not be
    the last after all, Newton goes on with the kept Jacobian, and that tangent serves as the
    end state's if its residual was within _NEAR tolerances (else one is evaluated at the end).
    k_before: the tangent of the state one step (of this dt) before, or a (0, 0) array if
    there is none: the first Jacobian then takes the tangent extrapolated to the end of the
    step, 2 tangent - k_before (the damping takes the state's own), which saves about one
    iteration in three on a smooth motion.
    settings.max_rotation (rad) caps both an iteration and the whole step of any master.
    Returns (converged, x, q, v, a, static residual, banded static tangent at the end state,
    iterations); on failure the caller takes the safeguarded path."""
    x0, q0, v0, a0, r0, k0 = state
    mat, g_vec = loads.material, loads.gravity
    free, ndof, half = mesh.free, mesh.ndof, mesh.half_band
    dt, alpha = settings.dt, settings.alpha
    ext = loads.external.copy()
    for j in range(free.shape[0]):  # weight of the master masses
        for u in range(3):
            ext[6 * j + u] += inertia.mass[free[j]] * g_vec[u]
    mass, damp, lead = step_matrices(state, inertia, mesh, settings)
    beta = 0.25 * (1.0 - alpha) ** 2
    gamma = 0.5 - alpha
    c_a = 1.0 / (beta * dt * dt)
    c_v = gamma / (beta * dt)
    width = k0.shape[1]
    # acc = c_a delta + acc_c and vel = c_v delta + vel_c (Newmark), so the HHT residual
    # M acc + (1 + alpha) (C vel + r) - alpha (C v0 + r0) is lead delta + fixed + (1 + alpha) r:
    # one band product per iteration
    acc_c = np.empty(ndof)
    vel_c = np.empty(ndof)
    for i in range(ndof):
        acc_c[i] = -c_a * (dt * v0[i] + dt * dt * (0.5 - beta) * a0[i])
        vel_c[i] = v0[i] + dt * ((1.0 - gamma) * a0[i] + gamma * acc_c[i])
    fixed = np.empty(ndof)
    for i in range(ndof):
        fixed[i] = (row_dot(mass, i, acc_c, half) + (1.0 + alpha) * row_dot(damp, i, vel_c, half)
                    - alpha * (row_dot(damp, i, v0, half) + r0[i]))
    delta = dt * v0 + 0.5 * dt * dt * a0
    x, q = update(x0, q0, free, delta)
    f = np.empty(ndof)
    r = np.empty(ndof)
    kt = k0.copy()
    if k_before.shape[0] == ndof:  # the Jacobian's tangent extrapolated to the step's end
        for i in range(ndof):
            for c in range(width):
                kt[i, c] += k0[i, c] - k_before[i, c]
    jac = np.empty((ndof, width))
    piv = np.empty(ndof, dtype=np.int64)
    _step_jacobian(jac, piv, lead, kt, alpha, half)
    res = np.empty(ndof)
    step = np.empty(ndof)
    last_size = np.inf
    ratio = 1.0  # the last iteration's residual reduction
    kept = 0  # iterations since the Jacobian was built
    near = False  # kt is the tangent at an iterate within _NEAR tolerances of convergence
    for it in range(settings.max_iterations):
        # the tangent with the residual when this evaluation is likely the last (a tangent
        # is needed at the end state, and one call costs less than two)
        fresh = not near and last_size * ratio <= _LAST_GUESS * settings.tol  # the residual expected here
        assemble_into(f, kt, x, q, mesh, mat, fresh, half)
        for i in range(ndof):
            r[i] = f[i] - ext[i]
        _gravity_residual(r, q, free, inertia, g_vec)
        if fresh:
            _gravity_tangent(kt, q, free, inertia, g_vec, half)
        size = 0.0
        for i in range(ndof):
            res[i] = row_dot(lead, i, delta, half) + fixed[i] + (1.0 + alpha) * r[i]
            val = abs(res[i]) if i % 6 < 3 else abs(res[i]) / settings.length_scale
            if val > size:
                size = val
        if not np.isfinite(size):
            return False, x, q, v0, a0, r, kt, it
        if fresh:
            near = size <= _NEAR * settings.tol
        if size <= settings.tol:
            # a master turning more than max_rotation in one step is a violent transient:
            # leave it to the safeguarded path (which may split the step)
            for j in range(ndof // 6):
                turn = np.sqrt(delta[6 * j + 3] ** 2 + delta[6 * j + 4] ** 2 + delta[6 * j + 5] ** 2)
                if turn > settings.max_rotation:
                    return False, x, q, v0, a0, r, kt, it
            if not near:  # the tangent here: the next step's damping and first Jacobian
                assemble_into(f, kt, x, q, mesh, mat, True, half)
                _gravity_tangent(kt, q, free, inertia, g_vec, half)
            acc = np.empty(ndof)
            vel = np.empty(ndof)
            for i in range(ndof):
                acc[i] = c_a * delta[i] + acc_c[i]
                vel[i] = c_v * delta[i] + vel_c[i]
            return True, x, q, vel, acc, r, kt, it
        kept += 1
        if size > settings.contraction * last_size or kept > _KEPT_ITERATIONS:
            # the kept Jacobian does not converge fast: the tangent here, then full Newton
            if not fresh:
                assemble_into(f, kt, x, q, mesh, mat, True, half)
                _gravity_tangent(kt, q, free, inertia, g_vec, half)
            _step_jacobian(jac, piv, lead, kt, alpha, half)
            kept = 0
            near = size <= _NEAR * settings.tol
        # the reduction by this Jacobian (none known after its first iteration with it)
        ratio = size / last_size if kept > 1 else 1.0
        last_size = size
        for i in range(ndof):
            step[i] = -res[i]
        band_solve(jac, piv, step, half)
        rot, trans = 0.0, 0.0
        for j in range(ndof // 6):
            tr = np.sqrt(step[6 * j] ** 2 + step[6 * j + 1] ** 2 + step[6 * j + 2] ** 2)
            ro = np.sqrt(step[6 * j + 3] ** 2 + step[6 * j + 4] ** 2 + step[6 * j + 5] ** 2)
            trans = max(trans, tr)
            rot = max(rot, ro)
        scale = min(1.0, settings.max_rotation / max(rot, 1e-300),
                    settings.max_translation / max(trans, 1e-300))
        for i in range(ndof):
            step[i] *= scale
        update_into(x, q, free, step)
        for i in range(ndof):
            delta[i] += step[i]
    return False, x, q, v0, a0, r, kt, settings.max_iterations


@njit(cache=True)
def material_at(mat, law, p):
    """Write the element constants at bellows pressures p (Pa, (6,)) into mat's arrays
    (ea, eps_rest, n_stiff; l0, ei, gj do not depend on pressure): the model's one axial law.

    Per bellows, with EA0 = law.ea0 (k_axial L, N) and the linear strain
    q = p A_eff / EA0: force balance p A_eff = EA0 (eps + eps^2 / (2 eps_s)), the
    convolutions stiffening linearly with strain, so the free axial strain is
    eps = 2 q / (1 + sqrt(1 + 2 q / eps_s)) and the stiffness EA = EA0 (1 + eps / eps_s);
    with eps_s = law.stiffening_strain <= 0 the law is linear, eps = q, EA = EA0. The
    stiffening tension is p A_s - law.flow_tension (the paper's rho A V^2)."""
    eps = np.empty(6)
    ea = np.empty(6)
    tension = np.empty(6)
    for b in range(6):
        q = p[b] * law.effective_area / law.ea0[b]
        if law.stiffening_strain > 0.0:
            eps[b] = 2.0 * q / (1.0 + np.sqrt(1.0 + 2.0 * q / law.stiffening_strain))
            ea[b] = law.ea0[b] * (1.0 + eps[b] / law.stiffening_strain)
        else:
            eps[b] = q
            ea[b] = law.ea0[b]
        tension[b] = p[b] * law.stiffening_area - law.flow_tension[b]
    for e in range(law.element_bellows.shape[0]):
        b = law.element_bellows[e]
        mat.ea[e] = ea[b]
        mat.eps_rest[e] = eps[b]
        mat.n_stiff[e] = tension[b]


@njit(cache=True)
def run_steps(state, k_before, arm, pressures, first, record):
    """Steps first, first + 1, ... of a run, step k at the pressures pressures[k], each by
    hht_step, each new state checked by within_bounds.

    arm: (inertia, mesh, loads, settings, law, bounds) as hht_step and within_bounds take
    them (loads: its material arrays are overwritten per step by material_at; gravity and
    external forces as given). record: (tip, bellows_elements, tip_x, tip_q, bellows_m):
    per step k the tip master's position tip_x[k] and rotation tip_q[k] and the bellows
    lengths bellows_m[k] (sum of the arc lengths of bellows_elements[b], each bellows'
    elements) are written. k_before: as hht_step's, for the first of the steps.

    Returns (steps done, Outcome value (DONE; NOT_CONVERGED or OUT_OF_BOUNDS at step
    `steps done`), the state after the last step done (x, q, v, a, residual, tangent), the
    tangent one step before that state (k_before of the next step), the rejected state's
    (x, q, v))."""
    inertia, mesh, loads, settings, law, bounds = arm
    tip, lengths, tip_x, tip_q, bellows_m = record
    x, q, v, a, r, k = state
    for s in range(first, pressures.shape[0]):
        material_at(loads.material, law, pressures[s])
        ok, x1, q1, v1, a1, r1, k1, _ = hht_step((x, q, v, a, r, k), k_before, inertia, mesh, loads, settings)
        if not ok:
            return s, Outcome.NOT_CONVERGED.value, (x, q, v, a, r, k), k_before, (x1, q1, v1)
        extremes = state_extremes(x1, q1, v1, mesh.end_master, mesh.offsets, loads.material.l0)
        if not within_bounds(extremes, bounds):
            return s, Outcome.OUT_OF_BOUNDS.value, (x, q, v, a, r, k), k_before, (x1, q1, v1)
        k_before = k
        x, q, v, a, r, k = x1, q1, v1, a1, r1, k1
        _, arc = geometry(x, q, mesh)
        for i in range(3):
            tip_x[s, i] = x[tip, i]
            for j in range(3):
                tip_q[s, i, j] = q[tip, i, j]
        for b in range(lengths.shape[0]):
            acc = 0.0
            for e in range(lengths.shape[1]):
                acc += arc[lengths[b, e]]
            bellows_m[s, b] = acc
    return pressures.shape[0], Outcome.DONE.value, (x, q, v, a, r, k), k_before, (x, q, v)


@njit(cache=True)
def snapshot_arrays(x, q, end_master, offsets, bellows_elements, plates):
    """What a snapshot shows of a state: node positions per bellows (n_b, n + 1, 3) (the
    first end of each element of bellows_elements[b], then the last one's second end),
    bellows backbone lengths (n_b,) (sums of the elements' Hermite arc lengths), m, and
    the poses (len(plates), 7) of these masters: position, then quaternion qx, qy, qz, qw
    (qw >= 0, Shepperd's method as rotations.matrix_to_quaternion)."""
    return _snapshot_from(_element_arcs(x, q, end_master, offsets), x, q, end_master, offsets, bellows_elements,
                          plates)


@njit(cache=True)
def _snapshot_from(arcs, x, q, end_master, offsets, bellows_elements, plates):
    """snapshot_arrays of a state whose element arc lengths are arcs."""
    n_b, n_e = bellows_elements.shape
    nodes = np.empty((n_b, n_e + 1, 3))
    lengths = np.zeros(n_b)
    for b in range(n_b):
        for j in range(n_e):
            n = bellows_elements[b, j]
            x1 = _end_point(x, q, end_master[n, 0], offsets[n, 0])
            for i in range(3):
                nodes[b, j, i] = x1[i]
            lengths[b] += arcs[n]
        n = bellows_elements[b, n_e - 1]
        x2 = _end_point(x, q, end_master[n, 1], offsets[n, 1])
        for i in range(3):
            nodes[b, n_e, i] = x2[i]
    poses = np.empty((plates.shape[0], 7))
    for k in range(plates.shape[0]):
        m = plates[k]
        r = q[m]
        for i in range(3):
            poses[k, i] = x[m, i]
        tr = r[0, 0] + r[1, 1] + r[2, 2]
        big = max(tr, r[0, 0], r[1, 1], r[2, 2])
        s = 2.0 * np.sqrt(max(1.0 + 2.0 * big - tr, 1e-300))  # 4 |largest component|
        if big == tr:
            c = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
        elif big == r[0, 0]:
            c = (0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
        elif big == r[1, 1]:
            c = ((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
        else:
            c = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s)
        norm = np.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3])
        sign = 1.0 if c[3] >= 0.0 else -1.0
        for i in range(4):
            poses[k, 3 + i] = sign * c[i] / norm
    return nodes, lengths, poses


@njit(cache=True)
def quaternion_rotvec(quat):
    """Rotation vector (rad) of a unit quaternion (qx, qy, qz, qw), as
    rotations.quaternion_to_rotvec."""
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = np.sqrt(x * x + y * y + z * z)
    factor = 2.0 / w if s < 1e-12 else 2.0 * np.arctan2(s, w) / s
    return x * factor, y * factor, z * factor


@njit(cache=True)
def checked_snapshot_arrays(x, q, v, end_master, offsets, l0, bellows_elements, plates):
    """state_extremes and snapshot_arrays of one state in one call, the element arcs
    computed once (what FullArmModel.step needs after every step); the snapshot's arrays
    are empty if the state is not finite."""
    if not _finite(x, q, v):
        return (False, 0.0, 0.0, 0.0, 0.0), np.empty((0, 0, 3)), np.empty(0), np.empty((0, 7))
    arcs = _element_arcs(x, q, end_master, offsets)
    nodes, lengths, poses = _snapshot_from(arcs, x, q, end_master, offsets, bellows_elements, plates)
    return _extremes(arcs, q, v, end_master, l0), nodes, lengths, poses
