"""Error-controlled time stepping: HHT-alpha substeps of variable length under a local error
estimate (the `adaptive` integrator of config/arm.yaml's numerics).

A step of the model (dt, the simulator's fixed period) is covered by substeps of
kernel.hht_step whose lengths the error control chooses; the loads ramp linearly over the
step (pressures and external forces at each substep's end by their fraction of the step),
as they do for the fixed step. The local error estimate is the one of Zienkiewicz and Xie
(1991) for the Newmark family: the displacement update's truncation error
    e = h^2 (beta - 1/6) (a1 - a0)
(beta = (1 - alpha)^2 / 4 here), its size the largest master translation error (m) or
rotation error times the length scale. A substep is accepted if e <= tolerance; the next
one is 0.9 h (tolerance / e)^(0.7/3) (e_last / tolerance)^(0.4/3) (Gustafsson's PI
control, e_last the error of the substep before in the same step; the first of a step
0.9 h (tolerance / e)^(1/3), e being O(h^3)), growing by at most `growth` per substep and
shrinking by at most 5; a rejected substep is cut by 0.9 (tolerance / e)^(1/3), one whose
Newton does not converge (or turns a master by more than settings.max_rotation) halved.
The PI control rejects one substep in 40 on bench/elastica_compare.py's rod where the plain
one rejected one in four (the unresolved modes make the estimate jump). The remaining
part of a step is split into equal substeps (the tangent extrapolation of hht_step then
sees equal lengths). The length the control asks for next is carried to the next step.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bha_ros.model.banded import njit
from bha_ros.model.full import kernel
from bha_ros.model.full.corotational import ElementMaterial
from bha_ros.model.full.dynamics import AxialLaw, StepLoads, StepSettings
from bha_ros.model.full.structure import KernelInertia, KernelMesh

_SAFETY = 0.9      # of the step length the error estimate asks for
_SHRINK = 0.2      # smallest factor a rejected substep's length is cut by
_ENDS = 1e-9       # relative: a remaining time this small is the step's end (rounding)
# the largest growth of a substep over the one before: 2 rejected one substep in four on the
# rod of bench/elastica_compare.py, 1.5 one in five at the same substeps
GROWTH = 1.5


class ErrorControl(NamedTuple):
    """The error control's settings, as the compiled step takes them (SI units).

    tolerance: local error per substep, m (rotations times the step's length scale);
    min_fraction: the shortest substep as a fraction of the model's step (a step that needs
    shorter ones is left to the safeguarded path); growth: the largest factor a substep
    may be longer than the one before."""

    tolerance: float
    min_fraction: float
    growth: float


@njit(cache=True)
def local_error(a0, a1, h, beta, length_scale):
    """Zienkiewicz-Xie estimate of a substep's local displacement error, m: the largest
    |h^2 (beta - 1/6) (a1 - a0)| over the translations, and over the rotations (rad) times
    length_scale."""
    c = h * h * abs(beta - 1.0 / 6.0)
    size = 0.0
    for i in range(a0.shape[0]):
        e = c * abs(a1[i] - a0[i])
        if i % 6 >= 3:
            e *= length_scale
        if e > size:
            size = e
    return size


@njit(cache=True)
def _with_dt(settings, h):
    """settings with the substep length h, s."""
    return StepSettings(h, settings.alpha, settings.damping_mass, settings.damping_stiffness, settings.tol,
                        settings.max_iterations, settings.max_rotation, settings.max_translation,
                        settings.length_scale, settings.contraction)


@njit(cache=True)
def adaptive_step(state, k_prev, h_prev, h_next, inertia, mesh, mat, law, p0, p1, gravity, ext0, ext1, settings,
                  control, record):
    """One step of settings.dt by error-controlled HHT substeps (see the module docstring)
    from `state` (x, q, v, a, residual, banded tangent; as kernel.hht_step's), the pressures
    ramping from p0 to p1 (Pa, (6,); the element constants by law into mat's arrays) and
    the dead external forces from ext0 to ext1 ((ndof,)).

    k_prev, h_prev: the tangent of the state one substep before `state` and that substep's
    length (a (0, 0) array and 0 if there is none): hht_step's first Jacobian extrapolates
    the tangent by h / h_prev of their difference. h_next: the substep length to try first
    (0: the whole step). record: (master, t0, times (cap,), positions (cap, 3), filled (1,)):
    each accepted substep's end time (t0 + its time in the step, s) and that master's
    position (m) are written at filled[0], which counts them, while there is room (cap 0:
    nothing is recorded).

    Returns (converged, x, q, v, a, residual, tangent, k_prev, h_prev, h_next, substeps,
    rejected): on success the state at the step's end, the tangent one substep before it,
    that substep's length and the length to try next; on failure (a substep shorter than
    control.min_fraction dt would be needed) the state where the step stopped."""
    dt = settings.dt
    ndof, width = state[5].shape
    h_min = control.min_fraction * dt
    beta = 0.25 * (1.0 - settings.alpha) ** 2
    ext = np.empty(ndof)
    p = np.empty(6)
    kb = np.empty((ndof, width))
    loads = StepLoads(ElementMaterial(*mat), gravity, ext)
    master, t0, out_t, out_x, filled = record
    t = 0.0
    h = dt if h_next <= 0.0 else min(h_next, dt)
    substeps, rejected = 0, 0
    err_prev = 0.0
    while dt - t > _ENDS * dt:
        remaining = dt - t
        asked = h
        pieces = np.ceil(remaining / h - _ENDS)
        h = remaining / max(pieces, 1.0)
        f = 1.0 if pieces <= 1.0 else (t + h) / dt
        for b in range(6):
            p[b] = p0[b] + f * (p1[b] - p0[b])
        for i in range(ndof):
            ext[i] = ext0[i] + f * (ext1[i] - ext0[i])
        kernel.material_at(loads.material, law, p)
        if k_prev.shape[0] == ndof:  # hht_step takes 2 k0 - kb: k0 + (h / h_prev) (k0 - k_prev)
            s = h / h_prev
            k0 = state[5]
            for i in range(ndof):
                for c in range(width):
                    kb[i, c] = k0[i, c] - s * (k0[i, c] - k_prev[i, c])
            ok, x1, q1, v1, a1, r1, k1, _ = kernel.hht_step(state, kb, inertia, mesh, loads, _with_dt(settings, h))
        else:
            ok, x1, q1, v1, a1, r1, k1, _ = kernel.hht_step(state, k_prev, inertia, mesh, loads, _with_dt(settings, h))
        err = local_error(state[3], a1, h, beta, settings.length_scale) if ok else np.inf
        if not ok or not err <= control.tolerance:
            rejected += 1
            if h <= h_min * (1.0 + _ENDS):
                return False, state[0], state[1], state[2], state[3], state[4], state[5], k_prev, h_prev, h, \
                    substeps, rejected
            cut = 0.5 if not ok else max(_SHRINK, _SAFETY * (control.tolerance / err) ** (1.0 / 3.0))
            h = max(h_min, h * cut)
            continue
        k_prev, h_prev = state[5], h
        state = (x1, q1, v1, a1, r1, k1)
        t += h
        substeps += 1
        n = filled[0]
        if n < out_t.shape[0]:
            out_t[n] = t0 + t
            for i in range(3):
                out_x[n, i] = x1[master, i]
            filled[0] = n + 1
        # the next length from this substep's error, but growing by at most `growth` over
        # what the control asked for (an equal split of a step's rest may have shortened it)
        if err <= 0.0:
            wanted = np.inf
        elif err_prev > 0.0:  # PI control (Gustafsson): the error's trend damps the length's swings
            tol = control.tolerance
            wanted = _SAFETY * h * (tol / err) ** (0.7 / 3.0) * (err_prev / tol) ** (0.4 / 3.0)
        else:
            wanted = _SAFETY * (control.tolerance / err) ** (1.0 / 3.0) * h
        err_prev = err
        h = max(_SHRINK * h, min(wanted, control.growth * asked))
    return True, state[0], state[1], state[2], state[3], state[4], state[5], k_prev, h_prev, min(h, dt), \
        substeps, rejected


@njit(cache=True)
def step_and_snapshot(state, k_prev, h_prev, h_next, inertia, mesh, material, law, p0, p1, gravity, ext0, ext1,
                      settings, control, shown):
    """adaptive_step (its named-tuple arguments as plain tuples, as dynamics.step_and_snapshot
    takes them), then, if it converged, kernel.checked_snapshot_arrays of the new state and
    the tip's rotation vector (rad): what FullArmModel.step needs of a step, in one call.

    Returns (converged, x, q, v, a, residual, tangent, k_prev, h_prev, h_next, substeps,
    rejected, extremes, nodes, lengths, poses, tip rotation vector); the snapshot's arrays
    are empty unless converged."""
    no_record = (0, 0.0, np.empty(0), np.empty((0, 3)), np.zeros(1, np.int64))
    ok, x, q, v, a, r, k, kp, hp, hn, n, rej = adaptive_step(
        state, k_prev, h_prev, h_next, KernelInertia(*inertia), KernelMesh(*mesh), material, AxialLaw(*law), p0, p1,
        gravity, ext0, ext1, StepSettings(*settings), ErrorControl(*control), no_record)
    l0, bellows_elements, plates = shown
    if not ok:
        return (False, x, q, v, a, r, k, kp, hp, hn, n, rej, (False, 0.0, 0.0, 0.0, 0.0), np.empty((0, 0, 3)),
                np.empty(0), np.empty((0, 7)), (0.0, 0.0, 0.0))
    extremes, nodes, lengths, poses = kernel.checked_snapshot_arrays(x, q, v, mesh[0], mesh[1], l0, bellows_elements,
                                                                     plates)
    rotvec = (0.0, 0.0, 0.0)
    if poses.shape[0] > 0:
        rotvec = kernel.quaternion_rotvec(poses[poses.shape[0] - 1, 3:])
    return True, x, q, v, a, r, k, kp, hp, hn, n, rej, extremes, nodes, lengths, poses, rotvec
