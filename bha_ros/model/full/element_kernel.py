"""The corotational element of corotational.py compiled (numba): energy and end forces
(`element_master`), and its consistent tangent in closed form (`element_tangent`).

The tangent is the exact derivative of the end forces in master coordinates (translations,
spatial rotation increments Q <- exp(dtheta) Q at both ends, plate offsets included). The
energy depends on the chord and the end frames only through five scalars: the chord
length l, the cosines k_i = e.t_i of the end tangents against the chord, m = t1.t2 and the
twist tau. With G_a the gradient of scalar a in master coordinates and E(l, k1, k2, m, tau)
the energy as a function of them (|psi_i|^2 = g_i^2 (1 - k_i^2),
psi1.psi2 = g1 g2 (m - k1 k2)), the forces are sum_a E_a G_a (plus the stiffening term's
constant chord gradient) and the tangent is
    sum_ab E_ab G_a G_b^T + sum_a E_a dG_a
where dG_a, the change of the gradients with the configuration, holds the geometric terms
(the chord's rotation, the end frames' rotation, the offsets' rotation). It is not
symmetric away from equilibrium (spatial rotation increments). A test checks it against
central differences of the forces over random states with large rotations.
"""
from __future__ import annotations

import numpy as np

from bha_ros.model.banded import njit

# element DOF other than the end-2 translations (those rows and columns are mirrored)
_INDEPENDENT = (0, 1, 2, 3, 4, 5, 9, 10, 11)


@njit(inline="always", cache=True)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(inline="always", cache=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(inline="always", cache=True)
def _lin(sa, a, sb, b):
    return (sa * a[0] + sb * b[0], sa * a[1] + sb * b[1], sa * a[2] + sb * b[2])


@njit(inline="always", cache=True)
def _rotate(r, s):
    return (r[0, 0] * s[0] + r[0, 1] * s[1] + r[0, 2] * s[2],
            r[1, 0] * s[0] + r[1, 1] * s[1] + r[1, 2] * s[2],
            r[2, 0] * s[0] + r[2, 1] * s[1] + r[2, 2] * s[2])


@njit(inline="always", cache=True)
def _col(r, j):
    return (r[0, j], r[1, j], r[2, j])


@njit(inline="always", cache=True)
def _chord_measures(x1, r1, x2, r2):
    """Of an element with these ends (see corotational.py): chord c, its length l and
    direction e, end tangents t_i, s_i = e x t_i, k_i = e.t_i, g_i = (5 + k_i)/(3 (1 + k_i))."""
    c = (x2[0] - x1[0], x2[1] - x1[1], x2[2] - x1[2])
    l = np.sqrt(_dot(c, c))
    e = (c[0] / l, c[1] / l, c[2] / l)
    t1, t2 = _col(r1, 2), _col(r2, 2)
    s1, s2 = _cross(e, t1), _cross(e, t2)
    k1, k2 = _dot(e, t1), _dot(e, t2)
    g1 = (5.0 + k1) / (3.0 * (1.0 + k1))
    g2 = (5.0 + k2) / (3.0 * (1.0 + k2))
    return c, l, e, t1, t2, s1, s2, k1, k2, g1, g2


@njit(inline="always", cache=True)
def element_arc(x1, r1, x2, r2):
    """Hermite arc length l (1 + b) of an element with these ends (see corotational.py), m."""
    _, l, _, _, _, s1, s2, _, _, g1, g2 = _chord_measures(x1, r1, x2, r2)
    q11 = g1 * g1 * _dot(s1, s1)
    q12 = g1 * g2 * _dot(s1, s2)
    q22 = g2 * g2 * _dot(s2, s2)
    return l * (1.0 + (2.0 * q11 - q12 + 2.0 * q22) / 30.0)


@njit(inline="always", cache=True)  # inlined: no array refcounting per call
def _element(x1, r1, x2, r2, l0, ei, gj, ea, er, ns, f):
    """Energy of one element; writes its 12 end forces into f (see corotational.py)."""
    c, l, e, t1, t2, s1, s2, k1, k2, g1, g2 = _chord_measures(x1, r1, x2, r2)
    p1 = (g1 * s1[0], g1 * s1[1], g1 * s1[2])
    p2 = (g2 * s2[0], g2 * s2[1], g2 * s2[2])
    q11, q12, q22 = _dot(p1, p1), _dot(p1, p2), _dot(p2, p2)
    b = (2.0 * q11 - q12 + 2.0 * q22) / 30.0
    u1, v1, u2, v2 = _col(r1, 0), _col(r1, 1), _col(r2, 0), _col(r2, 1)
    tau = 0.5 * (_dot(v1, u2) - _dot(u1, v2))
    eps = l * (1.0 + b) / l0 - 1.0
    kb = 2.0 * ei / l0
    energy = (kb * (q11 + q12 + q22) + 0.5 * ea * l0 * (eps - er) ** 2 + 0.5 * gj / l0 * tau * tau
              + ns * (l * (1.0 + b) - c[2]))
    total = ea * (eps - er) + ns
    arc = total * l / 30.0
    grad1 = _lin(2.0 * kb + 4.0 * arc, p1, kb - arc, p2)
    grad2 = _lin(kb - arc, p1, 2.0 * kb + 4.0 * arc, p2)
    gs1 = _dot(grad1, s1) * 4.0 / (3.0 * (1.0 + k1) ** 2)  # -(dg/dc) (grad . s)
    gs2 = _dot(grad2, s2) * 4.0 / (3.0 * (1.0 + k2) ** 2)
    he1 = _lin(g1, _cross(t1, grad1), -gs1, t1)
    he2 = _lin(g2, _cross(t2, grad2), -gs2, t2)
    he = (he1[0] + he2[0], he1[1] + he2[1], he1[2] + he2[2])
    ht1 = _lin(g1, _cross(grad1, e), -gs1, e)
    ht2 = _lin(g2, _cross(grad2, e), -gs2, e)
    hee = _dot(he, e)
    axial = total * (1.0 + b)
    dc = _lin(1.0 / l, _lin(1.0, he, -hee, e), axial, e)
    dc = (dc[0], dc[1], dc[2] - ns)
    w = gj / l0 * tau * 0.5
    pa, pb = _cross(u2, v1), _cross(u1, v2)
    tw = (w * (pa[0] + pb[0]), w * (pa[1] + pb[1]), w * (pa[2] + pb[2]))
    m1, m2 = _cross(t1, ht1), _cross(t2, ht2)
    for i in range(3):
        f[i] = -dc[i]
        f[3 + i] = m1[i] - tw[i]
        f[6 + i] = dc[i]
        f[9 + i] = m2[i] + tw[i]
    return energy


@njit(inline="always", cache=True)  # inlined: no array refcounting per call
def element_master(xm1, qm1, d1, xm2, qm2, d2, mat, n, f):
    """Element energy, forces transformed to its two masters (plate offsets d1, d2)."""
    a1 = _rotate(qm1, d1)
    a2 = _rotate(qm2, d2)
    x1 = (xm1[0] + a1[0], xm1[1] + a1[1], xm1[2] + a1[2])  # tuples: no allocation
    x2 = (xm2[0] + a2[0], xm2[1] + a2[1], xm2[2] + a2[2])
    energy = _element(x1, qm1, x2, qm2, mat.l0[n], mat.ei[n], mat.gj[n], mat.ea[n], mat.eps_rest[n],
                      mat.n_stiff[n], f)
    fa = (f[0], f[1], f[2])
    fb = (f[6], f[7], f[8])
    ma, mb = _cross(a1, fa), _cross(a2, fb)
    for i in range(3):
        f[3 + i] += ma[i]
        f[9 + i] += mb[i]
    return energy




@njit(inline="always", cache=True)
def _gradient_row(row, g, d1, d2, a1, a2):
    """row (12,) = the master-coordinate gradient of a scalar with chord gradient g and
    direct rotation gradients d1, d2 (the chord moves with both ends and their offsets)."""
    r1, r2 = _cross(a1, g), _cross(a2, g)
    for i in range(3):
        row[i] = -g[i]
        row[3 + i] = d1[i] - r1[i]
        row[6 + i] = g[i]
        row[9 + i] = d2[i] + r2[i]


@njit(inline="always", cache=True)
def _add_skew_skew(out, s, a, b):
    """out (3, 3) += s [a]x [b]x = s (b a^T - (a.b) I)."""
    ab = _dot(a, b)
    for i in range(3):
        for j in range(3):
            out[i, j] += s * b[i] * a[j]
        out[i, i] -= s * ab


@njit(inline="always", cache=True)
def _add_skew(out, s, a):
    """out (3, 3) += s [a]x."""
    out[0, 1] -= s * a[2]
    out[0, 2] += s * a[1]
    out[1, 0] += s * a[2]
    out[1, 2] -= s * a[0]
    out[2, 0] -= s * a[1]
    out[2, 1] += s * a[0]


@njit(inline="always", cache=True)
def _linear_map(out, mc, m1, m2, a1, a2):
    """out (3, 12) = mc dc/dy + [0, m1, 0, m2]: the change of a 3-vector with chord
    derivative mc and rotation derivatives m1, m2, per master coordinate y (the chord
    changes by dx2 - dx1 + [a1]x dth1 - [a2]x dth2)."""
    for i in range(3):
        row = (mc[i, 0], mc[i, 1], mc[i, 2])
        ra, rb = _cross(row, a1), _cross(row, a2)  # row of mc [a]x
        for j in range(3):
            out[i, j] = -mc[i, j]
            out[i, 3 + j] = ra[j] + m1[i, j]
            out[i, 6 + j] = mc[i, j]
            out[i, 9 + j] = m2[i, j] - rb[j]


@njit(cache=True)
def element_tangent(xm1, qm1, d1, xm2, qm2, d2, mat, n, f, k, grad, hess, mats, lin):
    """Energy of element n (J); writes its end forces in master coordinates into f (12,)
    (as element_master) and their exact derivative into k (12, 12): k[i, j] = df_i / dy_j.
    grad (5, 12), hess (4, 12), mats (11, 3, 3) and lin (3, 3, 12) are work arrays."""
    l0, ei, gj, ea, er, ns = mat.l0[n], mat.ei[n], mat.gj[n], mat.ea[n], mat.eps_rest[n], mat.n_stiff[n]
    a1, a2 = _rotate(qm1, d1), _rotate(qm2, d2)
    c = (xm2[0] + a2[0] - xm1[0] - a1[0], xm2[1] + a2[1] - xm1[1] - a1[1], xm2[2] + a2[2] - xm1[2] - a1[2])
    l = np.sqrt(_dot(c, c))
    e = (c[0] / l, c[1] / l, c[2] / l)
    u1, v1, t1 = _col(qm1, 0), _col(qm1, 1), _col(qm1, 2)
    u2, v2, t2 = _col(qm2, 0), _col(qm2, 1), _col(qm2, 2)
    k1, k2, mm = _dot(e, t1), _dot(e, t2), _dot(t1, t2)
    tau = 0.5 * (_dot(v1, u2) - _dot(u1, v2))
    # psi_i = g(k_i) e x t_i, g = (5 + k) / (3 (1 + k)) and its derivatives
    i1, i2 = 1.0 / (1.0 + k1), 1.0 / (1.0 + k2)
    g1, g2 = (5.0 + k1) * i1 / 3.0, (5.0 + k2) * i2 / 3.0
    g1p, g2p = -4.0 / 3.0 * i1 * i1, -4.0 / 3.0 * i2 * i2
    g1pp, g2pp = 8.0 / 3.0 * i1 * i1 * i1, 8.0 / 3.0 * i2 * i2 * i2
    o1, o2, w = 1.0 - k1 * k1, 1.0 - k2 * k2, mm - k1 * k2
    # q11 = psi1.psi1, q22, q12 = psi1.psi2 and their derivatives in (k1, k2, m)
    q11, q22, q12 = g1 * g1 * o1, g2 * g2 * o2, g1 * g2 * w
    q11_1 = 2.0 * g1 * g1p * o1 - 2.0 * k1 * g1 * g1
    q22_2 = 2.0 * g2 * g2p * o2 - 2.0 * k2 * g2 * g2
    q11_11 = 2.0 * (g1p * g1p + g1 * g1pp) * o1 - 8.0 * k1 * g1 * g1p - 2.0 * g1 * g1
    q22_22 = 2.0 * (g2p * g2p + g2 * g2pp) * o2 - 8.0 * k2 * g2 * g2p - 2.0 * g2 * g2
    q12_1 = g1p * g2 * w - g1 * g2 * k2
    q12_2 = g1 * g2p * w - g1 * g2 * k1
    q12_3 = g1 * g2
    q12_11 = g1pp * g2 * w - 2.0 * g1p * g2 * k2
    q12_22 = g1 * g2pp * w - 2.0 * g1 * g2p * k1
    q12_12 = g1p * g2p * w - g1p * g2 * k1 - g1 * g2p * k2 - g1 * g2
    q12_13, q12_23 = g1p * g2, g1 * g2p
    # S = q11 + q12 + q22 (bending), B = (2 q11 - q12 + 2 q22) / 30 (arc length l (1 + B))
    s_d = (0.0, q11_1 + q12_1, q12_2 + q22_2, q12_3)
    b = (2.0 * q11 - q12 + 2.0 * q22) / 30.0
    b_d = (0.0, (2.0 * q11_1 - q12_1) / 30.0, (2.0 * q22_2 - q12_2) / 30.0, -q12_3 / 30.0)
    s_dd = ((0.0, 0.0, 0.0, 0.0), (0.0, q11_11 + q12_11, q12_12, q12_13),
            (0.0, q12_12, q22_22 + q12_22, q12_23), (0.0, q12_13, q12_23, 0.0))
    b_dd = ((0.0, 0.0, 0.0, 0.0),
            (0.0, (2.0 * q11_11 - q12_11) / 30.0, -q12_12 / 30.0, -q12_13 / 30.0),
            (0.0, -q12_12 / 30.0, (2.0 * q22_22 - q12_22) / 30.0, -q12_23 / 30.0),
            (0.0, -q12_13 / 30.0, -q12_23 / 30.0, 0.0))
    arc = l * (1.0 + b)
    kb = 2.0 * ei / l0
    eps = arc / l0 - 1.0
    total = ea * (eps - er) + ns  # force conjugate to the arc length, N
    energy = (kb * (q11 + q12 + q22) + 0.5 * ea * l0 * (eps - er) ** 2 + 0.5 * gj / l0 * tau * tau
              + ns * (arc - c[2]))
    # E as a function of z = (l, k1, k2, m): first and second derivatives (the arc length
    # A = l (1 + B): A_l = 1 + B, A_j = l B_j, A_lj = B_j, A_ij = l B_ij)
    a_d = (1.0 + b, l * b_d[1], l * b_d[2], l * b_d[3])
    e_d = (total * a_d[0], kb * s_d[1] + total * a_d[1], kb * s_d[2] + total * a_d[2],
           kb * s_d[3] + total * a_d[3])
    e_tau = gj / l0 * tau
    stiff_axial = ea / l0
    # gradients of l, k1, k2, m, tau in master coordinates (rows of grad)
    g_k1 = ((t1[0] - k1 * e[0]) / l, (t1[1] - k1 * e[1]) / l, (t1[2] - k1 * e[2]) / l)
    g_k2 = ((t2[0] - k2 * e[0]) / l, (t2[1] - k2 * e[1]) / l, (t2[2] - k2 * e[2]) / l)
    d_k1, d_k2 = _cross(t1, e), _cross(t2, e)
    t12 = _cross(t1, t2)
    wa, wb = _cross(v1, u2), _cross(u1, v2)
    half_w = (0.5 * (wa[0] - wb[0]), 0.5 * (wa[1] - wb[1]), 0.5 * (wa[2] - wb[2]))
    zero = (0.0, 0.0, 0.0)
    _gradient_row(grad[0], e, zero, zero, a1, a2)
    _gradient_row(grad[1], g_k1, d_k1, zero, a1, a2)
    _gradient_row(grad[2], g_k2, zero, d_k2, a1, a2)
    _gradient_row(grad[3], zero, t12, (-t12[0], -t12[1], -t12[2]), a1, a2)
    _gradient_row(grad[4], zero, half_w, (-half_w[0], -half_w[1], -half_w[2]), a1, a2)
    # forces: sum_a E_a grad_a, plus the stiffening term -N_s (x2 - x1).z
    for i in range(12):
        f[i] = (e_d[0] * grad[0, i] + e_d[1] * grad[1, i] + e_d[2] * grad[2, i] + e_d[3] * grad[3, i]
                + e_tau * grad[4, i])
    f[2] += ns
    f[8] -= ns
    f[3] += ns * a1[1]   # -N_s (-a1 x z)
    f[4] -= ns * a1[0]
    f[9] -= ns * a2[1]   # -N_s (a2 x z)
    f[10] += ns * a2[0]
    # sum_ab E_ab grad_a grad_b^T (tau apart: it couples with nothing), as
    # sum_a grad_a hess_a^T with hess_a = sum_b E_ab grad_b
    for a in range(4):
        for j in range(12):
            hess[a, j] = 0.0
    for a in range(4):
        for bb in range(a, 4):
            h_ab = kb * s_dd[a][bb] + stiff_axial * a_d[a] * a_d[bb]
            if a == 0:
                h_ab += total * b_d[bb]  # A_ll = 0, A_lj = B_j
            else:
                h_ab += total * l * b_dd[a][bb]
            for j in range(12):
                hess[a, j] += h_ab * grad[bb, j]
            if bb != a:
                for j in range(12):
                    hess[bb, j] += h_ab * grad[a, j]
    # the end-2 translation rows and columns are minus the end-1 ones (the chord sees only
    # x2 - x1): computed for rows and columns 0-5 and 9-11, then mirrored
    c_tau = gj / l0
    for i in _INDEPENDENT:
        g0, g1_, g2_, g3, g4 = grad[0, i], grad[1, i], grad[2, i], grad[3, i], c_tau * grad[4, i]
        for j in _INDEPENDENT:
            k[i, j] = (g0 * hess[0, j] + g1_ * hess[1, j] + g2_ * hess[2, j] + g3 * hess[3, j]
                       + g4 * grad[4, j])
    # sum_a E_a dgrad_a: 3 x 3 derivatives of the total chord gradient gc (by the chord,
    # mats[0]; by the end rotations, mats[1], mats[2]) and of the direct rotation
    # gradients d1 (mats[3..5]) and d2 (mats[6..8])
    mats[:, :, :] = 0.0
    il = 1.0 / l
    for i in range(3):
        for j in range(3):
            p_ij = ((1.0 if i == j else 0.0) - e[i] * e[j]) * il  # de/dc
            mats[0, i, j] = (e_d[0] * p_ij
                             - e_d[1] * il * (e[i] * g_k1[j] + g_k1[i] * e[j] + k1 * p_ij)
                             - e_d[2] * il * (e[i] * g_k2[j] + g_k2[i] * e[j] + k2 * p_ij))
            mats[1, i, j] = -e_d[1] * il * e[i] * d_k1[j]
            mats[2, i, j] = -e_d[2] * il * e[i] * d_k2[j]
            mats[9, i, j] = p_ij
    _add_skew(mats[1], -e_d[1] * il, t1)
    _add_skew(mats[2], -e_d[2] * il, t2)
    for i in range(3):  # [t]x P, row by row: d(t x e)/dc
        col = (mats[9, 0, i], mats[9, 1, i], mats[9, 2, i])
        r1, r2 = _cross(t1, col), _cross(t2, col)
        for j in range(3):
            mats[3, j, i] = e_d[1] * r1[j]
            mats[6, j, i] = e_d[2] * r2[j]
    _add_skew_skew(mats[4], e_d[1], e, t1)
    _add_skew_skew(mats[4], e_d[3], t2, t1)
    _add_skew_skew(mats[4], 0.5 * e_tau, u2, v1)
    _add_skew_skew(mats[4], -0.5 * e_tau, v2, u1)
    _add_skew_skew(mats[5], -e_d[3], t1, t2)
    _add_skew_skew(mats[5], -0.5 * e_tau, v1, u2)
    _add_skew_skew(mats[5], 0.5 * e_tau, u1, v2)
    for i in range(3):
        for j in range(3):
            mats[7, i, j] = -mats[4, i, j]
            mats[8, i, j] = -mats[5, i, j]
    # d2's derivatives are minus d1's but for the k terms (k1 only in d1, k2 only in d2)
    _add_skew_skew(mats[7], e_d[1], e, t1)
    _add_skew_skew(mats[8], e_d[2], e, t2)
    _linear_map(lin[0], mats[0], mats[1], mats[2], a1, a2)
    _linear_map(lin[1], mats[3], mats[4], mats[5], a1, a2)
    _linear_map(lin[2], mats[6], mats[7], mats[8], a1, a2)
    gc = (f[6], f[7], f[8])  # the total chord gradient
    for j in _INDEPENDENT:
        lg = (lin[0, 0, j], lin[0, 1, j], lin[0, 2, j])
        ra, rb = _cross(a1, lg), _cross(a2, lg)
        for i in range(3):
            k[i, j] -= lg[i]
            k[3 + i, j] += lin[1, i, j] - ra[i]
            k[9 + i, j] += lin[2, i, j] + rb[i]
    # the offsets turn with their masters: d(-a1 x gc)/dth1 = -[gc]x [a1]x, d(a2 x gc)/dth2
    _add_skew_skew(mats[10], -1.0, gc, a1)
    for i in range(3):
        for j in range(3):
            k[3 + i, 3 + j] += mats[10, i, j]
            mats[10, i, j] = 0.0
    _add_skew_skew(mats[10], 1.0, gc, a2)
    for i in range(3):
        for j in range(3):
            k[9 + i, 9 + j] += mats[10, i, j]
    for i in _INDEPENDENT:
        for j in range(3):
            k[i, 6 + j] = -k[i, j]
    for i in range(3):
        for j in range(12):
            k[6 + i, j] = -k[i, j]
    return energy
