"""Compiled assembly of the corotational elements (numba), the fast path of Structure.

The same element as corotational.py (energy, forces, forward-difference tangent in master
coordinates), written as scalar loops so that numba compiles it once (cached on disk) and a
force evaluation of the whole arm costs microseconds instead of a few hundred numpy calls.
`AVAILABLE` is False without numba; Structure then uses the numpy implementation, and a
test checks that both give the same numbers.
"""
from __future__ import annotations

import numpy as np

try:
    from numba import njit
    AVAILABLE = True
except ImportError:  # numba is optional: the numpy implementation is the fallback
    AVAILABLE = False

    def njit(*args, **kwargs):
        return lambda f: f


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
def _col(r, j):
    return (r[0, j], r[1, j], r[2, j])


@njit(cache=True)
def _element(x1, r1, x2, r2, l0, ei, gj, ea, er, ns, f):
    """Energy of one element; writes its 12 end forces into f (see corotational.py)."""
    c = (x2[0] - x1[0], x2[1] - x1[1], x2[2] - x1[2])
    l = np.sqrt(_dot(c, c))
    e = (c[0] / l, c[1] / l, c[2] / l)
    t1, t2 = _col(r1, 2), _col(r2, 2)
    s1, s2 = _cross(e, t1), _cross(e, t2)
    k1, k2 = _dot(e, t1), _dot(e, t2)
    g1 = (5.0 + k1) / (3.0 * (1.0 + k1))
    g2 = (5.0 + k2) / (3.0 * (1.0 + k2))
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


@njit(cache=True)
def _master(xm1, qm1, d1, xm2, qm2, d2, l0, ei, gj, ea, er, ns, f):
    """Element energy, forces transformed to its two masters (plate offsets d1, d2)."""
    a1 = (qm1[0, 0] * d1[0] + qm1[0, 1] * d1[1] + qm1[0, 2] * d1[2],
          qm1[1, 0] * d1[0] + qm1[1, 1] * d1[1] + qm1[1, 2] * d1[2],
          qm1[2, 0] * d1[0] + qm1[2, 1] * d1[1] + qm1[2, 2] * d1[2])
    a2 = (qm2[0, 0] * d2[0] + qm2[0, 1] * d2[1] + qm2[0, 2] * d2[2],
          qm2[1, 0] * d2[0] + qm2[1, 1] * d2[1] + qm2[1, 2] * d2[2],
          qm2[2, 0] * d2[0] + qm2[2, 1] * d2[1] + qm2[2, 2] * d2[2])
    x1 = np.empty(3)
    x2 = np.empty(3)
    for i in range(3):
        x1[i] = xm1[i] + a1[i]
        x2[i] = xm2[i] + a2[i]
    energy = _element(x1, qm1, x2, qm2, l0, ei, gj, ea, er, ns, f)
    fa = (f[0], f[1], f[2])
    fb = (f[6], f[7], f[8])
    ma, mb = _cross(a1, fa), _cross(a2, fb)
    for i in range(3):
        f[3 + i] += ma[i]
        f[9 + i] += mb[i]
    return energy


@njit(cache=True)
def assemble(x, q, end_master, offsets, l0, ei, gj, ea, er, ns, dofs, ndof, tangent, pert, hx, hr):
    """Energy (J), force vector (ndof,) and, if `tangent`, the forward-difference tangent
    (ndof, ndof) of all elements; dofs (n_el, 12) holds -1 for clamped DOF.
    pert (3, 3, 3): the rotations by +hr about x, y, z."""
    n_el = end_master.shape[0]
    force = np.zeros(ndof)
    stiff = np.zeros((ndof, ndof) if tangent else (0, 0))
    f0 = np.empty(12)
    fk = np.empty(12)
    xa = np.empty(3)
    xb = np.empty(3)
    qa = np.empty((3, 3))
    qb = np.empty((3, 3))
    total = 0.0
    for n in range(n_el):
        m1, m2 = end_master[n, 0], end_master[n, 1]
        total += _master(x[m1], q[m1], offsets[n, 0], x[m2], q[m2], offsets[n, 1],
                         l0[n], ei[n], gj[n], ea[n], er[n], ns[n], f0)
        for i in range(12):
            if dofs[n, i] >= 0:
                force[dofs[n, i]] += f0[i]
        if not tangent:
            continue
        for k in range(12):
            col = dofs[n, k]
            if col < 0:
                continue
            xa[:] = x[m1]
            xb[:] = x[m2]
            qa[:, :] = q[m1]
            qb[:, :] = q[m2]
            end, comp = k // 6, k % 6
            if comp < 3:
                if end == 0:
                    xa[comp] += hx
                else:
                    xb[comp] += hx
                h = hx
            else:
                src = q[m1] if end == 0 else q[m2]
                dst = qa if end == 0 else qb
                rot = pert[comp - 3]
                for i in range(3):
                    for j in range(3):
                        dst[i, j] = rot[i, 0] * src[0, j] + rot[i, 1] * src[1, j] + rot[i, 2] * src[2, j]
                h = hr
            _master(xa, qa, offsets[n, 0], xb, qb, offsets[n, 1],
                    l0[n], ei[n], gj[n], ea[n], er[n], ns[n], fk)
            for i in range(12):
                row = dofs[n, i]
                if row >= 0:
                    stiff[row, col] += (fk[i] - f0[i]) / h
    return total, force, stiff


@njit(cache=True)
def update(x, q, free, delta):
    """New (x, q): X += dx, Q = exp(dtheta) Q on the free masters (Rodrigues, series near 0)."""
    x = x.copy()
    q = q.copy()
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
        old = q[m].copy()
        for i in range(3):
            for k in range(3):
                q[m, i, k] = rot[i, 0] * old[0, k] + rot[i, 1] * old[1, k] + rot[i, 2] * old[2, k]
    return x, q


@njit(cache=True)
def mass_blocks(out, q, masters, dof_of_master, first_moment, inertia):
    """Write the rotation-dependent blocks of the spatial mass matrix into out:
    -[Q s]x, [Q s]x and Q J Q^T for each listed master."""
    for j in range(masters.shape[0]):
        m = masters[j]
        i0 = 6 * dof_of_master[m]
        qm = q[m]
        s = first_moment[m]
        a = (qm[0, 0] * s[0] + qm[0, 1] * s[1] + qm[0, 2] * s[2],
             qm[1, 0] * s[0] + qm[1, 1] * s[1] + qm[1, 2] * s[2],
             qm[2, 0] * s[0] + qm[2, 1] * s[1] + qm[2, 2] * s[2])
        sk = ((0.0, -a[2], a[1]), (a[2], 0.0, -a[0]), (-a[1], a[0], 0.0))
        for r in range(3):
            for c in range(3):
                out[i0 + r, i0 + 3 + c] = -sk[r][c]
                out[i0 + 3 + r, i0 + c] = sk[r][c]
                acc = 0.0
                for u in range(3):
                    for v in range(3):
                        acc += qm[r, u] * inertia[m, u, v] * qm[c, v]
                out[i0 + 3 + r, i0 + 3 + c] = acc


@njit(cache=True)
def geometry(x, q, end_master, offsets):
    """End positions (n_el, 2, 3) and Hermite arc lengths (n_el,) of all elements, m."""
    n_el = end_master.shape[0]
    ends = np.empty((n_el, 2, 3))
    arc = np.empty(n_el)
    for n in range(n_el):
        for side in range(2):
            m = end_master[n, side]
            d = offsets[n, side]
            for i in range(3):
                ends[n, side, i] = x[m, i] + q[m, i, 0] * d[0] + q[m, i, 1] * d[1] + q[m, i, 2] * d[2]
        c = (ends[n, 1, 0] - ends[n, 0, 0], ends[n, 1, 1] - ends[n, 0, 1], ends[n, 1, 2] - ends[n, 0, 2])
        l = np.sqrt(_dot(c, c))
        e = (c[0] / l, c[1] / l, c[2] / l)
        r1, r2 = q[end_master[n, 0]], q[end_master[n, 1]]
        t1, t2 = _col(r1, 2), _col(r2, 2)
        s1, s2 = _cross(e, t1), _cross(e, t2)
        k1, k2 = _dot(e, t1), _dot(e, t2)
        g1 = (5.0 + k1) / (3.0 * (1.0 + k1))
        g2 = (5.0 + k2) / (3.0 * (1.0 + k2))
        q11 = g1 * g1 * _dot(s1, s1)
        q12 = g1 * g2 * _dot(s1, s2)
        q22 = g2 * g2 * _dot(s2, s2)
        arc[n] = l * (1.0 + (2.0 * q11 - q12 + 2.0 * q22) / 30.0)
    return ends, arc


@njit(cache=True)
def consistent_correction(out, x, q, end_master, offsets, element_mass, dofs):
    """Add, per element, consistent minus lumped mass in master coordinates to out (see
    Structure._consistent_correction for the blocks)."""
    n_el = end_master.shape[0]
    cu = ((22.0, -13.0), (13.0, -22.0))   # w_i theta_j
    ct = ((4.0, -3.0), (-3.0, 4.0))        # theta_i theta_j
    blk = np.zeros((12, 12))
    t = np.zeros((12, 12))
    for n in range(n_el):
        m1, m2 = end_master[n, 0], end_master[n, 1]
        p1 = np.empty(3)
        p2 = np.empty(3)
        a1 = np.empty(3)
        a2 = np.empty(3)
        for i in range(3):
            a1[i] = q[m1, i, 0] * offsets[n, 0, 0] + q[m1, i, 1] * offsets[n, 0, 1] + q[m1, i, 2] * offsets[n, 0, 2]
            a2[i] = q[m2, i, 0] * offsets[n, 1, 0] + q[m2, i, 1] * offsets[n, 1, 1] + q[m2, i, 2] * offsets[n, 1, 2]
            p1[i] = x[m1, i] + a1[i]
            p2[i] = x[m2, i] + a2[i]
        c0, c1, c2 = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
        l = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        e = (c0 / l, c1 / l, c2 / l)
        ex = ((0.0, -e[2], e[1]), (e[2], 0.0, -e[0]), (-e[1], e[0], 0.0))
        m = element_mass[n]
        k = m / 420.0
        blk[:, :] = 0.0
        for r in range(3):
            for c in range(3):
                ee = e[r] * e[c]
                perp = (1.0 if r == c else 0.0) - ee
                for i in range(2):
                    for j in range(2):
                        if i == j:
                            uu = m / 3.0 * ee + 156.0 * k * perp - (m / 2.0 if r == c else 0.0)
                            tt = ct[i][j] * k * l * l * perp - m / 2.0 * l * l / 12.0 * perp
                        else:
                            uu = m / 6.0 * ee + 54.0 * k * perp
                            tt = ct[i][j] * k * l * l * perp
                        ut = -cu[i][j] * k * l * ex[r][c]
                        blk[6 * i + r, 6 * j + c] = uu
                        blk[6 * i + 3 + r, 6 * j + 3 + c] = tt
                        blk[6 * i + r, 6 * j + 3 + c] = ut
                        blk[6 * j + 3 + c, 6 * i + r] = ut
        t[:, :] = 0.0
        for i in range(12):
            t[i, i] = 1.0
        for side in range(2):
            a = a1 if side == 0 else a2
            s = ((0.0, -a[2], a[1]), (a[2], 0.0, -a[0]), (-a[1], a[0], 0.0))
            for r in range(3):
                for c in range(3):
                    t[6 * side + r, 6 * side + 3 + c] = -s[r][c]
        full = t.T @ blk @ t
        for i in range(12):
            row = dofs[n, i]
            if row < 0:
                continue
            for j in range(12):
                col = dofs[n, j]
                if col >= 0:
                    out[row, col] += full[i, j]


@njit(cache=True)
def hht_newton(x0, q0, v0, a0, old, mass, damp, dt, alpha, ext, g_vec, g_masters, g_moments,
               free, end_master, offsets, l0, ei, gj, ea, er, ns, dofs, ndof, pert, hx, hr,
               tol, max_iterations, max_rotation, max_translation, length_scale):
    """Plain Newton on one HHT-alpha step (the fast path of dynamics.hht_step).

    ext: dead external forces (ndof,), gravity of the master-point masses included;
    g_masters / g_moments: free-DOF index and first moment (kg m) of masses off a master
    point, whose gravity moment depends on the rotation. max_rotation (rad) caps both a
    Newton iteration and the whole step of any master. Returns (converged, x, q, v, a,
    static residual, static tangent, iterations); on failure the caller takes the
    safeguarded path."""
    beta = 0.25 * (1.0 - alpha) ** 2
    gamma = 0.5 - alpha
    c_a = 1.0 / (beta * dt * dt)
    c_v = gamma / (beta * dt)
    lead = c_a * mass + (1.0 + alpha) * c_v * damp
    delta = dt * v0 + 0.5 * dt * dt * a0
    x, q = update(x0, q0, free, delta)
    r = np.zeros(ndof)
    kt = np.zeros((ndof, ndof))
    acc = np.zeros(ndof)
    vel = np.zeros(ndof)
    for it in range(max_iterations):
        energy, f, kt = assemble(x, q, end_master, offsets, l0, ei, gj, ea, er, ns, dofs, ndof,
                                 True, pert, hx, hr)
        r = f - ext
        for j in range(g_masters.shape[0]):
            i0 = 6 * g_masters[j]
            qm = q[free[g_masters[j]]]
            s = g_moments[j]
            arm = (qm[0, 0] * s[0] + qm[0, 1] * s[1] + qm[0, 2] * s[2],
                   qm[1, 0] * s[0] + qm[1, 1] * s[1] + qm[1, 2] * s[2],
                   qm[2, 0] * s[0] + qm[2, 1] * s[1] + qm[2, 2] * s[2])
            mom = _cross(arm, (g_vec[0], g_vec[1], g_vec[2]))
            ag = arm[0] * g_vec[0] + arm[1] * g_vec[1] + arm[2] * g_vec[2]
            for u in range(3):
                r[i0 + 3 + u] -= mom[u]
                kt[i0 + 3 + u, i0 + 3 + u] += ag
                for w in range(3):
                    kt[i0 + 3 + u, i0 + 3 + w] -= arm[u] * g_vec[w]
        acc = c_a * (delta - dt * v0 - dt * dt * (0.5 - beta) * a0)
        vel = v0 + dt * ((1.0 - gamma) * a0 + gamma * acc)
        res = mass @ acc + (1.0 + alpha) * (damp @ vel + r) + old
        size = 0.0
        for j in range(ndof // 6):
            for u in range(6):
                val = abs(res[6 * j + u]) if u < 3 else abs(res[6 * j + u]) / length_scale
                if val > size:
                    size = val
        if not np.isfinite(size):
            return False, x, q, vel, acc, r, kt, it
        if size <= tol:
            # a master turning more than max_rotation in one step is a violent transient:
            # leave it to the safeguarded path (which may split the step)
            for j in range(ndof // 6):
                turn = np.sqrt(delta[6 * j + 3] ** 2 + delta[6 * j + 4] ** 2 + delta[6 * j + 5] ** 2)
                if turn > max_rotation:
                    return False, x, q, vel, acc, r, kt, it
            return True, x, q, vel, acc, r, kt, it
        step = np.linalg.solve(lead + (1.0 + alpha) * kt, -res)
        rot, trans = 0.0, 0.0
        for j in range(ndof // 6):
            tr = np.sqrt(step[6 * j] ** 2 + step[6 * j + 1] ** 2 + step[6 * j + 2] ** 2)
            ro = np.sqrt(step[6 * j + 3] ** 2 + step[6 * j + 4] ** 2 + step[6 * j + 5] ** 2)
            trans = max(trans, tr)
            rot = max(rot, ro)
        scale = min(1.0, max_rotation / max(rot, 1e-300), max_translation / max(trans, 1e-300))
        step *= scale
        x, q = update(x, q, free, step)
        delta += step
    return False, x, q, vel, acc, r, kt, max_iterations
