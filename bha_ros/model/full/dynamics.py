"""Implicit time stepping: the HHT-alpha method in the spatial (updated) form.

Unknown per step: the increment Delta of the masters (translations, and spatial rotation
increments composed as Q <- exp(dtheta) Q). Newmark relations on Delta give the end-of-step
acceleration and velocity; the HHT equation
    M a1 + (1 + alpha) (C v1 + r(q1)) - alpha (C v0 + r(q0)) = 0
with r the static residual (internal minus external forces), beta = (1 - alpha)^2 / 4 and
gamma = 1/2 - alpha is second-order accurate and damps the highest modes for alpha < 0.
The mass matrix is taken at the start of the step and the gyroscopic terms of the plates
are neglected (their rotational inertia is small against the bellows' translation).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bha_ros.model.full.corotational import ElementMaterial
from bha_ros.model.full.newton import NewtonOptions, solve
from bha_ros.model.full.structure import Structure


@dataclass
class DynamicState:
    """x, q: master configuration; v, a: (ndof,) velocity and acceleration (spatial);
    residual: (ndof,) static residual r(q) at this state; tangent: the static tangent
    stiffness last computed (at or near this state; Rayleigh damping uses it)."""

    x: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    residual: np.ndarray
    tangent: np.ndarray


# static(x, q, tangent) -> (residual, tangent or None) under the end-of-step loads
StaticResidual = Callable[[np.ndarray, np.ndarray, bool], tuple[np.ndarray, np.ndarray | None]]


@dataclass
class StepLoads:
    """The end-of-step loads in the form the compiled step takes: element constants,
    gravity field (m/s^2, base frame) and dead external forces on the DOF (ndof,)."""

    material: ElementMaterial
    gravity: np.ndarray
    external: np.ndarray


def hht_step(structure: Structure, state: DynamicState, dt_s: float, alpha: float,
             damping: tuple[float, float], static: StaticResidual, force_scale_n: float,
             what: str, options: NewtonOptions = NewtonOptions(),
             loads: StepLoads | None = None) -> DynamicState:
    """One HHT-alpha step of length dt_s (full Newton: a fresh Jacobian every iteration,
    which converges in two or three iterations and costs less than reusing an old one).

    With `loads` (the same loads as `static`) the step first runs as compiled plain Newton
    (Structure.fast_step, which builds the same mass and damping matrices itself); only if
    that does not converge does it take the safeguarded Python path.

    damping: Rayleigh coefficients (a 1/s, b s), C = a M + b K with K the symmetric part of
    the state's tangent.

    Raises:
        ConvergenceError: Newton failed (message starts with `what`).
    """
    tol = options.force_tolerance * max(force_scale_n, 1.0)
    if loads is not None:
        fast = structure.fast_step(state, dt_s, alpha, damping, loads.material, loads.gravity,
                                   loads.external, tol, options)
        if fast is not None:
            return DynamicState(*fast)
    beta = 0.25 * (1.0 - alpha) ** 2
    gamma = 0.5 - alpha
    mass = structure.mass_matrix(state.x, state.q)
    damp = damping[0] * mass + damping[1] * 0.5 * (state.tangent + state.tangent.T)
    old = -alpha * (damp @ state.v + state.residual)
    v0, a0 = state.v, state.a
    c_a = 1.0 / (beta * dt_s**2)
    c_v = gamma / (beta * dt_s)
    lead = c_a * mass + (1.0 + alpha) * c_v * damp

    def kinematics(delta):
        acc = c_a * (delta - dt_s * v0 - dt_s**2 * (0.5 - beta) * a0)
        return acc, v0 + dt_s * ((1.0 - gamma) * a0 + gamma * acc)

    def update(z, step):
        x, q, delta = z
        x, q = structure.update(x, q, step)
        return x, q, delta + step

    last: dict = {}

    def evaluate(z, tangent):
        x, q, delta = z
        acc, vel = kinematics(delta)
        r, k = static(x, q, tangent)
        last["z"], last["rk"] = z, (r, k)
        res = mass @ acc + (1.0 + alpha) * (damp @ vel + r) + old
        return None, res, None if k is None else lead + (1.0 + alpha) * k

    pred = dt_s * v0 + 0.5 * dt_s**2 * a0  # constant-acceleration predictor
    start = update((state.x, state.q, np.zeros_like(v0)), pred)
    result = solve(start, update, evaluate, force_scale_n, what, options)
    x, q, delta = result.state
    acc, vel = kinematics(delta)
    r, k = last["rk"] if last["z"] is result.state else static(x, q, False)
    if k is None:
        k = state.tangent
    return DynamicState(x, q, vel, acc, r, k)
