"""The `full` arm model: 3-D, pressure-driven, geometrically nonlinear (see docs/model.md).

Pressure acts on each bellows through an active (rest-length) strain from its elongation
law and through the seed paper's stiffening tension; statics by safeguarded Newton with
adaptive load stepping, warm-started from the last equilibrium; dynamics by HHT-alpha, one step per dt_s or
error-controlled substeps (params.integrator).
Frames: base frame with z along the undeformed arm; outputs are in the base frame.

State bounds (a step or static solve beyond them raises health.NumericalFault and keeps the
last good state): finite positions, rotations and velocities; every element's axial strain
(Hermite arc length over its unpressurised length, minus 1) within [-0.8, 3] (a bellows at a
fifth or four times its length is folded or torn; the pressure box reaches about 1.0, an
instant full step about 1.5); every element's end tangents turning by at most 2 rad against
each other (115 deg: beyond that the mesh no longer resolves the shape; an instant full
step reaches about 0.9 rad at 6 elements per bellows); node speeds up to 50 m/s (that
step peaks near 7 m/s).

The end effector (bha_ros.model.end_effector): pressures are the six bellows' or all eight
channels' (bha_ros.names.CHANNEL_NAMES; with six, rotation and gripper hold 0 Pa). Its lag
laws step with the bellows; the last plate carries its bodies and payload at the current
joint angle (mass, first moment, inertia), updated whenever the angle has moved by
BODY_ANGLE_STEP_RAD since the last update (so that a settled joint keeps the compiled run
going). The joint's motion relative to the plate is prescribed: its reaction (the inertia
torque and the centripetal force of the turning centre of mass) is neglected.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NoReturn

import numpy as np
import scipy.linalg as sla

from bha_ros.errors import BhaError
from bha_ros.model import end_effector as ee
from bha_ros.model import health
from bha_ros.model.full import adaptive, kernel
from bha_ros.model.full.corotational import ElementMaterial, element_backbone
from bha_ros.model.full.dynamics import (
    NO_TANGENT,
    AxialLaw,
    DynamicState,
    StepLoads,
    StepSettings,
    safeguarded_step,
    step_and_snapshot,
    step_at_pressures,
    step_settings,
)
from bha_ros.model.full.kernel import Outcome
from bha_ros.model.full.kinematics import Arc, fit_arc
from bha_ros.model.full.newton import ConvergenceError, NewtonOptions, Tangent, on_pair, solve
from bha_ros.model.full.params import FullParams
from bha_ros.model.full.rotations import exp_so3, matrix_to_quaternion, quaternion_to_rotvec
from bha_ros.model.full.topology import arm_structure
from bha_ros.model.interface import Trajectory
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.snapshot import ArmSnapshot

_MIN_LOAD_STEP = 1.0 / 256.0
_MAX_SUBSTEPS = 8
# adaptive integrator: shortest substep (of dt_s; a step needing shorter ones goes the
# safeguarded way)
_MIN_SUBSTEP = 1.0 / 64.0
_BACKBONE_SAMPLES = 4  # points per element for the arc fit
# State bounds (see the module docstring)
STRAIN_RANGE = (-0.8, 3.0)
MAX_ELEMENT_TURN_RAD = 2.0
MAX_NODE_SPEED_M_S = 50.0
# The last plate's mass distribution follows the joint angle in steps of at most this: the
# centre of mass then lags by at most 1e-4 of its distance from the axis (1 um at 1 cm).
BODY_ANGLE_STEP_RAD = 1e-4
# kernel.within_bounds' Python original, for extremes a kernel returned to Python (the same
# check the kernels run compiled, without a call into numba per step)
_within_bounds = getattr(kernel.within_bounds, "py_func", kernel.within_bounds)


@dataclass
class _Equilibrium:
    """The last static equilibrium, where the next static solve starts from."""

    x: np.ndarray        # node positions
    q: np.ndarray        # node rotations
    p: np.ndarray        # (6,) pressures, Pa
    w: np.ndarray        # (6,) tip wrench (N, N m)
    g: float             # fraction of gravity applied (1 once solved)
    tangent: Tangent
    fresh: bool          # the tangent is exact at (x, q), not carried over from a nearby solve
    iterations: int      # Newton iterations it took
    body: tuple[float, float]  # the end effector's joint angle (rad) and payload (kg) it carries


@dataclass
class _CompiledArgs:
    """What FullArmModel passes to dynamics.step_and_snapshot and step_at_pressures besides
    the state: the structure's, settings' and axial law's fields as plain tuples (converted once), the
    element constants' arrays (overwritten at each step's pressures) and the external
    loads' array (the tip wrench written in per step)."""

    inertia: tuple
    mesh: tuple
    material: tuple
    settings: tuple
    law: tuple
    external: np.ndarray
    shown: tuple  # what step_and_snapshot's snapshot needs: (l0, bellows_elements, plates)

    @classmethod
    def build(cls, model: FullArmModel) -> _CompiledArgs:
        st = model.structure
        n_el = len(model._l0)
        return cls(inertia=tuple(st.kernel_inertia), mesh=tuple(st.kernel_mesh),
                   material=(model._l0, model._ei, model._gj, np.empty(n_el), np.empty(n_el), np.empty(n_el)),
                   settings=tuple(model._settings(model.dt_s)), law=tuple(model._law),
                   external=np.zeros(st.ndof), shown=(model._l0, model.layout.bellows_elements, model._plates))


class FullArmModel:
    """The arm as FE model; implements bha_ros.model.interface.ArmModel.

    Beyond the protocol: `tip_jacobian(pressures)` (d tip / d pressure, m/Pa),
    `params` (the FullParams it was built from; build a variant with
    `FullArmModel(params.scaled(...))`), the end effector (`end_effector`: its
    EndEffectorParams; `end_effector_state`; `set_payload`).

    Pressures: every method takes the six bellows pressures or all eight channels (order
    bha_ros.names.CHANNEL_NAMES: bellows, rotation, gripper; with six, the rotation and the
    gripper channels hold 0 Pa). Statics put the end effector at its laws' steady state,
    dynamics step its lags.
    """

    bellows_names: tuple[str, ...] = BELLOWS_NAMES
    channel_names: tuple[str, ...] = CHANNEL_NAMES  # the pressures it takes: the bellows' or all these

    def __init__(self, params: FullParams, gravity: bool = True) -> None:
        self.params = params
        self.pressure_range_pa = (0.0, float(params.max_pressure_pa))  # what health.check_pressures takes
        self.dt_s = params.dt_s
        self.structure, self.layout = arm_structure(params)
        world_g = np.array([0.0, 0.0, -params.gravity_m_s2 if gravity else 0.0])
        self.gravity_base = exp_so3(np.array(params.base_rotation_vector_rad)).T @ world_g
        n_e = params.elements_per_bellows
        section_of = self.layout.element_bellows // 3
        self._l0 = np.array(params.section_lengths_m)[section_of] / n_e
        flow_tension = params.air_density_kg_m3 * params.flow_area_m2 * np.asarray(params.flow_velocity_m_s) ** 2
        self._no_speed = np.zeros(0)  # a static state has no velocities to check
        n_el = len(self.layout.element_bellows)
        self._ei = np.full(n_el, params.bending_stiffness_nm2)
        self._gj = np.full(n_el, params.torsional_stiffness_nm2)
        self._law = AxialLaw(
            ea0=params.axial_stiffness_n_m * np.repeat(np.asarray(params.section_lengths_m, dtype=float), 3),
            effective_area=float(params.effective_area_m2),
            stiffening_strain=float(params.axial_stiffening_strain or 0.0),
            stiffening_area=float(params.stiffening_area_m2),
            flow_tension=np.asarray(flow_tension, dtype=float) * np.ones(6),
            element_bellows=np.asarray(self.layout.element_bellows))
        self._bounds = (*STRAIN_RANGE, MAX_ELEMENT_TURN_RAD, MAX_NODE_SPEED_M_S)  # as kernel.within_bounds takes them
        self._tip = int(self.layout.plate_masters[-1])
        self.end_effector = params.end_effector
        rest = ee.at_rest(self.end_effector)
        load = ee.tip_load(self.end_effector, rest.angle_rad)
        st = self.structure
        # the last plate without the end effector (arm_structure adds it at rest)
        self._bare_tip = (float(st.mass[self._tip]) - load.mass_kg, st.first_moment[self._tip] - load.first_moment_kg_m,
                          st.inertia[self._tip] - load.inertia_kg_m2)
        self._body = (rest.angle_rad, 0.0)  # (joint angle rad, payload kg) the structure carries now
        self._payload_kg = 0.0
        self._stall_width_m: float | None = None
        self._ee = rest                        # the dynamic state's end effector
        self._dyn_pe = np.zeros(2)             # its channels' pressures, Pa
        self._dyn_body_angle = rest.angle_rad  # the joint angle of the dynamic state's mass distribution
        self._plates = self.layout.plate_masters[1:]  # the end plates a snapshot shows
        self._tip_dof = 6 * int(self.structure.dof_of_master[self._tip])
        weight = float(self.structure.mass.sum()) * params.gravity_m_s2
        self._force_scale = max(1.0, weight, params.max_pressure_pa * params.effective_area_m2)
        self._options = NewtonOptions(max_translation_m=0.25 * sum(params.section_lengths_m))
        # time steps: a residual of 1e-6 of the largest pressure force (0.5 mN, a position
        # error of about 10 um in the softest mode) is plenty
        self._dyn_options = NewtonOptions(max_translation_m=0.25 * sum(params.section_lengths_m),
                                          force_tolerance=1e-6)
        x, q = self.structure.reference()
        zero = np.zeros(self.structure.ndof)
        k = self._evaluate(np.zeros(6), np.zeros(6), 0.0)(x, q, True)[2]
        # last static equilibrium: loads (p, w, gravity factor g), and the tangent used last
        self._eq = _Equilibrium(x, q, np.zeros(6), np.zeros(6), 0.0, Tangent(k), fresh=True, iterations=0,
                                body=self._body)
        self._time = 0.0
        self._dyn = DynamicState(x, q, zero.copy(), zero.copy(), zero.copy(), self.structure.to_band(k))
        self._k_before = NO_TANGENT  # the tangent of the state one step before _dyn (kernel.hht_step)
        self._adaptive = params.integrator == "adaptive"
        self._control = adaptive.ErrorControl(tolerance=params.error_tolerance_m, min_fraction=_MIN_SUBSTEP,
                                              growth=adaptive.GROWTH)
        self._h_prev = self._h_next = 0.0  # adaptive: the last substep's length (of k_before), the next one's, s
        self.substeps = 0  # internal (sub)steps taken since the model was built (for benchmarks)
        self._dyn_p, self._dyn_w = np.zeros(6), np.zeros(6)
        self._compiled_args: _CompiledArgs | None = None  # built on the first compiled step

    # ---- loads ---------------------------------------------------------------------
    def material(self, pressures_pa: np.ndarray) -> ElementMaterial:
        """Element constants at these bellows pressures (Pa, (6,))."""
        n_el = len(self._l0)
        mat = ElementMaterial(l0=self._l0, ei=self._ei, gj=self._gj, ea=np.empty(n_el), eps_rest=np.empty(n_el),
                              n_stiff=np.empty(n_el))
        kernel.material_at(mat, self._law, np.asarray(pressures_pa, dtype=float))  # the axial law
        return mat

    def _evaluate(self, p: np.ndarray, wrench: np.ndarray, g_scale: float):
        """Static residual closure: (x, q, tangent) -> (energy or None, residual, tangent)."""
        mat = self.material(p)
        g_vec = g_scale * self.gravity_base
        conservative = not np.any(wrench[3:])
        ext = np.zeros(self.structure.ndof)
        ext[self._tip_dof:self._tip_dof + 6] = wrench
        st = self.structure

        def evaluate(x, q, tangent):
            e_int, f_int, k = st.internal(x, q, mat, tangent)
            e_g, f_g, k_g = st.gravity(x, q, g_vec)
            r = f_int - f_g - ext
            if k is not None:
                k = k + k_g
            energy = e_int + e_g - float(wrench[:3] @ x[self._tip]) if conservative else None
            return energy, r, k

        return evaluate

    # ---- statics -------------------------------------------------------------------
    def static(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """Equilibrium at these pressures (Pa, (6,) bellows or (8,) channels, see the class)
        plus gravity, the end effector at its laws' steady state with the payload, and an
        optional tip wrench (6,: force N, moment N m, base frame, applied at the last
        plate's centre). Warm-started from the previous equilibrium.

        Raises:
            BhaError: a pressure or wrench value is not allowed.
            ConvergenceError: no equilibrium found (names the pressures).
            NumericalFault: the equilibrium lies outside the model's bounds.
        """
        p, pe = health.check_channels(pressures_pa, self.params.max_pressure_pa)
        w = self._check_wrench(tip_wrench)
        state = self._settled(pe)
        self._equilibrium(p, w, (state.angle_rad, self._payload_kg))
        eq = self._eq
        return self._snapshot(eq.x, eq.q, p, np.zeros(self.structure.ndof), 0.0,
                              {"newton_iterations": eq.iterations, "stable": self._eq_stable()},
                              end=(state, pe))

    # ---- end effector --------------------------------------------------------------
    @property
    def end_effector_state(self) -> ee.EndEffectorState:
        """The dynamic state's end effector (joint angle and rate, gripper opening and rate)."""
        return self._ee

    @property
    def payload_kg(self) -> float:
        """The mass held at the gripper's centre, kg."""
        return self._payload_kg

    @property
    def stall_width_m(self) -> float | None:
        """The width of the object between the fingers (a closing gripper stops there), m."""
        return self._stall_width_m

    def set_payload(self, mass_kg: float, stall_width_m: float | None = None) -> None:
        """Hold `mass_kg` (kg, >= 0) at the gripper's centre and stop a closing gripper at
        `stall_width_m` (m; None: nothing between the fingers), from the next solve or step.
        The simulator's pick-and-place sets the object's width once it is between the
        fingers and its mass once they rest on it; set_payload(0.0) lets go.

        Raises:
            BhaError: a mass not finite or below 0; a stall width outside the gripper's
                range or wider than its present opening (the fingers cannot be around it).
        """
        m = float(mass_kg)
        if not (math.isfinite(m) and m >= 0.0):
            raise BhaError(f"payload mass {m:g} kg not allowed: must be a finite number >= 0")
        width = None
        if stall_width_m is not None:
            width = ee.check_stall_width(self.end_effector, stall_width_m)
            opening = self._ee.gripper_position_m
            if width > opening + 1e-12:
                raise BhaError(f"stall width {width:g} m not allowed: wider than the gripper's present opening "
                               f"{opening:g} m (the fingers cannot be around the object)")
        self._payload_kg, self._stall_width_m = m, width

    def _settled(self, pe: np.ndarray) -> ee.EndEffectorState:
        """The end effector settled at its channels' pressures pe ((2,), Pa)."""
        return ee.at_rest(self.end_effector, float(pe[0]), float(pe[1]), self._stall_width_m)

    def _use_body(self, body: tuple[float, float]) -> None:
        """Put the end effector at joint angle body[0] (rad) with payload body[1] (kg) on
        the last plate of the structure (every solve and step uses the structure's)."""
        if body == self._body:
            return
        load = ee.tip_load(self.end_effector, body[0], body[1])
        mass, first, inertia = self._bare_tip
        self.structure.set_master_body(self._tip, mass + load.mass_kg, first + load.first_moment_kg_m,
                                       inertia + load.inertia_kg_m2)
        self._body = body

    def _body_angle(self, previous_rad: float, angle_rad: float) -> float:
        """The joint angle of the mass distribution after a step that ends at angle_rad,
        from previous_rad before it (see BODY_ANGLE_STEP_RAD)."""
        return previous_rad if abs(angle_rad - previous_rad) < BODY_ANGLE_STEP_RAD else angle_rad

    def _eq_stable(self) -> bool:
        """Whether the last equilibrium is a local energy minimum (the symmetric part of
        its tangent is positive definite); False marks an unstable, physically unreachable
        equilibrium."""
        k = self._eq_stiffness()
        try:
            np.linalg.cholesky(0.5 * (k + k.T))
        except np.linalg.LinAlgError:
            return False
        return True

    def _equilibrium(self, p: np.ndarray, w: np.ndarray, body: tuple[float, float]) -> None:
        """Make self._eq the equilibrium at bellows pressures p, tip wrench w and end
        effector body (joint angle rad, payload kg), by load steps from the last one; the
        structure then carries that body."""
        eq = self._eq
        if np.array_equal(p, eq.p) and np.array_equal(w, eq.w) and eq.g == 1.0 and body == eq.body:
            self._use_body(body)
            return
        p0, w0, g0 = eq.p, eq.w, eq.g
        (a0, m0), (a1, m1) = eq.body, body
        x, q, tangent, fresh = eq.x, eq.q, eq.tangent, eq.fresh
        lam, step, iterations = 0.0, 1.0, 0
        while lam < 1.0:
            trial = min(1.0, lam + step)
            self._use_body(body if trial == 1.0 else (a0 + trial * (a1 - a0), m0 + trial * (m1 - m0)))
            evaluate = self._evaluate(p0 + trial * (p - p0), w0 + trial * (w - w0), g0 + trial * (1.0 - g0))
            try:
                res = solve((x, q), self._update, on_pair(evaluate),
                            self._force_scale, self._describe("static solve", p), self._options,
                            reuse=tangent)
            except ConvergenceError:
                step /= 2.0
                if step < _MIN_LOAD_STEP:
                    raise ConvergenceError(
                        f"{self._describe('static solve', p)}: no equilibrium found even with "
                        f"load steps of {_MIN_LOAD_STEP:g} (stuck at load factor {lam:.4f})") from None
                continue
            (x, q), tangent, fresh = res.state, res.tangent, res.fresh
            iterations += res.iterations
            lam = trial
            step = min(2.0 * step, 1.0)
        self._check_state(lambda: self._describe("static solve", p), x, q, None)
        self._eq = _Equilibrium(x, q, p.copy(), w.copy(), 1.0, tangent, fresh, iterations, body)

    def _eq_stiffness(self) -> np.ndarray:
        """The tangent stiffness exactly at the last equilibrium (recomputed if stale)."""
        eq = self._eq
        if not eq.fresh:
            k = self._evaluate(eq.p, eq.w, eq.g)(eq.x, eq.q, True)[2]
            eq.tangent, eq.fresh = Tangent(k), True
        return eq.tangent.matrix

    def _update(self, z, delta):
        return self.structure.update(z[0], z[1], delta)

    def tip_jacobian(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> np.ndarray:
        """d tip position / d bellows pressure at the equilibrium, (3, 6), m/Pa (pressures
        (6,) or (8,), see the class; the end effector held at its steady state).

        Implicit differentiation of the equilibrium r(q, p) = 0: dq/dp = -K^-1 dr/dp, with
        dr/dp by central differences of the residual (no extra Newton solves).
        """
        p, pe = health.check_channels(pressures_pa, self.params.max_pressure_pa)
        w = self._check_wrench(tip_wrench)
        self._equilibrium(p, w, (self._settled(pe).angle_rad, self._payload_kg))
        x, q, k = self._eq.x, self._eq.q, self._eq_stiffness()
        h = 50.0  # Pa; the residual is near-linear in p, so this is far below its scale
        dr = np.empty((self.structure.ndof, 6))
        for j in range(6):
            dp = np.zeros(6)
            dp[j] = h
            r_plus = self._evaluate(p + dp, w, 1.0)(x, q, False)[1]
            r_minus = self._evaluate(p - dp, w, 1.0)(x, q, False)[1]
            dr[:, j] = (r_plus - r_minus) / (2.0 * h)
        dq = -np.linalg.solve(k, dr)
        return dq[self._tip_dof:self._tip_dof + 3]

    def modes(self, count: int, pressures_pa: np.ndarray | None = None) -> np.ndarray:
        """Lowest `count` natural frequencies (Hz) about the equilibrium at these pressures
        (zero if None), from the symmetric part of the tangent and the mass matrix."""
        if not isinstance(count, int) or not 1 <= count <= self.structure.ndof:
            raise BhaError(f"mode count {count!r} not allowed: must be 1..{self.structure.ndof}")
        p, pe = health.check_channels(np.zeros(6) if pressures_pa is None else pressures_pa,
                                      self.params.max_pressure_pa)
        self._equilibrium(p, np.zeros(6), (self._settled(pe).angle_rad, self._payload_kg))
        k = self._eq_stiffness()
        m = self.structure.mass_matrix(self._eq.x, self._eq.q)
        lam = sla.eigh(0.5 * (k + k.T), m, eigvals_only=True, subset_by_index=[0, count - 1])
        return np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * math.pi)

    # ---- dynamics ------------------------------------------------------------------
    def reset(self, pressures_pa: np.ndarray | None = None) -> ArmSnapshot:
        """Return to rest at t = 0: the static equilibrium (with gravity) at these pressures
        ((6,) or (8,), see the class), zero pressures if None; the end effector settled."""
        p, pe = health.check_channels(np.zeros(6) if pressures_pa is None else pressures_pa,
                                      self.params.max_pressure_pa)
        state = self._settled(pe)
        self._equilibrium(p, np.zeros(6), (state.angle_rad, self._payload_kg))
        eq = self._eq
        r0 = self._evaluate(p, np.zeros(6), 1.0)(eq.x, eq.q, False)[1]
        zero = np.zeros(self.structure.ndof)
        self._k_before = NO_TANGENT
        self._h_prev = self._h_next = 0.0
        self._dyn = DynamicState(eq.x, eq.q, zero.copy(), zero.copy(), r0,
                                 self.structure.to_band(self._eq_stiffness()))
        self._dyn_p, self._dyn_w = p.copy(), np.zeros(6)
        self._ee, self._dyn_pe, self._dyn_body_angle = state, pe, state.angle_rad
        self._time = 0.0
        return self.snapshot()

    def step(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """Advance by dt_s ((6,) or (8,) pressures, see the class); the bellows pressures
        and the wrench ramp linearly over the step from their previous values, the end
        effector's lags step with the channels' pressures held. The `hht` integrator takes one
        step (split into up to 8 substeps where its Newton fails); `adaptive` takes the
        substeps its error control chooses (bha_ros/model/full/adaptive.py; the 8 substeps
        where even the shortest fails).

        Raises:
            ConvergenceError: even the substeps failed (names the time and pressures).
            NumericalFault: the new state is outside the model's bounds (the model keeps
                the previous state, the end effector's too).
        """
        p, pe = health.check_channels(pressures_pa, self.params.max_pressure_pa)
        w = self._check_wrench(tip_wrench)
        before = (self._ee, self._dyn_pe, self._dyn_body_angle)
        self._ee = ee.step(self.end_effector, self._ee, float(pe[0]), float(pe[1]), self.dt_s, self._stall_width_m)
        self._dyn_pe, self._dyn_body_angle = pe, self._body_angle(self._dyn_body_angle, self._ee.angle_rad)
        self._use_body((self._dyn_body_angle, self._payload_kg))
        try:
            return self._step(p, w, self._compiled_tries())
        except Exception:
            self._ee, self._dyn_pe, self._dyn_body_angle = before
            raise

    def _compiled_tries(self) -> tuple[np.ndarray, ...]:
        """The k_before (see kernel.hht_step) of each compiled try of the next step: the
        one extrapolating from the step before, then, since at a sudden change the
        extrapolated tangent can mislead Newton, the state's own (a compiled step costs far
        less than the safeguarded one)."""
        return (NO_TANGENT,) if self._k_before is NO_TANGENT else (self._k_before, NO_TANGENT)

    def _step(self, p: np.ndarray, w: np.ndarray, tries: tuple[np.ndarray, ...]) -> ArmSnapshot:
        """The one way a step of dt_s at checked pressures p and wrench w is taken (`step`
        and `run` call it): compiled with each k_before of tries until one converges, else
        the safeguarded way (substeps); the new state checked, made current, its snapshot.

        Raises:
            ConvergenceError, NumericalFault: as `step` (the state is then unchanged).
        """
        if self.structure.compiled and self._adaptive:
            snap = self._adaptive_step(p, w)
            if snap is not None:
                return snap
        elif self.structure.compiled:
            for k_before in tries:
                snap = self._compiled_step(p, w, k_before)
                if snap is not None:
                    return snap
        state, pieces = self._safeguarded_step(p, w)
        arrays = self._checked_arrays(lambda: self._step_name(p), state.x, state.q, state.v)
        self._commit_step(state, p, w, extrapolate=pieces == 1)
        self._h_prev, self._h_next = self.dt_s, self.dt_s / pieces
        self.substeps += pieces
        return self._snapshot(state.x, state.q, p, state.v, self._time, {}, arcs=False, arrays=arrays)

    def _compiled_step(self, p: np.ndarray, w: np.ndarray, k_before: np.ndarray) -> ArmSnapshot | None:
        """The step as one call of dynamics.step_and_snapshot (step, state extremes and
        snapshot arrays), its first Jacobian extrapolated with k_before (see
        kernel.hht_step); None if its Newton did not converge (the state is then unchanged).

        Raises:
            NumericalFault: the new state is outside the bounds (the state is unchanged).
        """
        args = self._kernel_args()
        args.external[self._tip_dof:self._tip_dof + 6] = w
        ok, *end, extremes, nodes, lengths, poses, rotvec = step_and_snapshot(
            tuple(self._dyn), k_before, args.inertia, args.mesh, args.material, args.law, p, self.gravity_base,
            args.external, args.settings, args.shown)
        state = DynamicState(*end)
        outcome = (Outcome.NOT_CONVERGED if not ok else
                   Outcome.DONE if _within_bounds(extremes, self._bounds) else Outcome.OUT_OF_BOUNDS)
        if not self._settle(outcome, p, (state.x, state.q, state.v), extremes):
            return None
        self._commit_step(state, p, w, extrapolate=True)
        self.substeps += 1
        return self._snapshot(state.x, state.q, p, state.v, self._time, {}, arcs=False, arrays=(nodes, lengths, poses),
                              tip_rotvec=rotvec)

    def _adaptive_step(self, p: np.ndarray, w: np.ndarray) -> ArmSnapshot | None:
        """The step as one call of adaptive.step_and_snapshot (error-controlled substeps,
        the loads ramping from the last step's to p, w; state extremes and snapshot arrays);
        None if it needed a substep shorter than _MIN_SUBSTEP dt_s (the state is then
        unchanged).

        Raises:
            NumericalFault: the new state is outside the bounds (the state is unchanged).
        """
        args = self._kernel_args()
        args.external[self._tip_dof:self._tip_dof + 6] = w
        start = np.zeros(self.structure.ndof)
        start[self._tip_dof:self._tip_dof + 6] = self._dyn_w
        ok, *end, k_prev, h_prev, h_next, substeps, _, extremes, nodes, lengths, poses, rotvec = \
            adaptive.step_and_snapshot(tuple(self._dyn), self._k_before, self._h_prev, self._h_next, args.inertia,
                                       args.mesh, args.material, args.law, self._dyn_p, p, self.gravity_base, start,
                                       args.external, args.settings, tuple(self._control), args.shown)
        state = DynamicState(*end)
        outcome = (Outcome.NOT_CONVERGED if not ok else
                   Outcome.DONE if _within_bounds(extremes, self._bounds) else Outcome.OUT_OF_BOUNDS)
        if not self._settle(outcome, p, (state.x, state.q, state.v), extremes):
            return None
        self._commit_step(state, p, w, extrapolate=False)
        self._k_before, self._h_prev, self._h_next = k_prev, h_prev, h_next
        self.substeps += substeps
        return self._snapshot(state.x, state.q, p, state.v, self._time, {}, arcs=False, arrays=(nodes, lengths, poses),
                              tip_rotvec=rotvec)

    def _settle(self, outcome: Outcome, p: np.ndarray, rejected: tuple[np.ndarray, np.ndarray, np.ndarray],
                extremes: tuple | None = None) -> bool:
        """The one place a compiled step's outcome (in `step` or `run`) is handled: True if
        DONE, False if NOT_CONVERGED (the caller takes the step another way); OUT_OF_BOUNDS
        raises. p: the step's pressures (for the message); rejected: the new state's
        (x, q, v); extremes: its state_extremes if known.

        Raises:
            NumericalFault: OUT_OF_BOUNDS, naming the step, the quantity and its bound (the
                model's state is the one before the step).
        """
        if outcome is Outcome.DONE:
            return True
        if outcome is Outcome.NOT_CONVERGED:
            return False
        self._bounds_fault(lambda: self._step_name(p), *rejected, extremes)

    def _safeguarded_step(self, p: np.ndarray, w: np.ndarray) -> tuple[DynamicState, int]:
        """The step in 1, 2, 4 or 8 pieces (the first split that converges; the loads ramp
        from the last step's to p, w), each a _substep: the state it ends in, the pieces.

        Raises:
            ConvergenceError: not even 8 pieces converge. NumericalFault: a linear solve failed.
        """
        p0, w0 = self._dyn_p, self._dyn_w
        pieces = 1
        while True:
            try:
                state = self._dyn
                for i in range(1, pieces + 1):  # the last piece ends at the step's p, w exactly
                    f = i / pieces
                    state = self._substep(state, p if i == pieces else p0 + f * (p - p0),
                                          w if i == pieces else w0 + f * (w - w0), self.dt_s / pieces,
                                          compiled=pieces > 1)  # the whole step failed compiled
                return state, pieces
            except ConvergenceError:
                pieces *= 2
                if pieces > _MAX_SUBSTEPS:
                    raise ConvergenceError(
                        f"{self._step_name(p)}: Newton failed even with {_MAX_SUBSTEPS} substeps") from None
            except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as exc:
                raise health.NumericalFault(f"{self._step_name(p)}: {exc}") from None

    def _commit_step(self, state: DynamicState, p: np.ndarray, w: np.ndarray, extrapolate: bool) -> None:
        """Make state, reached by one step of dt_s at pressures p and wrench w, the current
        one; extrapolate: the state before it is one step of dt_s back (its tangent serves the
        next step's first Jacobian; not after substeps)."""
        self._k_before = self._dyn.tangent if extrapolate else NO_TANGENT
        self._dyn = state
        self._dyn_p, self._dyn_w = p.copy(), w.copy()
        self._time += self.dt_s

    def _kernel_args(self) -> _CompiledArgs:
        """The compiled step's constant arguments (built on the first compiled step)."""
        if self._compiled_args is None:
            self._compiled_args = _CompiledArgs.build(self)
        return self._compiled_args

    def advance(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> ArmSnapshot:
        """len(pressures_pa) steps, step k at pressures_pa[k] ((steps, 6) or (steps, 8), Pa)
        with the same wrench: the steps `step` takes, in one compiled call (see `run`); the
        snapshot after the last step.

        Raises:
            BhaError: bad input (nothing is integrated). ConvergenceError, NumericalFault:
                as `step` (the model keeps the state before the failing step).
        """
        self.run(pressures_pa, tip_wrench)
        return self.snapshot()

    def run(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray | None = None) -> Trajectory:
        """As `advance`, recording the tip, the bellows lengths and the end effector after
        every step.

        The end effector's lags are stepped first (they do not depend on the arm); the run
        then goes in segments of one mass distribution of the last plate (one segment while
        the joint is settled, one step each while it turns), each in one call of
        kernel.run_steps (no Python per step); a step it does not converge is taken by _step
        (the compiled retry with the state's own tangent, then the safeguarded way) and the
        run goes on compiled. Without numba every step is a _step call."""
        p, pe = health.check_channel_block(pressures_pa, self.params.max_pressure_pa)
        w = self._check_wrench(tip_wrench)
        steps = len(p)
        states, angles = self._end_effector_run(pe)
        out = Trajectory(time_s=self._time + self.dt_s * np.arange(1, steps + 1), pressures_pa=p,
                         tip_position_m=np.empty((steps, 3)), tip_rotation=np.empty((steps, 3, 3)),
                         bellows_lengths_m=np.empty((steps, 6)),
                         end_effector_state=np.array([s.as_array() for s in states]).reshape(steps, 4))
        before, time0 = (self._ee, self._dyn_pe, self._dyn_body_angle), self._time
        first = 0
        try:
            while first < steps:  # segments of one mass distribution
                end = first + 1
                while end < steps and angles[end] == angles[first]:
                    end += 1
                self._use_body((angles[first], self._payload_kg))
                self._run_segment(p, w, first, end, out)
                self._ee, self._dyn_pe, self._dyn_body_angle = states[end - 1], pe[end - 1], angles[end - 1]
                first = end
        except Exception:
            done = int(round((self._time - time0) / self.dt_s))  # steps made before the failing one
            self._ee, self._dyn_pe, self._dyn_body_angle = ((states[done - 1], pe[done - 1], angles[done - 1])
                                                            if done > 0 else before)
            raise
        return out

    def _end_effector_run(self, pe: np.ndarray) -> tuple[list[ee.EndEffectorState], list[float]]:
        """The end effector after each step of a run at channel pressures pe ((steps, 2),
        Pa), and the joint angle of the mass distribution each step integrates with (as
        `step` takes them)."""
        states, angles = [], []
        state, angle = self._ee, self._dyn_body_angle
        for rot, grip in pe.tolist():
            state = ee.step(self.end_effector, state, rot, grip, self.dt_s, self._stall_width_m)
            angle = self._body_angle(angle, state.angle_rad)
            states.append(state)
            angles.append(angle)
        return states, angles

    def _run_segment(self, p: np.ndarray, w: np.ndarray, first: int, end: int, out: Trajectory) -> None:
        """Steps first .. end - 1 of a run at pressures p ((steps, 6), Pa) and wrench w with
        the structure's present mass distribution, recorded into out."""
        record = (self._tip, self.layout.bellows_elements, out.tip_position_m, out.tip_rotation, out.bellows_lengths_m)
        st = self.structure
        p_segment = p[:end]  # run_steps stops at its end
        while first < end:
            done, tries = first, self._compiled_tries()
            if st.compiled and not self._adaptive:  # adaptive: each step by _step, as `step` takes it
                arm = (st.kernel_inertia, st.kernel_mesh, self.step_loads(p[first], w), self._settings(self.dt_s),
                       self._law, self._bounds)
                done, why, state, k_before, rejected = kernel.run_steps(self._dyn, self._k_before, arm, p_segment,
                                                                        first, record)
                if done > first:
                    self.substeps += done - first
                    self._dyn, self._k_before = DynamicState(*state), k_before
                    self._dyn_p, self._dyn_w = p[done - 1].copy(), w.copy()
                    self._time = float(out.time_s[done - 1])
                if self._settle(Outcome(why), p[min(done, end - 1)], rejected):  # done = end: DONE
                    break
                tries = self._compiled_tries()[1:]  # the first is the try that just failed
            snap = self._step(p[done], w, tries)
            out.tip_position_m[done] = snap.tip_position_m
            out.tip_rotation[done] = self._dyn.q[self._tip]
            out.bellows_lengths_m[done] = snap.bellows_lengths_m
            first = done + 1

    def _step_name(self, p: np.ndarray) -> str:
        """The current step for messages (built only when one is needed)."""
        return self._describe(f"time step at t = {self._time + self.dt_s:.4f} s", p)

    def _substep(self, state: DynamicState, p: np.ndarray, w: np.ndarray, dt: float,
                 compiled: bool = True) -> DynamicState:
        """One (sub)step from state: compiled if `compiled` and it converges, else safeguarded."""
        if compiled and self.structure.compiled:
            args = self._kernel_args()
            args.external[self._tip_dof:self._tip_dof + 6] = w
            settings = args.settings if dt == self.dt_s else tuple(self._settings(dt))
            ok, *end, _ = step_at_pressures(tuple(state), NO_TANGENT, args.inertia, args.mesh, args.material, args.law,
                                            p, self.gravity_base, args.external, settings)
            if ok:
                return DynamicState(*end)
        damping = (self.params.damping_mass_1_s, self.params.damping_stiffness_s)
        return safeguarded_step(self.structure, state, dt, self.params.hht_alpha, damping, self.step_loads(p, w),
                                self._force_scale, self._step_name(p), self._dyn_options)

    def _settings(self, dt: float) -> StepSettings:
        """The compiled step's settings for a step of dt seconds."""
        return step_settings(dt, self.params.hht_alpha, (self.params.damping_mass_1_s, self.params.damping_stiffness_s),
                             self._force_scale, self._dyn_options)

    def step_loads(self, pressures_pa: np.ndarray, tip_wrench: np.ndarray) -> StepLoads:
        """The loads of a time step at these pressures (Pa, (6,)) and tip wrench (6,), with
        gravity."""
        ext = np.zeros(self.structure.ndof)
        ext[self._tip_dof:self._tip_dof + 6] = tip_wrench
        return StepLoads(self.material(pressures_pa), self.gravity_base, ext)

    def snapshot(self) -> ArmSnapshot:
        """The current dynamic state (without the arc fit; see `fitted_arcs`)."""
        d = self._dyn
        return self._snapshot(d.x, d.q, self._dyn_p, d.v, self._time, {}, arcs=False)

    def fitted_arcs(self) -> list[Arc]:
        """Constant-curvature arcs fitted to the current dynamic state's sections."""
        return self._arcs(self._dyn.x, self._dyn.q)

    # ---- output --------------------------------------------------------------------
    def _arcs(self, x: np.ndarray, q: np.ndarray) -> list[Arc]:
        """Per section, the arc fitted to the mean of its three bellows' Hermite backbones,
        in the frame of the section's base plate."""
        st, lay = self.structure, self.layout
        x1, r1, x2, r2 = st.element_ends(x, q)
        curve = np.transpose(element_backbone(x1, r1, x2, r2, _BACKBONE_SAMPLES), (2, 1, 0))
        x2 = x2.T
        arcs = []
        for s in range(2):
            pts = np.mean([np.vstack([curve[e].reshape(-1, 3), x2[e[-1]][None]])
                           for e in lay.bellows_elements[3 * s:3 * s + 3]], axis=0)
            base = lay.plate_masters[s]
            arcs.append(fit_arc((pts - x[base]) @ q[base]))
        return arcs

    def _snapshot_arrays(self, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A snapshot's node positions, bellows lengths and plate poses (kernel.snapshot_arrays)."""
        st, lay = self.structure, self.layout
        plates = self._plates
        if st.compiled:  # one compiled call: a snapshot after every step is cheap
            return kernel.snapshot_arrays(x, q, st.end_master, st.kernel_mesh.offsets, lay.bellows_elements, plates)
        ends, arc_len = st.end_points(x, q)
        be = lay.bellows_elements
        nodes = np.concatenate([ends[be, 0], ends[be[:, -1:], 1]], axis=1)
        lengths = arc_len[be].sum(axis=1)
        return nodes, lengths, np.concatenate([x[plates], matrix_to_quaternion(q[plates])], axis=1)

    def _checked_arrays(self, name: Callable[[], str], x: np.ndarray, q: np.ndarray,
                        v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """_check_state, then _snapshot_arrays, of a new state; compiled, in one call (a
        step's Python overhead is a good part of its cost)."""
        st = self.structure
        if not st.compiled:
            self._check_state(name, x, q, v)
            return self._snapshot_arrays(x, q)
        extremes, *arrays = kernel.checked_snapshot_arrays(x, q, v, st.end_master, st.kernel_mesh.offsets, self._l0,
                                                           self.layout.bellows_elements, self._plates)
        self._check_state(name, x, q, v, extremes)
        return arrays

    def _snapshot(self, x, q, p, v, time_s, extra, arcs: bool = True, arrays=None, tip_rotvec=None,
                  end: tuple[ee.EndEffectorState, np.ndarray] | None = None) -> ArmSnapshot:
        """The snapshot of a state; arrays: its _snapshot_arrays, tip_rotvec: the tip's
        rotation vector, if already computed; end: the end effector's state and channel
        pressures (default: the dynamic state's)."""
        nodes, lengths, poses = self._snapshot_arrays(x, q) if arrays is None else arrays
        tip_q = q[self._tip]
        info: dict = {
            "tip_orientation": {
                "quaternion_xyzw": poses[-1, 3:].tolist(),
                "rotation_vector_rad": (quaternion_to_rotvec(poses[-1, 3:]).tolist() if tip_rotvec is None
                                        else list(tip_rotvec)),
                "approach_vector": tip_q[:, 2].tolist(),
            },
        }
        if arcs:
            info["sections"] = [a.as_dict() for a in self._arcs(x, q)]
        info.update(extra)
        dof = self._tip_dof
        state, pe = (self._ee, self._dyn_pe) if end is None else end
        offset, turn = ee.gripper_frame(self.end_effector, state.angle_rad)
        gripper = np.concatenate([poses[-1, :3] + tip_q @ offset, matrix_to_quaternion(tip_q @ turn)])
        return ArmSnapshot(
            time_s=time_s, pressures_pa=np.array(p, dtype=float), node_positions_m=list(nodes),
            bellows_lengths_m=lengths, plate_poses=poses, tip_velocity=np.array(v[dof:dof + 6]), extra=info,
            end_effector_state=state.as_array(), end_effector_pressures_pa=np.array(pe, dtype=float),
            gripper_pose=gripper, payload_kg=self._payload_kg)

    @staticmethod
    def section_arcs(snapshot: ArmSnapshot) -> list[Arc]:
        """The fitted arcs in a static snapshot's `extra` as Arc objects (section 1 first)."""
        return [Arc(s["length_m"], s["curvature_1_m"], s["bending_plane_rad"], s["max_deviation_m"])
                for s in snapshot.extra["sections"]]

    # ---- checks --------------------------------------------------------------------
    def check_tip_wrench(self, tip_wrench: np.ndarray) -> None:
        """Raise BhaError unless the wrench is 6 finite values within the limits of
        bha_ros.model.health (any direction is fine)."""
        self._check_wrench(tip_wrench)

    @staticmethod
    def _check_wrench(tip_wrench) -> np.ndarray:
        return np.zeros(6) if tip_wrench is None else health.check_tip_wrench(tip_wrench)

    def _check_state(self, name: Callable[[], str], x: np.ndarray, q: np.ndarray, v: np.ndarray | None,
                     extremes: tuple | None = None) -> None:
        """Raise health.NumericalFault (its message starting with name()) unless the state
        is within the bounds (kernel.within_bounds); extremes: its Structure.state_extremes
        if known."""
        v = self._no_speed if v is None else v
        extremes = extremes or self.structure.state_extremes(x, q, v, self._l0)
        if not _within_bounds(extremes, self._bounds):
            self._bounds_fault(name, x, q, v, extremes)

    def _bounds_fault(self, name: Callable[[], str], x: np.ndarray, q: np.ndarray, v: np.ndarray,
                      extremes: tuple | None) -> NoReturn:
        """Raise the health.NumericalFault of a state outside the bounds, naming the first
        quantity beyond its bound (message starting with name()); extremes: the state's
        Structure.state_extremes if known."""
        finite, low, high, turn, speed = extremes or self.structure.state_extremes(x, q, v, self._l0)
        what = name()
        if not finite:
            health.check_finite(what, positions=x, rotations=q, velocities=v)
        health.check_bound(what, "smallest element strain", low, *STRAIN_RANGE, "")
        health.check_bound(what, "largest element strain", high, *STRAIN_RANGE, "")
        health.check_bound(what, "largest element bend", turn, 0.0, MAX_ELEMENT_TURN_RAD, "rad")
        health.check_bound(what, "largest node speed", speed, 0.0, MAX_NODE_SPEED_M_S, "m/s")
        raise health.NumericalFault(f"{what}: state outside the model's bounds; state discarded")

    @staticmethod
    def _describe(what: str, p: np.ndarray) -> str:
        bars = ", ".join(f"{v / 1e5:.3f}" for v in p)
        return f"{what} at pressures [{bars}] bar"
