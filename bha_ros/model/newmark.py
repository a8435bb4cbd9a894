"""Implicit time integration of M a + C v + K u = f: the HHT-alpha member of the Newmark family.

Hilber-Hughes-Taylor (1977): the equation of motion is met at the weighted instant
t_{n+1} - alpha dt for stiffness, damping and load, with the Newmark updates
    u_{n+1} = u_n + dt v_n + dt^2 ((1/2 - beta) a_n + beta a_{n+1})
    v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})
and beta = (1 + alpha)^2 / 4, gamma = 1/2 + alpha. It is unconditionally stable and second
order for 0 <= alpha <= 1/3. The parameter here is the spectral radius at infinite frequency,
rho_inf in [1/2, 1], alpha = (1 - rho_inf) / (1 + rho_inf): rho_inf = 1 is the Newmark
average-acceleration (trapezoidal) rule, which conserves the energy of an undamped linear
system exactly; rho_inf < 1 damps the highest (spatially unresolved) modes numerically.

Two ways to advance, identical in exact arithmetic:
- `HHTIntegrator.step`: one step in physical DOFs (one linear solve), for changing inputs;
- `ModalRunner.run`: many steps with constant inputs in modal coordinates, where each mode's
  step is a 3x3 linear map; the response at every step is then a sum of precomputed matrix
  powers, so thousands of steps cost a few array operations.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from bha_ros.model.modal import mass_normalised_modes


@dataclass(frozen=True)
class HHTCoefficients:
    """alpha, beta, gamma of the HHT scheme for a spectral radius rho_inf in [0.5, 1]."""

    alpha: float
    beta: float
    gamma: float

    @classmethod
    def from_spectral_radius(cls, rho_inf: float) -> HHTCoefficients:
        if not 0.5 <= rho_inf <= 1.0:
            raise ValueError(f"spectral radius at infinity must be in [0.5, 1], got {rho_inf}")
        alpha = (1.0 - rho_inf) / (1.0 + rho_inf)
        return cls(alpha=alpha, beta=0.25 * (1.0 + alpha) ** 2, gamma=0.5 + alpha)


class HHTIntegrator:
    """One HHT step of M a + C v + K u = f with constant matrices (SI units throughout).

    Args:
        mass, damping, stiffness: (n, n) matrices; damping may be None (no damping).
        dt_s: fixed step, s.
        rho_inf: spectral radius at infinite frequency (1 = no numerical damping).
    """

    def __init__(self, mass: np.ndarray, damping: np.ndarray | None, stiffness: np.ndarray,
                 dt_s: float, rho_inf: float = 1.0) -> None:
        self.c = HHTCoefficients.from_spectral_radius(rho_inf)
        self.dt_s = float(dt_s)
        self.mass, self.damping, self.stiffness = mass, damping, stiffness
        a, b, g, dt = self.c.alpha, self.c.beta, self.c.gamma, self.dt_s
        effective = mass + (1.0 - a) * b * dt**2 * stiffness
        if damping is not None:
            effective = effective + (1.0 - a) * g * dt * damping
        # LAPACK directly: at ~100 DOF scipy's wrappers cost more than the arithmetic, and
        # the factorization is redone whenever the pressures change (every step while the
        # valves slew). Cholesky when the matrix is positive definite, LU otherwise (an
        # unstable arm whose K is indefinite).
        factor, info = lapack.dpotrf(effective, lower=False, clean=False)
        if info == 0:
            self._solve = lambda r: lapack.dpotrs(factor, r, lower=False)[0]
        else:
            lu, piv, info = lapack.dgetrf(effective)
            if info != 0:
                raise ValueError("the HHT effective matrix is singular")
            self._solve = lambda r: lapack.dgetrs(lu, piv, r)[0]

    def initial_acceleration(self, u: np.ndarray, v: np.ndarray, f: np.ndarray) -> np.ndarray:
        """The acceleration that satisfies the equation of motion at the current instant."""
        r = f - self.stiffness @ u
        if self.damping is not None:
            r = r - self.damping @ v
        return scipy.linalg.solve(self.mass, r, assume_a="pos")

    def step(self, u: np.ndarray, v: np.ndarray, a: np.ndarray, f_old: np.ndarray,
             f_new: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, a) at t_n and loads at t_n, t_{n+1} -> (u, v, a) at t_{n+1}."""
        al, b, g, dt = self.c.alpha, self.c.beta, self.c.gamma, self.dt_s
        u_pred = u + dt * v + dt**2 * (0.5 - b) * a
        v_pred = v + dt * (1.0 - g) * a
        if al:
            r = (1.0 - al) * f_new + al * f_old - self.stiffness @ ((1.0 - al) * u_pred + al * u)
        else:
            r = f_new - self.stiffness @ u_pred
        if self.damping is not None:
            r = r - self.damping @ ((1.0 - al) * v_pred + al * v)
        a_new = self._solve(r)
        return u_pred + b * dt**2 * a_new, v_pred + g * dt * a_new, a_new


@dataclass
class ModalRun:
    """Result of `ModalRunner.run`: outputs at every step and the final physical state.

    Attributes:
        outputs: (steps, n_out) selected DOFs (rows of `output_rows`) after each step.
        u, v, a: (n,) displacement, velocity, acceleration after the last step.
    """

    outputs: np.ndarray
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray


class ModalRunner:
    """Constant-input HHT runs in modal coordinates (Rayleigh damping C = a_m M + b_k K).

    Rayleigh damping keeps the modes uncoupled, and the HHT update is linear in M, C and K,
    so integrating each modal equation q'' + c_i q' + omega_i^2 q = phi_i^T f with the same
    scheme is exactly the physical-DOF integration written in another basis.

    Args:
        mass, stiffness: (n, n) matrices.
        rayleigh_mass_1_s, rayleigh_stiffness_s: Rayleigh coefficients a_m (1/s), b_k (s).
        dt_s, rho_inf: as for `HHTIntegrator`.
        block_steps: steps per precomputed block (memory ~ n * block_steps * 4 floats).
    """

    def __init__(self, mass: np.ndarray, stiffness: np.ndarray, rayleigh_mass_1_s: float,
                 rayleigh_stiffness_s: float, dt_s: float, rho_inf: float = 1.0,
                 block_steps: int = 500) -> None:
        self.c = HHTCoefficients.from_spectral_radius(rho_inf)
        self.mass = mass
        omega2, self.modes = mass_normalised_modes(stiffness, mass)
        damping = rayleigh_mass_1_s + rayleigh_stiffness_s * omega2
        self.step_map, self.load_map = _modal_step_maps(omega2, damping, dt_s, self.c)
        self.block_steps = int(block_steps)
        # Row 0 (displacement) of A^j and of sum_{i<j} A^i b for j = 1..block, and the
        # full A^block and its load sum to jump from one block to the next.
        n = len(omega2)
        power = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        load_sum = np.zeros((n, 3))
        self._row_powers = np.empty((self.block_steps, n, 3))
        self._row_loads = np.empty((self.block_steps, n))
        load_column = self.load_map[:, :, None]
        for j in range(self.block_steps):
            load_sum = load_sum + (power @ load_column)[:, :, 0]
            power = self.step_map @ power
            self._row_powers[j] = power[:, 0, :]
            self._row_loads[j] = load_sum[:, 0]
        self._block_power = power
        self._block_load = load_sum

    def run(self, u: np.ndarray, v: np.ndarray, a: np.ndarray, f: np.ndarray, steps: int,
            output_rows: np.ndarray) -> ModalRun:
        """Advance `steps` steps from (u, v, a) under the constant load f.

        Args:
            output_rows: (n_out, n) matrix; outputs[k] = output_rows @ u after step k + 1.
        """
        phi = self.modes
        to_modal = phi.T @ self.mass
        z = np.stack([to_modal @ u, to_modal @ v, to_modal @ a], axis=1)
        g = phi.T @ f
        out_modes = output_rows @ phi
        # Fold the output projection into the tables: y_j = T_j . z + L_j . g per block.
        n_out = out_modes.shape[0]
        table_z = np.einsum("on,jnc->jonc", out_modes, self._row_powers).reshape(
            self.block_steps * n_out, -1)
        table_g = np.einsum("on,jn->jon", out_modes, self._row_loads).reshape(self.block_steps * n_out, -1)
        outputs = np.empty((steps, n_out))
        done = 0
        while done < steps:
            k = min(self.block_steps, steps - done)
            rows = slice(0, k * n_out)
            y = table_z[rows] @ z.ravel() + table_g[rows] @ g
            outputs[done:done + k] = y.reshape(k, n_out)
            if k == self.block_steps:
                z = np.einsum("nij,nj->ni", self._block_power, z) + self._block_load * g[:, None]
            else:
                for _ in range(k):
                    z = np.einsum("nij,nj->ni", self.step_map, z) + self.load_map * g[:, None]
            done += k
        return ModalRun(outputs=outputs, u=phi @ z[:, 0], v=phi @ z[:, 1], a=phi @ z[:, 2])


def _modal_step_maps(omega2: np.ndarray, damping: np.ndarray, dt: float,
                     c: HHTCoefficients) -> tuple[np.ndarray, np.ndarray]:
    """Per mode, the 3x3 map A and load vector b with z_{n+1} = A z_n + b g for constant g.

    z = (q, q', q''); the scalar HHT step with unit mass, damping c_i and stiffness omega_i^2.
    """
    al, b, g = c.alpha, c.beta, c.gamma
    n = len(omega2)
    # Predictors as linear maps of z: u_pred = P_u z, v_pred = P_v z.
    p_u = np.array([1.0, dt, dt**2 * (0.5 - b)])
    p_v = np.array([0.0, 1.0, dt * (1.0 - g)])
    e_u, e_v = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    s = 1.0 + (1.0 - al) * (g * dt * damping + b * dt**2 * omega2)
    # a_{n+1} = (g - k ((1-al) u_pred + al u) - c ((1-al) v_pred + al v)) / s
    row_a = -(omega2[:, None] * ((1.0 - al) * p_u + al * e_u)
              + damping[:, None] * ((1.0 - al) * p_v + al * e_v)) / s[:, None]
    step_map = np.empty((n, 3, 3))
    step_map[:, 2, :] = row_a
    step_map[:, 0, :] = p_u + b * dt**2 * row_a
    step_map[:, 1, :] = p_v + g * dt * row_a
    load_a = 1.0 / s
    load_map = np.stack([b * dt**2 * load_a, g * dt * load_a, load_a], axis=1)
    return step_map, load_map
