"""Many arms of one FullArmModel's parameters, one time step of all of them in one compiled call.

For learning's vector environment (bha_ros.learn.vector_env): N plants of the same
parameters, each a FullArmModel (its reset, its statics, its safeguarded step), whose
dynamic states are held here stacked, (N, ...) arrays, and stepped by `step_arms`: one
call into numba for all N, each arm's step the same kernels (material_at, hht_step,
state_extremes, within_bounds, checked_snapshot_arrays) with the same arguments as
`FullArmModel.step`'s first compiled try, so an arm steps bit for bit as its model would.
An arm whose Newton does not converge there is stepped by its own model (the retry with the
state's own tangent, then the substeps); one that leaves the bounds or fails even so is
reported, its state unchanged, as `step` would raise.

What a call saves against N `FullArmModel.step` calls: the per-call Python (checks, the
kernel's tuple arguments converted by numba, the snapshot object), not the arithmetic.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bha_ros.model import health
from bha_ros.model.banded import njit
from bha_ros.model.full import kernel
from bha_ros.model.full.dynamics import NO_TANGENT, DynamicState
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.newton import ConvergenceError
from bha_ros.model.health import NumericalFault

DONE, NOT_CONVERGED, OUT_OF_BOUNDS = (kernel.Outcome.DONE.value, kernel.Outcome.NOT_CONVERGED.value,
                                      kernel.Outcome.OUT_OF_BOUNDS.value)


@njit(cache=True)
def step_arms(states, k_before, has_k_before, pressures, active, arm, shown, no_tangent, outcome, lengths, tips):
    """One step of every active arm i: its state (states[j][i], j: x, q, v, a, residual,
    tangent) by hht_step at pressures[i] (Pa, (6,)) with k_before[i] (if has_k_before[i],
    else the state's own tangent), checked by within_bounds; on DONE the new state is
    written in place (k_before[i] the old tangent), lengths[i] (6,) and tips[i] (3,) the
    snapshot's bellows lengths and tip position. outcome[i]: a kernel.Outcome value (the
    state is unchanged unless DONE)."""
    xs, qs, vs, acc, rs, ks = states
    inertia, mesh, loads, settings, law, bounds = arm
    l0, bellows_elements, plates = shown
    last = plates.shape[0] - 1
    for i in range(xs.shape[0]):
        if not active[i]:
            continue
        kernel.material_at(loads.material, law, pressures[i])
        kb = k_before[i] if has_k_before[i] else no_tangent
        ok, x, q, v, a, r, k, _ = kernel.hht_step((xs[i], qs[i], vs[i], acc[i], rs[i], ks[i]), kb, inertia, mesh,
                                                  loads, settings)
        if not ok:
            outcome[i] = NOT_CONVERGED
            continue
        extremes, _, arm_lengths, poses = kernel.checked_snapshot_arrays(x, q, v, mesh.end_master, mesh.offsets, l0,
                                                                         bellows_elements, plates)
        if not kernel.within_bounds(extremes, bounds):
            outcome[i] = OUT_OF_BOUNDS
            continue
        outcome[i] = DONE
        k_before[i][:] = ks[i]
        has_k_before[i] = True
        xs[i][:] = x
        qs[i][:] = q
        vs[i][:] = v
        acc[i][:] = a
        rs[i][:] = r
        ks[i][:] = k
        lengths[i][:] = arm_lengths
        tips[i][:] = poses[last, :3]


class ArmBatch:
    """N FullArmModels of the same parameters and gravity, stepped together.

    Args:
        models: the plants (each keeps its parameters; `load(i, model)` binds another one
            of the same parameters, e.g. after its reset).

    Raises:
        ValueError: the models differ in parameters or gravity, or they do not run compiled.
    """

    def __init__(self, models: Sequence[FullArmModel]) -> None:
        first = models[0]
        for m in models:
            self._check_same(m, first)
        if not first.structure.compiled:
            raise ValueError("the batched step needs the compiled kernels (numba)")
        self.n = len(models)
        self.dt_s = first.dt_s
        self.max_pressure_pa = float(first.params.max_pressure_pa)
        d = first._dyn
        self._states = tuple(np.zeros((self.n, *a.shape)) for a in d)
        self._k_before = np.zeros((self.n, *d.tangent.shape))
        self._has_k_before = np.zeros(self.n, dtype=np.bool_)
        st = first.structure
        self._arm = (st.kernel_inertia, st.kernel_mesh, first.step_loads(np.zeros(6), np.zeros(6)),
                     first._settings(first.dt_s), first._law, first._bounds)
        self._shown = (first._l0, first.layout.bellows_elements, first._plates)
        self.models = list(models)
        self.lengths_m = np.zeros((self.n, 6))
        self.tips_m = np.zeros((self.n, 3))
        self._outcome = np.zeros(self.n, dtype=np.int64)
        self._p_last = np.zeros((self.n, 6))  # each arm's pressures of its last step (its model's _dyn_p)
        self._time_s = np.zeros(self.n)
        for i, m in enumerate(models):
            self.load(i, m)

    @staticmethod
    def _check_same(m: FullArmModel, first: FullArmModel) -> None:
        if m.params != first.params or not np.array_equal(m.gravity_base, first.gravity_base):
            raise ValueError("a batch steps arms of one set of parameters and gravity (a randomised plant "
                             "steps on its own)")

    def load(self, i: int, model: FullArmModel) -> None:
        """Arm i is `model` in its current state (after its reset, say)."""
        self._check_same(model, self.models[0])
        self.models[i] = model
        for stack, a in zip(self._states, model._dyn):
            stack[i] = a
        has = model._k_before.size > 0  # NO_TANGENT, or a deep copy of it
        self._has_k_before[i] = has
        if has:
            self._k_before[i] = model._k_before
        self._p_last[i] = model._dyn_p
        self._time_s[i] = model._time
        snap = model.snapshot()
        self.lengths_m[i] = snap.bellows_lengths_m
        self.tips_m[i] = snap.tip_position_m

    def step(self, pressures_pa: np.ndarray, active: np.ndarray) -> list[Exception | None]:
        """One step of dt_s of every active arm at its row of pressures_pa ((n, 6), Pa):
        `lengths_m[i]` and `tips_m[i]` are then arm i's bellows lengths and tip. Per arm,
        None or the exception its `FullArmModel.step` would have raised (BhaError for bad
        pressures, ConvergenceError, NumericalFault); such an arm keeps its state."""
        p = np.ascontiguousarray(pressures_pa, dtype=float)
        errors: list[Exception | None] = [None] * self.n
        go = np.array(active, dtype=np.bool_)
        bad = go & ~(np.all(np.isfinite(p), axis=1) & np.all((p >= 0.0) & (p <= self.max_pressure_pa), axis=1))
        for i in np.flatnonzero(bad):
            try:
                health.check_pressures(p[i], self.max_pressure_pa)
            except Exception as exc:  # noqa: BLE001 - the model's own error for this arm
                errors[i] = exc
        go &= ~bad
        self._outcome[:] = DONE
        step_arms(self._states, self._k_before, self._has_k_before, p, go, self._arm, self._shown, NO_TANGENT,
                  self._outcome, self.lengths_m, self.tips_m)
        done = go & (self._outcome == DONE)
        self._p_last[done] = p[done]
        self._time_s[done] += self.dt_s
        for i in np.flatnonzero(go & ~done):
            errors[i] = self._on_its_own(int(i), p[i], int(self._outcome[i]))
        return errors

    def _on_its_own(self, i: int, p: np.ndarray, outcome: int) -> Exception | None:
        """Arm i after the batch's try failed: out of bounds is its model's NumericalFault;
        not converged, its model's step without that try (FullArmModel._step)."""
        m = self.sync(i)
        try:
            if outcome == OUT_OF_BOUNDS:
                m._settle(kernel.Outcome.OUT_OF_BOUNDS, p, (m._dyn.x, m._dyn.q, m._dyn.v))
            tries = m._compiled_tries()[1:]  # the first is the batch's
            snap = m._step(p, np.zeros(6), tries)
        except (ConvergenceError, NumericalFault) as exc:
            return exc
        self.load(i, m)
        self.lengths_m[i] = snap.bellows_lengths_m
        self.tips_m[i] = snap.tip_position_m
        return None

    def sync(self, i: int) -> FullArmModel:
        """Arm i's model with the batch's state of it (its dynamic state, the tangent of the
        step before, its last pressures and time), to be used on its own again."""
        m = self.models[i]
        m._dyn = DynamicState(*(stack[i].copy() for stack in self._states))
        m._k_before = self._k_before[i].copy() if self._has_k_before[i] else NO_TANGENT
        m._dyn_p = self._p_last[i].copy()
        m._time = float(self._time_s[i])
        return m
