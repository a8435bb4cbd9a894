"""A small dense convex QP solver: min 1/2 x'Px + q'x subject to lower <= A x <= upper.

The ADMM iteration of OSQP (Stellato et al., "OSQP: an operator splitting solver for
quadratic programs", Math. Prog. Comp. 2020, Algorithm 1: over-relaxation 1.6, fixed step
rho, one Cholesky factorisation a solve), dense in numpy: the tip MPC's problems have a few dozen
variables, where osqp's sparse C machinery and its dependencies would buy nothing, and a
warm start from the previous period's solution makes a few tens of iterations enough.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from bha_ros.errors import BhaError


@dataclass(frozen=True)
class QpResult:
    """x the solution, iterations taken, converged: residuals within the tolerances."""

    x: np.ndarray
    iterations: int
    converged: bool


def solve_qp(p: np.ndarray, q: np.ndarray, a: np.ndarray, lower: np.ndarray, upper: np.ndarray,
             x0: np.ndarray | None = None, *, rho: float = 1.0, sigma: float = 1e-6, alpha: float = 1.6,
             tolerance: float = 1e-4, max_iterations: int = 200) -> QpResult:
    """Solve the QP by ADMM (P symmetric positive semidefinite, lower <= upper).

    Returns the last iterate when max_iterations is reached (converged False): for a
    controller, a nearly optimal move within the bounds' tolerance is better than none.

    Raises:
        BhaError: shapes that do not fit, or a lower bound above its upper bound.
    """
    n, m = len(q), len(lower)
    if p.shape != (n, n) or a.shape != (m, n) or upper.shape != (m,):
        raise BhaError(f"QP shapes do not fit: P {p.shape}, q {q.shape}, A {a.shape}, bounds {lower.shape} "
                       f"{upper.shape}")
    if np.any(lower > upper):
        i = int(np.argmax(lower > upper))
        raise BhaError(f"QP constraint {i}: lower bound {lower[i]} above upper bound {upper[i]}")
    # K = P + sigma I + rho A'A is positive definite (sigma > 0): its inverse, once (the
    # problems are small, a product a step is cheaper than a triangular solve).
    k_inv = cho_solve(cho_factor(p + sigma * np.eye(n) + rho * a.T @ a), np.eye(n))
    a_t = a.T
    x = np.zeros(n) if x0 is None else np.asarray(x0, float).copy()
    z = np.clip(a @ x, lower, upper)
    y = np.zeros(m)
    for k in range(1, max_iterations + 1):
        x_tilde = k_inv @ (sigma * x - q + a_t @ (rho * z - y))
        z_tilde = a @ x_tilde
        x = alpha * x_tilde + (1.0 - alpha) * x
        z_relaxed = alpha * z_tilde + (1.0 - alpha) * z
        z_next = np.clip(z_relaxed + y / rho, lower, upper)
        y = y + rho * (z_relaxed - z_next)
        dual_change = rho * np.max(np.abs(a_t @ (z_next - z))) if m else 0.0
        z = z_next
        primal = np.max(np.abs(a @ x - z)) if m else 0.0
        if primal <= tolerance and dual_change <= tolerance:
            return QpResult(x, k, True)
    return QpResult(x, max_iterations, False)
