"""A single clamped rod built from the `full` model's elements and solvers.

It is the reference problem of the validation and the benchmark: the arm reduced to its
equivalent rod (docs/validation.md, reference problems), the end-moment roll-up, the comparison with PyElastica.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from bha_ros.model.full import adaptive
from bha_ros.model.full.corotational import ElementMaterial
from bha_ros.model.full.dynamics import NO_TANGENT, AxialLaw, DynamicState, StepLoads, hht_step, step_settings
from bha_ros.model.full.newton import NewtonOptions, on_pair, solve
from bha_ros.model.full.structure import Structure
from bha_ros.model.full.topology import rod_structure


@dataclass(frozen=True)
class RodSpec:
    """A uniform rod along z, clamped at z = 0 (SI units)."""

    length_m: float
    bending_stiffness_nm2: float
    mass_per_length_kg_m: float
    axial_stiffness_n: float | None = None  # EA, N; None: 1e4 EI / L^2 (near-inextensible)
    torsional_stiffness_nm2: float | None = None  # GJ, defaults to EI
    elements: int = 8
    consistent_mass: bool = False


class ClampedRod:
    """Static and dynamic solutions of a clamped rod under a dead tip wrench and a uniform
    gravity field (base frame)."""

    def __init__(self, spec: RodSpec, gravity_m_s2: np.ndarray | None = None,
                 rayleigh: tuple[float, float] = (0.0, 0.0), hht_alpha: float = 0.0) -> None:
        self.spec = spec
        n = spec.elements
        self.structure: Structure = rod_structure(spec.length_m, n, spec.mass_per_length_kg_m,
                                                  spec.consistent_mass)
        gj = spec.bending_stiffness_nm2 if spec.torsional_stiffness_nm2 is None else spec.torsional_stiffness_nm2
        ea = (1e4 * spec.bending_stiffness_nm2 / spec.length_m**2 if spec.axial_stiffness_n is None
              else spec.axial_stiffness_n)
        self.material = ElementMaterial(
            l0=np.full(n, spec.length_m / n), ei=np.full(n, spec.bending_stiffness_nm2),
            gj=np.full(n, gj), ea=np.full(n, ea), eps_rest=np.zeros(n),
            n_stiff=np.zeros(n))
        self.gravity = np.zeros(3) if gravity_m_s2 is None else np.asarray(gravity_m_s2, dtype=float)
        self._weight = spec.mass_per_length_kg_m * spec.length_m * float(np.linalg.norm(self.gravity))
        self.rayleigh = rayleigh
        self.hht_alpha = hht_alpha
        self.options = NewtonOptions(max_translation_m=0.25 * spec.length_m, length_scale_m=0.25 * spec.length_m)
        self.x, self.q = self.structure.reference()
        self._tip_dof = self.structure.ndof - 6
        self.state: DynamicState | None = None
        self._wrench = np.zeros(6)  # the dead tip wrench of the last step
        self._control = (NO_TANGENT, 0.0, 0.0)  # run_adaptive's (k_prev, h_prev, h_next), adaptive.adaptive_step
        # material_at's law for a rod: one "bellows" of axial stiffness EA and no pressure area,
        # so that adaptive_step's per-substep material is the rod's own
        self._law = AxialLaw(ea0=np.full(6, ea), effective_area=0.0, stiffening_strain=0.0, stiffening_area=0.0,
                             flow_tension=np.zeros(6), element_bellows=np.zeros(n, dtype=np.int64))

    def _evaluate(self, wrench: np.ndarray):
        st = self.structure
        ext = np.zeros(st.ndof)
        ext[self._tip_dof:] = wrench
        conservative = not np.any(wrench[3:])

        def evaluate(x, q, tangent):
            e_int, f_int, k = st.internal(x, q, self.material, tangent)
            e_g, f_g, k_g = st.gravity(x, q, self.gravity)
            energy = e_int + e_g - float(wrench[:3] @ x[-1]) if conservative else None
            return energy, f_int - f_g - ext, None if k is None else k + k_g

        return evaluate

    def _force_scale(self, wrench: np.ndarray) -> float:
        f0, f1, f2, m0, m1, m2 = wrench.tolist()
        return max(abs(f0), abs(f1), abs(f2), max(abs(m0), abs(m1), abs(m2)) / self.spec.length_m,
                   self._weight, 1e-3)

    def static(self, tip_wrench: np.ndarray, load_steps: int = 1) -> np.ndarray:
        """Equilibrium under a dead tip wrench (force N, moment N m), applied in
        `load_steps` equal increments; returns node positions (n+1, 3), m."""
        wrench = np.asarray(tip_wrench, dtype=float)
        x, q = self.x, self.q
        for i in range(1, load_steps + 1):
            ev = self._evaluate(wrench * i / load_steps)
            res = solve((x, q), lambda z, d: self.structure.update(z[0], z[1], d),
                        on_pair(ev), self._force_scale(wrench),
                        f"rod static solve, load step {i}/{load_steps}", self.options)
            x, q = res.state
        self.x, self.q = x, q
        return x.copy()

    def tip_rotation(self) -> np.ndarray:
        """Rotation matrix of the tip frame."""
        return self.q[-1].copy()

    def modes(self, count: int) -> np.ndarray:
        """Lowest natural frequencies (Hz) about the current configuration, no tip load."""
        _, _, k = self._evaluate(np.zeros(6))(self.x, self.q, True)
        m = self.structure.mass_matrix(self.x, self.q)
        lam = sla.eigh(0.5 * (k + k.T), m, eigvals_only=True, subset_by_index=[0, count - 1])
        return np.sqrt(np.abs(lam)) / (2.0 * math.pi)

    def start_dynamics(self) -> None:
        """Rest at the current configuration (zero velocity and acceleration)."""
        r_zero = np.zeros(6)
        _, r, k = self._evaluate(r_zero)(self.x, self.q, True)
        z = np.zeros(self.structure.ndof)
        self.state = DynamicState(self.x, self.q, z.copy(), z.copy(), r, self.structure.to_band(k))
        self._wrench = np.zeros(6)
        self._control = (NO_TANGENT, 0.0, 0.0)

    def step(self, dt_s: float, tip_wrench: np.ndarray) -> np.ndarray:
        """One HHT-alpha step under a dead tip wrench; returns the tip position, m
        (after start_dynamics)."""
        if self.state is None:
            raise RuntimeError("ClampedRod.step before start_dynamics")
        wrench = np.asarray(tip_wrench, dtype=float)
        ext = np.zeros(self.structure.ndof)
        ext[self._tip_dof:] = wrench
        loads = StepLoads(self.material, self.gravity, ext)
        self.state = hht_step(self.structure, self.state, dt_s, self.hht_alpha, self.rayleigh, loads,
                              self._force_scale(wrench), "rod time step", self.options)
        self.x, self.q = self.state.x, self.state.q
        self._wrench = wrench
        return self.x[-1].copy()

    def run_adaptive(self, duration_s: float, tip_wrench: np.ndarray, tolerance_m: float,
                     capacity: int = 100_000) -> tuple[np.ndarray, np.ndarray]:
        """Error-controlled HHT-alpha substeps (adaptive.adaptive_step, one compiled call)
        over duration_s, the dead tip wrench ramping linearly from the last step's to
        tip_wrench; the step length the control asks for is carried over to the next call.
        Returns the end time of every substep (s, from the start of this call) and the tip
        position there (m).

        Raises:
            RuntimeError: before start_dynamics, without the compiled kernels, with more
                than `capacity` substeps, or if a substep fails even at 1e-6 duration_s
                (the state is then where it stopped).
        """
        if self.state is None or not self.structure.compiled:
            raise RuntimeError("ClampedRod.run_adaptive needs start_dynamics and the compiled kernels")
        wrench = np.asarray(tip_wrench, dtype=float)
        st, ndof = self.structure, self.structure.ndof
        ext0, ext1 = np.zeros(ndof), np.zeros(ndof)
        ext0[self._tip_dof:], ext1[self._tip_dof:] = self._wrench, wrench
        settings = step_settings(duration_s, self.hht_alpha, self.rayleigh, self._force_scale(wrench), self.options)
        control = adaptive.ErrorControl(tolerance=float(tolerance_m), min_fraction=1e-6, growth=adaptive.GROWTH)
        times, tips, filled = np.empty(capacity), np.empty((capacity, 3)), np.zeros(1, dtype=np.int64)
        n_m = self.material
        material = (n_m.l0, n_m.ei, n_m.gj, n_m.ea.copy(), n_m.eps_rest.copy(), n_m.n_stiff.copy())
        ok, *end, k_prev, h_prev, h_next, _, _ = adaptive.adaptive_step(
            tuple(self.state), *self._control, st.kernel_inertia, st.kernel_mesh, material, self._law, np.zeros(6),
            np.zeros(6), self.gravity, ext0, ext1, settings, control, (st.x0.shape[0] - 1, 0.0, times, tips, filled))
        self.state = DynamicState(*end)
        self.x, self.q = self.state.x, self.state.q
        if not ok or filled[0] >= capacity:
            raise RuntimeError(f"rod adaptive run: {'no convergence' if not ok else 'more than capacity substeps'}")
        self._wrench, self._control = wrench, (k_prev, h_prev, h_next)
        return times[:filled[0]].copy(), tips[:filled[0]].copy()
