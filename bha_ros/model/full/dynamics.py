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

from typing import NamedTuple

import numpy as np

from bha_ros.model.banded import njit
from bha_ros.model.full import kernel
from bha_ros.model.full.corotational import ElementMaterial
from bha_ros.model.full.newton import DEFAULT_NEWTON, NewtonOptions, solve
from bha_ros.model.full.structure import KernelInertia, KernelMesh, Structure

# The compiled step hands over to the safeguarded one beyond these (a hard step):
_FAST_ITERATIONS = 12
_FAST_STEP_ROTATION = 0.3  # rad per master and step
# ... and recomputes its Jacobian when an iteration cuts the residual by less than this
_FAST_CONTRACTION = 0.5
# kernel.hht_step's k_before when no tangent of the step before is known
NO_TANGENT = np.empty((0, 0))


class DynamicState(NamedTuple):
    """x, q: master configuration; v, a: (ndof,) velocity and acceleration (spatial);
    residual: (ndof,) static residual r(q) at this state; tangent: the static tangent
    stiffness last computed (at or near this state; Rayleigh damping uses it), in the
    kernel's banded storage (Structure.to_band / from_band)."""

    x: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    residual: np.ndarray
    tangent: np.ndarray


class StepLoads(NamedTuple):
    """The loads at the end of a step: element constants, gravity field (m/s^2, base
    frame, acting on the structure's masses) and dead external forces on the DOF (ndof,)."""

    material: ElementMaterial
    gravity: np.ndarray
    external: np.ndarray


class StepSettings(NamedTuple):
    """What the compiled step needs besides state and loads (SI units)."""

    dt: float
    alpha: float
    damping_mass: float        # Rayleigh a, 1/s
    damping_stiffness: float   # Rayleigh b, s
    tol: float                 # residual tolerance, N
    max_iterations: int
    max_rotation: float        # rad per master, per iteration and per step
    max_translation: float     # m per master and iteration
    length_scale: float        # m, moments are compared as forces times this length
    contraction: float         # a kept Jacobian must cut the residual by this per iteration


class AxialLaw(NamedTuple):
    """The constants of the axial law (kernel.material_at) per bellows, as the kernels take them."""

    ea0: np.ndarray               # (6,) unpressurised EA = k_axial L per bellows, N
    effective_area: float         # m^2
    stiffening_strain: float      # <= 0: linear law
    stiffening_area: float        # m^2
    flow_tension: np.ndarray      # (6,) rho A V^2, N
    element_bellows: np.ndarray   # (n_el,) bellows of each element


@njit(cache=True)
def step_at_pressures(state, k_before, inertia, mesh, material, law, pressures, gravity, external, settings):
    """kernel.hht_step with the element constants at these bellows pressures (Pa, (6,);
    written into material's arrays by the axial law), its named-tuple arguments given as
    plain tuples (state, inertia, mesh, material, law, settings: the fields in order):
    numba converts a plain tuple of arrays several times faster than a named tuple, which
    matters when Python calls it once per step."""
    mat = ElementMaterial(*material)
    kernel.material_at(mat, AxialLaw(*law), pressures)
    return kernel.hht_step(state, k_before, KernelInertia(*inertia), KernelMesh(*mesh),
                           StepLoads(mat, gravity, external), StepSettings(*settings))


@njit(cache=True)
def step_and_snapshot(state, k_before, inertia, mesh, material, law, pressures, gravity, external, settings, shown):
    """step_at_pressures, then, if it converged, kernel.checked_snapshot_arrays of the new
    state and the tip's rotation vector (rad) from its quaternion: what FullArmModel.step
    needs of a step, in one call (each call from Python and each array it returns costs
    microseconds). shown: (l0, bellows_elements, plates) as checked_snapshot_arrays takes
    them; the tip is the last of plates.

    Returns (converged, x, q, v, a, residual, tangent, extremes, nodes, lengths, poses,
    tip rotation vector); the snapshot's arrays are empty unless converged."""
    ok, x, q, v, a, r, k, _ = step_at_pressures(state, k_before, inertia, mesh, material, law, pressures, gravity,
                                                external, settings)
    l0, bellows_elements, plates = shown
    if not ok:
        return (False, x, q, v, a, r, k, (False, 0.0, 0.0, 0.0, 0.0), np.empty((0, 0, 3)), np.empty(0),
                np.empty((0, 7)), (0.0, 0.0, 0.0))
    extremes, nodes, lengths, poses = kernel.checked_snapshot_arrays(x, q, v, mesh[0], mesh[1], l0, bellows_elements,
                                                                     plates)
    rotvec = (0.0, 0.0, 0.0)
    if poses.shape[0] > 0:
        rotvec = kernel.quaternion_rotvec(poses[poses.shape[0] - 1, 3:])
    return True, x, q, v, a, r, k, extremes, nodes, lengths, poses, rotvec


def static_residual(structure: Structure, loads: StepLoads, x: np.ndarray, q: np.ndarray,
                    tangent: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Static residual r = internal - gravity - external forces (ndof,) and, if asked, its
    tangent (ndof, ndof)."""
    _, f_int, k = structure.internal(x, q, loads.material, tangent)
    _, f_g, k_g = structure.gravity(x, q, loads.gravity)
    return f_int - f_g - loads.external, None if k is None else k + k_g


def hht_step(structure: Structure, state: DynamicState, dt_s: float, alpha: float,
             damping: tuple[float, float], loads: StepLoads, force_scale_n: float, what: str,
             options: NewtonOptions = DEFAULT_NEWTON) -> DynamicState:
    """One HHT-alpha step of length dt_s under the end-of-step `loads`: the compiled plain
    Newton (`compiled_step`) if it converges, else the safeguarded Python path
    (`safeguarded_step`).

    damping: Rayleigh coefficients (a 1/s, b s), C = a M + b K with K the symmetric part of
    the state's tangent.

    Raises:
        ConvergenceError: Newton failed (message starts with `what`).
    """
    fast = compiled_step(structure, state, dt_s, alpha, damping, loads, force_scale_n, options)
    if fast is not None:
        return fast
    return safeguarded_step(structure, state, dt_s, alpha, damping, loads, force_scale_n, what, options)


def compiled_step(structure: Structure, state: DynamicState, dt_s: float, alpha: float,
                  damping: tuple[float, float], loads: StepLoads, force_scale_n: float,
                  options: NewtonOptions = DEFAULT_NEWTON) -> DynamicState | None:
    """The step as one call of kernel.hht_step (Newton keeping its Jacobian while it
    converges fast, at most 12 iterations, no master turning more than 0.3 rad); None
    without numba or if it did not converge."""
    if not structure.compiled:
        return None
    settings = step_settings(dt_s, alpha, damping, force_scale_n, options)
    ok, *end, _ = kernel.hht_step(state, NO_TANGENT, structure.kernel_inertia, structure.kernel_mesh, loads, settings)
    return DynamicState(*end) if ok else None


def step_settings(dt_s: float, alpha: float, damping: tuple[float, float], force_scale_n: float,
                  options: NewtonOptions) -> StepSettings:
    """The compiled step's settings for these scheme, damping and Newton options."""
    return StepSettings(
        dt=float(dt_s), alpha=float(alpha), damping_mass=float(damping[0]),
        damping_stiffness=float(damping[1]), tol=options.force_tolerance * max(force_scale_n, 1.0),
        max_iterations=_FAST_ITERATIONS, max_rotation=_FAST_STEP_ROTATION,
        max_translation=float(options.max_translation_m), length_scale=float(options.length_scale_m),
        contraction=_FAST_CONTRACTION)


def safeguarded_step(structure: Structure, state: DynamicState, dt_s: float, alpha: float,
                     damping: tuple[float, float], loads: StepLoads, force_scale_n: float, what: str,
                     options: NewtonOptions = DEFAULT_NEWTON) -> DynamicState:
    """The step by safeguarded Newton (newton.solve: capped increments, line search), with
    the numpy or compiled assembly as the structure has it.

    Raises:
        ConvergenceError: Newton failed (message starts with `what`).
    """
    beta = 0.25 * (1.0 - alpha) ** 2
    gamma = 0.5 - alpha
    mass = structure.mass_matrix(state.x, state.q)
    tangent = structure.from_band(state.tangent)
    damp = damping[0] * mass + damping[1] * 0.5 * (tangent + tangent.T)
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
        r, k = static_residual(structure, loads, x, q, tangent)
        last["z"], last["rk"] = z, (r, k)
        res = mass @ acc + (1.0 + alpha) * (damp @ vel + r) + old
        return None, res, None if k is None else lead + (1.0 + alpha) * k

    pred = dt_s * v0 + 0.5 * dt_s**2 * a0  # constant-acceleration predictor
    start = update((state.x, state.q, np.zeros_like(v0)), pred)
    result = solve(start, update, evaluate, force_scale_n, what, options)
    x, q, delta = result.state
    acc, vel = kinematics(delta)
    r, k = last["rk"] if last["z"] is result.state else static_residual(structure, loads, x, q, False)
    return DynamicState(x, q, vel, acc, r, state.tangent if k is None else structure.to_band(k))
