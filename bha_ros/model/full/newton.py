"""Safeguarded Newton iteration on a structure's master configuration.

Safeguards (a plain Newton step with the exact tangent diverges at large bends): a cap on
the rotation and translation of any master per iteration, a diagonal shift when the tangent
is not positive definite (so that statics goes downhill in energy and does not stop on a
saddle), and a watchdog line search: backtracking on the energy when the problem is
conservative (on the residual norm otherwise) once full steps stop making progress. A
failure raises ConvergenceError; an unconverged state is never returned.

For speed a solve may start from a previous tangent (modified Newton, as long as every
step at least halves the residual); as soon as one does not, the tangent is recomputed and
the solve continues with full, safeguarded Newton.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bha_ros.errors import BhaError

_ROUNDING_STEP = 1e-12  # a Newton step this small (relative to the length scale) is rounding
_CONTRACTION = 0.5      # a step with an old tangent must at least halve the residual
_WATCHDOG = 8           # full Newton steps allowed without a new best merit


class ConvergenceError(BhaError):
    """Newton did not converge; the message names the solve (step, pressures)."""


@dataclass(frozen=True)
class NewtonOptions:
    max_iterations: int = 60
    force_tolerance: float = 1e-9        # relative to the problem's force scale
    length_scale_m: float = 0.05         # moments are compared as forces times this length
    max_rotation_rad: float = 0.5        # per master and iteration
    max_translation_m: float = 0.05     # per master and iteration
    line_search_steps: int = 10


DEFAULT_NEWTON = NewtonOptions()  # shared default (frozen, so safe as an argument default)


class Tangent:
    """A tangent matrix with its inverse, for repeated solves (small dense systems)."""

    def __init__(self, matrix: np.ndarray) -> None:
        self.matrix = matrix
        self._inverse: np.ndarray | None = None

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        if self._inverse is None:
            self._inverse = np.linalg.inv(self.matrix)
        return self._inverse @ rhs


# evaluate(z, tangent) -> (energy or None if not conservative, residual (ndof,),
# tangent (ndof, ndof) if asked else None); update(z, delta) -> z with the increment applied
Evaluate = Callable[[Any, bool], tuple[float | None, np.ndarray, np.ndarray | None]]
Update = Callable[[Any, np.ndarray], Any]


def on_pair(evaluate: Callable[[np.ndarray, np.ndarray, bool], tuple[float | None, np.ndarray, np.ndarray | None]]
            ) -> Evaluate:
    """The Evaluate of an (x, q) state from a function of x and q (binds `evaluate` now,
    not when called, unlike a lambda written in a loop)."""
    return lambda z, tangent: evaluate(z[0], z[1], tangent)


def _fresh_tangent(k: np.ndarray | None) -> Tangent:
    """The Tangent of a matrix an Evaluate returned when asked for one."""
    if k is None:
        raise TypeError("evaluate returned no tangent although one was asked for")
    return Tangent(k)


@dataclass
class NewtonResult:
    state: Any
    tangent: Tangent      # the last tangent used (fresh at `state` if `fresh`)
    fresh: bool
    iterations: int


def residual_size(r: np.ndarray, length_scale_m: float) -> float:
    """Infinity norm of a residual with its moments divided by the length scale (N)."""
    r6 = r.reshape(-1, 6)
    return max(float(np.abs(r6[:, :3]).max(initial=0.0)),
               float(np.abs(r6[:, 3:]).max(initial=0.0)) / length_scale_m)


def solve(state: Any, update: Update, evaluate: Evaluate, force_scale_n: float, what: str,
          options: NewtonOptions = DEFAULT_NEWTON, reuse: Tangent | None = None) -> NewtonResult:
    """Newton from `state` until the residual is below force_tolerance * force_scale_n.

    Full (capped) Newton steps are taken even when the merit rises for a while (a rotation
    step moves nodes along tangents, and the stretch that leaves in axially stiff elements
    is removed by the next step); after _WATCHDOG such steps without a new best merit, the
    solve returns to the best state and backtracks from there (watchdog line search).

    reuse: a tangent from an earlier, nearby solve to start with (modified Newton).

    Raises:
        ConvergenceError: no convergence within max_iterations (message starts with `what`).
    """
    tol = options.force_tolerance * max(force_scale_n, 1.0)
    if reuse is None:
        energy, r, k = evaluate(state, True)
        tangent, fresh = _fresh_tangent(k), True
    else:
        energy, r, _ = evaluate(state, False)
        tangent, fresh = reuse, False
    size = residual_size(r, options.length_scale_m)
    step_size = np.inf
    best = None  # (merit, state, energy, r, tangent) of the best full-Newton iterate
    unimproved = 0
    for it in range(options.max_iterations):
        # converged, or stalled at the rounding floor just above the tolerance
        if size <= tol or (size <= 1e3 * tol and step_size <= _ROUNDING_STEP):
            return NewtonResult(state, tangent, fresh, it)
        if not fresh:
            delta = -tangent.solve(r)
            delta *= _cap(delta, options)
            trial = update(state, delta)
            e_t, r_t, _ = evaluate(trial, False)
            s_t = residual_size(r_t, options.length_scale_m)
            if np.isfinite(s_t) and s_t <= _CONTRACTION * size:
                state, energy, r, size = trial, e_t, r_t, s_t
                step_size = float(np.abs(delta).max()) / options.length_scale_m
                continue
            energy, r, k = evaluate(state, True)
            tangent, fresh = _fresh_tangent(k), True
        merit = _merit(energy, r)
        if best is None or merit < best[0]:
            best, unimproved = (merit, state, energy, r, tangent), 0
        elif unimproved >= _WATCHDOG:
            _, state, energy, r, tangent = best
            delta = _descent_step(tangent.matrix, r, conservative=energy is not None)
            delta *= _cap(delta, options)
            state, energy, r, k = _line_search(state, update, delta, energy, r, evaluate, options)
            tangent, best = _fresh_tangent(k), None
            size = residual_size(r, options.length_scale_m)
            continue
        delta = _descent_step(tangent.matrix, r, conservative=energy is not None)
        delta *= _cap(delta, options)
        step_size = float(np.abs(delta).max()) / options.length_scale_m
        trial = update(state, delta)
        e_t, r_t, k_t = evaluate(trial, True)
        if not (np.all(np.isfinite(r_t)) and np.isfinite(_merit(e_t, r_t))):
            unimproved = _WATCHDOG  # back to the best state next iteration
            continue
        unimproved += 1
        state, energy, r, tangent = trial, e_t, r_t, _fresh_tangent(k_t)
        size = residual_size(r, options.length_scale_m)
    if size <= tol:
        return NewtonResult(state, tangent, fresh, options.max_iterations)
    raise ConvergenceError(
        f"{what}: Newton did not converge in {options.max_iterations} iterations "
        f"(residual {size:.3g} N, tolerance {tol:.3g} N)")


def _merit(energy: float | None, r: np.ndarray) -> float:
    return energy if energy is not None else 0.5 * float(r @ r)


def _descent_step(k: np.ndarray, r: np.ndarray, conservative: bool) -> np.ndarray:
    """Newton step; for an energy, a step of a positive definite (shifted if need be)
    tangent, so that Newton goes downhill and does not settle on a saddle."""
    if not conservative:
        try:
            delta = np.linalg.solve(k, -r)
            if np.all(np.isfinite(delta)):
                return delta
        except np.linalg.LinAlgError:
            pass
    sym = 0.5 * (k + k.T)
    scale = np.abs(np.diag(sym)).mean() + 1e-12
    for shift in (0.0,) + tuple(10.0 ** np.arange(-6, 5)):
        try:
            chol = np.linalg.cholesky(sym + shift * scale * np.eye(len(r)))
        except np.linalg.LinAlgError:
            continue
        if shift == 0.0:
            delta = np.linalg.solve(k, -r)  # the full (unsymmetrised) tangent: quadratic rate
        else:
            delta = -np.linalg.solve(chol.T, np.linalg.solve(chol, r))
        if np.all(np.isfinite(delta)) and delta @ r < 0:
            return delta
    return -r / scale


def _cap(delta: np.ndarray, options: NewtonOptions) -> float:
    d6 = delta.reshape(-1, 6)
    rot = float(np.linalg.norm(d6[:, 3:], axis=1).max(initial=0.0))
    trans = float(np.linalg.norm(d6[:, :3], axis=1).max(initial=0.0))
    return min(1.0, options.max_rotation_rad / max(rot, 1e-300), options.max_translation_m / max(trans, 1e-300))


def _line_search(state, update, delta, energy, r, evaluate, options):
    """Backtrack along delta; returns the accepted (state, energy, residual, tangent)."""
    merit0 = _merit(energy, r)
    slope = float(delta @ r) if energy is not None else -float(r @ r)
    alpha = 1.0
    fallback = None
    for trial in range(options.line_search_steps):
        trial_state = update(state, alpha * delta)
        e_t, r_t, k_t = evaluate(trial_state, trial == 0)
        merit = _merit(e_t, r_t)
        if np.isfinite(merit) and merit <= merit0 + 1e-4 * alpha * slope:
            break
        # Near the solution the energy is flat to rounding: a smaller residual will do.
        if fallback is None and np.isfinite(merit) and float(r_t @ r_t) < float(r @ r):
            fallback = alpha
        alpha *= 0.5
    else:
        alpha = fallback if fallback is not None else alpha
        trial_state = update(state, alpha * delta)
        k_t = None
    if k_t is None:
        e_t, r_t, k_t = evaluate(trial_state, True)
    return trial_state, e_t, r_t, k_t
