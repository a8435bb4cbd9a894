"""The seed paper's planar model of the BHA trunk (Behl et al., IMAACA 2012).

Six bellows, each a straight Hermite beam of `elements_per_bellows` elements, bend in the
x-z plane (z along the undeformed arm). Three bellows form a section: they start at the base
(section 1) or at section 1's plate (section 2) and end at their section's plate. A plate is
rigid and the bellows sit at zero offset, so a plate is one node shared by its bellows' end
nodes (same w, same slope; no parallel-axis stiffness). The base is clamped.

Pressure only changes stiffness, through each bellows' axial force
    N_i = p_i pi R^2 - rho_f A_f V_i^2   (N; pressure stiffens, flow softens, as in the paper)
entering the geometric stiffness. The paper drops the gyroscopic flow term and damping; so
does this model (optional Rayleigh damping defaults to zero). Loads: the configured
transverse forces on the two plates, always on, plus an optional in-plane tip wrench
(within the limits of bha_ros.model.health).

State bounds (a step or static solve beyond them raises health.NumericalFault and keeps the
last good state): a slope dw/dz above 20 (87 deg) anywhere, a transverse displacement
above five times the arm's length or a node speed above 50 m/s. The model is linear, so
its answers are accurate for small slopes only, yet its validation uses it well beyond
(Table 1's plate forces at zero pressure bend the tip by 0.25 m at a slope of 2); the
bounds catch what no allowed load can produce: a NaN, a blown-up integration, a tip metres
away.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from bha_ros.errors import BhaError
from bha_ros.model import banded, health, paper_kernel
from bha_ros.model.interface import Trajectory
from bha_ros.model.modal import eigenvalues_rad2_s2, frequencies_hz
from bha_ros.model.newmark import HHTCoefficients, HHTIntegrator, ModalRunner
from bha_ros.model.planar import BeamSpec, PlanarStructure
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, END_EFFECTOR_NAMES
from bha_ros.snapshot import ArmSnapshot

# Joints of the arm: the clamped base and the two section plates.
BASE, PLATE_1, PLATE_2 = 0, 1, 2
# Components of a tip wrench (Fx, Fy, Fz, Mx, My, Mz) this planar, inextensible model can take.
_IN_PLANE = (0, 4)
_PRESSURE_CACHE_SIZE = 8
# State bounds (see the module docstring)
MAX_SLOPE = 20.0           # dw/dz, -
MAX_DISPLACEMENT_ARM_LENGTHS = 5.0
MAX_NODE_SPEED_M_S = 50.0


@dataclass(frozen=True)
class PaperParameters:
    """Everything the paper model needs, in SI units (Table 1 of the paper plus assumptions).

    Attributes:
        youngs_modulus_pa: E of the equivalent pipe, Pa.
        second_moment_m4: I of the equivalent pipe, m^4.
        mean_radius_m: R, m; the pressure acts on pi R^2.
        mass_per_length_kg_m: mass per length of one bellows, kg/m.
        bellows_length_m: L of one bellows, m.
        flow_area_m2: A_f, m^2.
        fluid_density_kg_m3: rho_f, kg/m^3.
        pressures_pa: (6,) gauge pressure per bellows, Pa (BELLOWS_NAMES order).
        flow_velocities_m_s: (6,) flow velocity per bellows, m/s.
        plate_forces_n: (2,) transverse force (+x) on section 1's and section 2's plate, N.
        elements_per_bellows: FE elements per bellows.
        mass_matrix: "lumped" (the paper's) or "consistent".
        dt_s: time step, s.
        rho_inf: HHT spectral radius at infinity (1 = Newmark average acceleration).
        rayleigh_mass_1_s, rayleigh_stiffness_s: Rayleigh damping C = a M + b K.
    """

    youngs_modulus_pa: float
    second_moment_m4: float
    mean_radius_m: float
    mass_per_length_kg_m: float
    bellows_length_m: float
    flow_area_m2: float
    fluid_density_kg_m3: float
    pressures_pa: np.ndarray
    flow_velocities_m_s: np.ndarray
    plate_forces_n: np.ndarray
    elements_per_bellows: int = 9
    mass_matrix: str = "lumped"
    dt_s: float = 1e-3
    rho_inf: float = 1.0
    rayleigh_mass_1_s: float = 0.0
    rayleigh_stiffness_s: float = 0.0

    @property
    def bending_stiffness_nm2(self) -> float:
        return self.youngs_modulus_pa * self.second_moment_m4

    def axial_forces_n(self, pressures_pa: np.ndarray) -> np.ndarray:
        """(6,) axial force per bellows, N (> 0 tension), for these pressures and the flows."""
        return axial_force_n(pressures_pa, self.flow_velocities_m_s, self.mean_radius_m,
                             self.fluid_density_kg_m3, self.flow_area_m2)


def axial_force_n(pressure_pa, flow_velocity_m_s, mean_radius_m: float, fluid_density_kg_m3: float,
                  flow_area_m2: float):
    """The paper's axial term p pi R^2 - rho_f A_f V^2, N (arrays broadcast)."""
    return (np.asarray(pressure_pa) * math.pi * mean_radius_m**2
            - fluid_density_kg_m3 * flow_area_m2 * np.asarray(flow_velocity_m_s) ** 2)


def build_arm_structure(params: PaperParameters) -> PlanarStructure:
    """Base clamped, three bellows base -> plate 1, three bellows plate 1 -> plate 2."""
    length = params.bellows_length_m
    beams = [BeamSpec(start, end, params.elements_per_bellows, params.bending_stiffness_nm2,
                      params.mass_per_length_kg_m)
             for start, end in [(BASE, PLATE_1)] * 3 + [(PLATE_1, PLATE_2)] * 3]
    return PlanarStructure([0.0, length, 2.0 * length], beams,
                           fixed=[(BASE, "w"), (BASE, "theta")], mass_matrix=params.mass_matrix)


class _PressureState:
    """Matrices and integrator for one set of pressures (cached, so held pressures reuse them)."""

    def __init__(self, model: PaperModel, pressures_pa: np.ndarray) -> None:
        p = model.params
        self.axial_forces_n = p.axial_forces_n(pressures_pa)
        self.stiffness = model.structure.stiffness(self.axial_forces_n)
        mass = model.structure.mass
        damping = None
        if p.rayleigh_mass_1_s or p.rayleigh_stiffness_s:
            damping = p.rayleigh_mass_1_s * mass + p.rayleigh_stiffness_s * self.stiffness
        self.integrator = HHTIntegrator(mass, damping, self.stiffness, p.dt_s, p.rho_inf)
        self._runner: ModalRunner | None = None

    def runner(self, model: PaperModel) -> ModalRunner:
        if self._runner is None:
            p = model.params
            self._runner = ModalRunner(model.structure.mass, self.stiffness, p.rayleigh_mass_1_s,
                                       p.rayleigh_stiffness_s, p.dt_s, p.rho_inf)
        return self._runner


@dataclass
class TipTrace:
    """Tip (section 2 plate centre) position after each step of `PaperModel.run_constant`.

    Attributes:
        time_s: (steps,) time after each step, s.
        tip_position_m: (steps, 3) x, y, z, m, base frame.
    """

    time_s: np.ndarray
    tip_position_m: np.ndarray


class PaperModel:
    """The paper model as an `ArmModel` (see interface.py), plus a fast constant-input run.

    Args:
        params: the model's parameters.
    """

    bellows_names: tuple[str, ...] = BELLOWS_NAMES
    # Any gauge pressure only stiffens this linear model: every value >= 0 is a valid input.
    pressure_range_pa: tuple[float, float] = (0.0, math.inf)

    def __init__(self, params: PaperParameters) -> None:
        self.params = params
        self.dt_s = params.dt_s
        self.structure = build_arm_structure(params)
        s = self.structure
        self._tip_w, self._tip_theta = s.dof(PLATE_2, "w"), s.dof(PLATE_2, "theta")
        # Gather indices into [u, 0] (a fixed DOF reads the appended zero) of every bellows'
        # node w and of the plates' w and slope, for snapshots.
        reduced = np.full(s.n_full, s.ndof)
        reduced[s.free] = np.arange(s.ndof)
        self._node_w = np.stack([reduced[2 * nodes] for nodes in s.beam_nodes])
        self._node_z = np.stack([s.node_z_m[nodes] for nodes in s.beam_nodes])
        self._plate_w = reduced[[2 * PLATE_1, 2 * PLATE_2]]
        self._plate_theta = reduced[[2 * PLATE_1 + 1, 2 * PLATE_2 + 1]]
        self._plate_z = s.joint_z_m[[PLATE_1, PLATE_2]]
        self._lengths = np.full(len(BELLOWS_NAMES), params.bellows_length_m)
        self._node_template = np.zeros(self._node_w.shape + (3,))
        self._node_template[..., 2] = self._node_z
        self._plate_template = np.zeros((2, 7))
        self._plate_template[:, 2] = self._plate_z
        self._flow_list = [float(v) for v in params.flow_velocities_m_s]
        self._u0 = np.zeros(s.ndof + 1)
        self._w_dofs = np.flatnonzero(s.free % 2 == 0)
        self._theta_dofs = np.flatnonzero(s.free % 2 == 1)
        self._max_w_m = MAX_DISPLACEMENT_ARM_LENGTHS * 2.0 * params.bellows_length_m
        self._configured_load = s.load_vector({PLATE_1: (params.plate_forces_n[0], 0.0),
                                              PLATE_2: (params.plate_forces_n[1], 0.0)})
        self._cache: OrderedDict[bytes, _PressureState] = OrderedDict()
        self.compiled = paper_kernel.AVAILABLE  # False: every step by HHTIntegrator (numpy)
        self._perm, self._mats, self._scheme = self._compiled_matrices()
        self._mats_fields, self._scheme_fields = tuple(self._mats), tuple(self._scheme)  # see paper_kernel.advance
        self._flow_force_list = self._mats.flow_force.tolist()  # for snapshots
        position = np.argsort(self._perm)  # of each DOF in the compiled order
        self._record_dofs = position[[self._tip_w, self._tip_theta]]
        self._configured_load_permuted = self._configured_load[self._perm]
        self._no_record = np.empty((0, 2))
        self.reset()

    def _compiled_matrices(self):
        """DOF order by height along the arm, the banded matrices and the scheme of
        paper_kernel.advance."""
        s, p = self.structure, self.params
        full = s.free
        order = np.lexsort((full % 2, full // 2, s.node_z_m[full // 2]))  # z, then node, then w/theta
        perm = np.ix_(order, order)
        mass, bending = s.mass[perm], s.bending_stiffness[perm]
        geometric = [g[perm] for g in s.unit_geometric]
        half = banded.half_bandwidth(mass, bending, *geometric)
        stacked = np.stack([banded.to_band(g, half) for g in geometric])  # (6, n, width)
        beams, rows, cols = np.nonzero(stacked)
        c = HHTCoefficients.from_spectral_radius(p.rho_inf)
        scheme = paper_kernel.PaperScheme(
            dt=float(p.dt_s), alpha=c.alpha, beta=c.beta, gamma=c.gamma,
            rayleigh_mass=float(p.rayleigh_mass_1_s), rayleigh_stiffness=float(p.rayleigh_stiffness_s),
            max_slope=MAX_SLOPE, max_displacement=self._max_w_m, max_speed=MAX_NODE_SPEED_M_S)
        coef_m, coef_k = paper_kernel.effective_coefficients(scheme)
        mats = paper_kernel.PaperMatrices(
            half=half, mass=banded.to_band(mass, half), bending=banded.to_band(bending, half),
            mass_diagonals=paper_kernel.by_diagonals(mass, half),
            bending_diagonals=paper_kernel.by_diagonals(bending, half),
            effective_base=paper_kernel.lower_by_columns(coef_m * mass + coef_k * bending, half),
            **paper_kernel.split_geometric(geometric, half),
            geo_rows=rows, geo_cols=cols, geo_beams=beams, geo_values=stacked[beams, rows, cols],
            pressure_area=math.pi * p.mean_radius_m**2,
            flow_force=p.fluid_density_kg_m3 * p.flow_area_m2 * np.asarray(p.flow_velocities_m_s, float) ** 2,
            is_slope=(full[order] % 2 == 1))
        return order, mats, scheme

    # ---- inputs -------------------------------------------------------------------------
    def _pressures(self, pressures_pa: np.ndarray | None) -> np.ndarray:
        """The given pressures checked, as a new array (the model keeps it as its state), or
        the configured ones if None."""
        if pressures_pa is None:
            return self.params.pressures_pa
        _refuse_end_effector(np.shape(pressures_pa)[-1:])
        return health.check_pressures(pressures_pa, copy=True)

    def _state_for(self, pressures_pa: np.ndarray) -> _PressureState:
        key = pressures_pa.tobytes()
        state = self._cache.get(key)
        if state is None:
            state = _PressureState(self, pressures_pa)
            self._cache[key] = state
            if len(self._cache) > _PRESSURE_CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return state

    def load(self, tip_wrench: np.ndarray | None) -> np.ndarray:
        """Free-DOF load vector: the configured plate forces plus an in-plane tip wrench.

        Raises:
            BhaError: the wrench is not 6 finite values, is above the limits of
                bha_ros.model.health, or has a non-zero component the planar, inextensible
                model cannot take (Fy, Fz, Mx, Mz).
        """
        if tip_wrench is None:
            return self._configured_load
        w = health.check_tip_wrench(tip_wrench)
        outside = [name for i, name in enumerate(("Fx", "Fy", "Fz", "Mx", "My", "Mz"))
                   if i not in _IN_PLANE and w[i] != 0.0]
        if outside:
            raise BhaError(f"the paper model is planar (x-z) and inextensible: it takes only Fx and My "
                           f"at the tip; {', '.join(outside)} must be 0, got {w.tolist()}")
        if not (w[0] or w[4]):
            return self._configured_load
        f = self._configured_load.copy()
        f[self._tip_w] += w[0]
        f[self._tip_theta] += w[4]
        return f

    # ---- ArmModel -----------------------------------------------------------------------
    def check_tip_wrench(self, tip_wrench: np.ndarray) -> None:
        """Raise BhaError unless the wrench is in-plane (Fx, My); see `load`."""
        self.load(tip_wrench)

    def static(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """Linear equilibrium K u = f under these pressures, the plate forces and the wrench.

        Raises:
            BhaError: bad input, or the arm is unstable here (K not positive definite:
                flow softening beats bending and pressure stiffness).
            NumericalFault: the equilibrium lies outside the model's bounds.
        """
        p = self._pressures(pressures_pa)
        u = self._static_displacement(self._state_for(p), self.load(tip_wrench))
        zeros = np.zeros_like(u)
        self._check_state("static solve", u, zeros)
        return self._make_snapshot(0.0, p, u, zeros, self._extra(p))

    def _static_displacement(self, state: _PressureState, f: np.ndarray) -> np.ndarray:
        try:
            factor = scipy.linalg.cho_factor(state.stiffness, check_finite=False)
        except np.linalg.LinAlgError:
            raise BhaError("no stable equilibrium: at these pressures and flow velocities the axial "
                           "compression from the flow exceeds the arm's stiffness (raise the pressures "
                           "or lower the flow velocities)") from None
        return scipy.linalg.cho_solve(factor, f, check_finite=False)

    def modes(self, count: int, pressures_pa: np.ndarray | None = None) -> np.ndarray:
        """Lowest `count` natural frequencies, Hz (configured pressures if None).

        Raises:
            BhaError: count out of range, or a mode is unstable (omega^2 <= 0).
        """
        if not 1 <= count <= self.structure.ndof:
            raise BhaError(f"mode count must be between 1 and {self.structure.ndof} (the model's "
                           f"degrees of freedom), got {count}")
        state = self._state_for(self._pressures(pressures_pa))
        lam = self.eigenvalues(count, pressures_pa)
        if lam[0] <= 0.0:
            raise BhaError(f"the arm is unstable at these pressures and flow velocities (lowest "
                           f"omega^2 = {lam[0]:.4g} rad^2/s^2 <= 0; axial forces "
                           f"{[round(v, 4) for v in state.axial_forces_n]} N)")
        return frequencies_hz(lam)

    def eigenvalues(self, count: int, pressures_pa: np.ndarray | None = None) -> np.ndarray:
        """Lowest `count` omega^2, rad^2/s^2 (may be <= 0 where the arm is unstable)."""
        state = self._state_for(self._pressures(pressures_pa))
        return eigenvalues_rad2_s2(state.stiffness, self.structure.mass, count)

    def reset(self, pressures_pa: np.ndarray | None = None) -> ArmSnapshot:
        """Back to t = 0 at rest: undeformed with the configured pressures (None), or the
        static equilibrium under the given pressures and the configured plate forces."""
        self._time_s = 0.0
        self._steps = 0
        self._p = self._pressures(pressures_pa)
        n = self.structure.ndof
        if pressures_pa is None:
            self._u = np.zeros(n)
        else:
            self._u = self._static_displacement(self._state_for(self._p), self._configured_load)
        self._v = np.zeros(n)
        self._a: np.ndarray | None = None  # set from the equation of motion at the first step
        self._f = self._configured_load
        return self.snapshot()

    def step(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """One HHT step of `dt_s`; the matrices follow the pressures (cached per pressure set).

        Raises:
            BhaError: bad input. NumericalFault: the new state is outside the model's
                bounds (the model keeps the previous state).
        """
        p = self._pressures(pressures_pa)
        f = self.load(tip_wrench)
        if self.compiled:
            self._advance_compiled(p[None, :], f)
        else:
            self._step_numpy(p, f)
        return self.snapshot()

    def advance(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """len(pressures_pa) steps, step k with the pressures pressures_pa[k] (Pa, (steps, 6))
        and the same wrench; the snapshot after the last. The same steps as calling `step`
        once per row, in one compiled call (the simulator node's path: its valve model
        changes the pressures every step).

        Raises:
            BhaError: bad input (nothing is integrated). NumericalFault: a step's state is
                outside the model's bounds (the model keeps the state before that step).
        """
        _refuse_end_effector(np.shape(pressures_pa)[-1:])
        p = health.check_pressure_block(pressures_pa)
        f = self.load(tip_wrench)
        if self.compiled:
            self._advance_compiled(p, f)
        else:
            for row in p:
                self._step_numpy(row, f)
        return self.snapshot()

    def run(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> Trajectory:
        """As `advance`, recording the tip after every step (the bellows lengths are
        constant: this model is inextensible)."""
        _refuse_end_effector(np.shape(pressures_pa)[-1:])
        p = health.check_pressure_block(pressures_pa)
        f = self.load(tip_wrench)
        steps = len(p)
        time0 = self._time_s
        record = np.empty((steps, 2))  # tip w, tip slope
        if self.compiled:
            self._advance_compiled(p, f, record)
        else:
            for k, row in enumerate(p):
                self._step_numpy(row, f)
                record[k] = self._u[[self._tip_w, self._tip_theta]]
        tip = np.zeros((steps, 3))
        tip[:, 0] = record[:, 0]
        tip[:, 2] = self._plate_z[-1]
        angle = np.arctan(record[:, 1])  # rotation about +y turning +z towards +x
        c, s = np.cos(angle), np.sin(angle)
        rot = np.zeros((steps, 3, 3))
        rot[:, 0, 0], rot[:, 0, 2], rot[:, 1, 1], rot[:, 2, 0], rot[:, 2, 2] = c, s, 1.0, -s, c
        return Trajectory(time_s=time0 + self.dt_s * np.arange(1, steps + 1), pressures_pa=p,
                          tip_position_m=tip, tip_rotation=rot,
                          bellows_lengths_m=np.tile(self._lengths, (steps, 1)))

    def _load_in_kernel_order(self, f: np.ndarray) -> np.ndarray:
        if f is self._configured_load:  # the usual load: permuted once
            return self._configured_load_permuted
        return f[self._perm]

    def _advance_compiled(self, pressures: np.ndarray, f: np.ndarray, record: np.ndarray | None = None) -> None:
        perm = self._perm  # the state in the kernel's DOF order
        start = self._a is None
        u, v = self._u[perm], self._v[perm]
        a = u.copy() if self._a is None else self._a[perm]  # start: solved from the equation of motion
        f_new = self._load_in_kernel_order(f)
        f_old = f_new if start else self._load_in_kernel_order(self._f)
        done = paper_kernel.advance(u, v, a, f_old, f_new, pressures, self._mats_fields, self._scheme_fields, start,
                                    self._no_record if record is None else record, self._record_dofs)
        if done == -1:
            raise health.NumericalFault(f"time step at t = {self._time_s + self.dt_s:.4f} s: the HHT "
                                        "effective matrix is singular at these pressures")
        if done > 0:
            if self._a is None:
                self._a = np.empty_like(a)
            self._u[perm], self._v[perm], self._a[perm] = u, v, a
            self._f, self._p = f, pressures[done - 1].copy()
            self._steps += done
            self._time_s = self._steps * self.dt_s
        if done < len(pressures):
            # the same step by the numpy path raises, naming the bound (should round-off
            # put it just inside, the step is taken and the block goes on)
            self._step_numpy(pressures[done], f)
            if record is not None:
                record[done] = self._u[[self._tip_w, self._tip_theta]]
            if done + 1 < len(pressures):
                self._advance_compiled(pressures[done + 1:], f, None if record is None else record[done + 1:])

    def _step_numpy(self, p: np.ndarray, f: np.ndarray) -> None:
        """One step by HHTIntegrator (dense, numpy)."""
        integ = self._state_for(p).integrator
        a0, f0 = self._a, self._f
        if a0 is None:
            a0 = integ.initial_acceleration(self._u, self._v, f)
            f0 = f
        u, v, a = integ.step(self._u, self._v, a0, f0, f)
        self._check_state(f"time step at t = {self._time_s + self.dt_s:.4f} s", u, v)
        self._u, self._v, self._a = u, v, a
        self._f, self._p = f, p
        self._steps += 1
        self._time_s = self._steps * self.dt_s

    def _check_state(self, what: str, u: np.ndarray, v: np.ndarray) -> None:
        """Raise health.NumericalFault unless u, v are finite and within the bounds."""
        health.check_finite(what, displacements=u, velocities=v)
        health.check_bound(what, "largest slope dw/dz", float(np.abs(u[self._theta_dofs]).max()),
                           0.0, MAX_SLOPE, "")
        health.check_bound(what, "largest transverse displacement", float(np.abs(u[self._w_dofs]).max()),
                           0.0, self._max_w_m, "m")
        health.check_bound(what, "largest node speed", float(np.abs(v[self._w_dofs]).max()),
                           0.0, MAX_NODE_SPEED_M_S, "m/s")

    def snapshot(self) -> ArmSnapshot:
        return self._make_snapshot(self._time_s, self._p, self._u, self._v, self._extra(self._p))

    def _extra(self, pressures_pa: np.ndarray) -> dict:
        p = self.params
        area = self._mats.pressure_area  # axial forces as PaperParameters.axial_forces_n
        axial = [area * value - flow for value, flow in zip(pressures_pa.tolist(), self._flow_force_list)]
        return {"axial_forces_n": axial, "flow_velocities_m_s": list(self._flow_list),
                "elements_per_bellows": p.elements_per_bellows, "mass_matrix": p.mass_matrix}

    # ---- beyond the protocol ------------------------------------------------------------
    def run_constant(self, steps: int, pressures_pa: np.ndarray | None = None,
                     tip_wrench: np.ndarray | None = None) -> TipTrace:
        """`steps` steps with constant pressures and wrench, computed in modal coordinates.

        The same HHT steps as calling `step` `steps` times (equal to round-off), at a small
        fraction of the cost; only the tip is recorded at every step. The model's state then
        is the state after the last step.
        """
        if steps < 1:
            raise BhaError(f"steps must be >= 1, got {steps}")
        p = self._pressures(pressures_pa)
        f = self.load(tip_wrench)
        state = self._state_for(p)
        head: list[ArmSnapshot] = []
        if self._a is not None and state.integrator.c.alpha and not np.array_equal(f, self._f):
            # HHT weights the previous step's load: take that one step the ordinary way.
            head.append(self.step(p, tip_wrench))
        if self._a is None:
            self._a = state.integrator.initial_acceleration(self._u, self._v, f)
        remaining = steps - len(head)
        rows = np.zeros((1, self.structure.ndof))
        rows[0, self._tip_w] = 1.0
        run = state.runner(self).run(self._u, self._v, self._a, f, remaining, rows)
        what = f"constant-input run to t = {(self._steps + remaining) * self.dt_s:.4f} s"
        health.check_finite(what, tip_displacements=run.outputs)
        health.check_bound(what, "largest tip displacement", float(np.abs(run.outputs).max()), 0.0,
                           self._max_w_m, "m")
        self._check_state(what, run.u, run.v)
        self._u, self._v, self._a, self._f, self._p = run.u, run.v, run.a, f, p
        time_s = (self._steps + 1 + np.arange(remaining)) * self.dt_s
        self._steps += remaining
        self._time_s = self._steps * self.dt_s
        tip = np.zeros((remaining, 3))
        tip[:, 0] = run.outputs[:, 0]
        tip[:, 2] = self._plate_z[-1]
        if head:
            time_s = np.concatenate([[head[0].time_s], time_s])
            tip = np.vstack([head[0].tip_position_m, tip])
        return TipTrace(time_s=time_s, tip_position_m=tip)

    def _make_snapshot(self, time_s: float, p: np.ndarray, u: np.ndarray, v: np.ndarray,
                       extra: dict) -> ArmSnapshot:
        u0 = self._u0
        u0[:-1] = u  # the appended zero: what a fixed DOF reads
        nodes = self._node_template.copy()
        nodes[..., 0] = u0[self._node_w]
        plates = self._plate_template.copy()  # x, z set; y and the quaternion's x, z are 0
        velocity = np.zeros(6)
        velocity[0] = v[self._tip_w]
        for k in range(2):
            slope = float(u0[self._plate_theta[k]])
            half = 0.5 * math.atan(slope)  # planar rotation about +y by the tangent's angle from +z
            plates[k, 0] = u0[self._plate_w[k]]
            plates[k, 4] = math.sin(half)
            plates[k, 6] = math.cos(half)
        velocity[4] = v[self._tip_theta] / (1.0 + slope * slope)
        return ArmSnapshot(time_s=float(time_s), pressures_pa=p.copy(), node_positions_m=list(nodes),
                           bellows_lengths_m=self._lengths.copy(), plate_poses=plates,
                           tip_velocity=velocity, extra=extra)


def __getattr__(name: str):
    """`from_config` lives in bha_ros.model.paper_config; model/cli.py still looks it up
    here (imported on first use: paper_config imports this module)."""
    if name == "from_config":
        from bha_ros.model.paper_config import from_config
        return from_config
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _refuse_end_effector(last_axis: tuple[int, ...]) -> None:
    """The paper model keeps the seed's two bending sections: eight channel pressures (with
    the rotation and the gripper) are refused, naming why."""
    if last_axis == (len(CHANNEL_NAMES),):
        raise BhaError(f"the paper model has only its two bending sections: give the {len(BELLOWS_NAMES)} bellows "
                       f"pressures ({', '.join(BELLOWS_NAMES)}); the {' and '.join(END_EFFECTOR_NAMES)} channels "
                       "are the full model's (config/arm.yaml)")
