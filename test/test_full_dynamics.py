"""Time stepping of the `full` arm: damped motion settles on the static equilibrium, a
sudden full-pressure command is absorbed by substeps, reset restarts at rest."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.model.build import build_model
from bha_ros.model.full import dynamics, kernel

CONFIG = "config/arm.yaml"


def test_damped_motion_settles_on_the_static_equilibrium():
    model = build_model(CONFIG)
    target = np.array([1.0, 0.0, 0.3, 0.0, 0.6, 0.0]) * 1e5
    static = model.static(target).tip_position_m
    model.reset()
    steps = int(6.0 / model.dt_s)
    speed = []
    for k in range(1, steps + 1):
        ramp = min(1.0, k * model.dt_s / 0.2)  # 0.2 s pressure ramp, as a valve would
        snap = model.step(ramp * target)
        speed.append(np.linalg.norm(snap.tip_velocity[:3]))
    assert snap.time_s == pytest.approx(6.0)
    assert np.linalg.norm(snap.tip_position_m - static) < 1e-3
    settled = model.fitted_arcs()  # the dynamic state's arcs: those of the equilibrium
    for arc, ref in zip(settled, model.section_arcs(model.static(target))):
        assert arc.curvature_1_m == pytest.approx(ref.curvature_1_m, rel=0.01)
    # Rayleigh damping of about 5 % at 2-3 Hz: the swing decays by e^-(zeta omega t), i.e.
    # by more than 20 over the last 5 s
    late, early = max(speed[-50:]), max(speed[50:150])
    assert late < early / 20


def test_a_sudden_full_pressure_command_is_integrated_without_failure():
    model = build_model(CONFIG)
    model.reset()
    p = np.array([1.5, 0.0, 0.0, 1.5, 0.0, 0.0]) * 1e5
    tips = np.array([model.step(p).tip_position_m for _ in range(30)])
    assert np.all(np.isfinite(tips))
    assert tips[-1, 0] < -0.05  # it is on its way to the bent pose


def test_reset_returns_to_rest_at_time_zero():
    model = build_model(CONFIG)
    model.reset()
    model.step(np.full(6, 0.3e5))
    rest = model.reset(np.full(6, 0.5e5))
    assert rest.time_s == 0.0
    assert np.all(rest.tip_velocity == 0.0)
    assert rest.tip_position_m == pytest.approx(model.static(np.full(6, 0.5e5)).tip_position_m, abs=1e-12)
    after = model.step(np.full(6, 0.5e5))  # at rest in equilibrium: it stays
    assert np.linalg.norm(after.tip_position_m - rest.tip_position_m) < 1e-6


def test_modes_fall_with_pressure_without_the_stiffening_term():
    model = build_model(CONFIG, gravity=False)
    low = model.modes(3)
    high = model.modes(3, np.full(6, 1.0e5))
    assert np.all(np.diff(low) >= -1e-9) and low[0] > 0
    assert high[0] < low[0]  # longer and equally stiff (docs/validation.md, reference problems)


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed: only the Python step exists")
def test_compiled_step_and_python_step_agree_over_a_large_motion():
    """20 steps of a fast swing (a 0.1 s ramp to 1.2 bar in two bellows, a tip force and a
    tip moment): the compiled plain-Newton step and the safeguarded step on the numpy
    assembly follow the same trajectory, step by step from the same state."""
    model = build_model(CONFIG)
    model.reset()
    st, prm = model.structure, model.params
    damping = (prm.damping_mass_1_s, prm.damping_stiffness_s)
    wrench = np.array([0.8, -0.5, 0.3, 0.02, 0.01, -0.03])
    state = model._dyn
    start_tip = state.x[model._tip].copy()
    worst = worst_q = 0.0
    for k in range(1, 21):
        p = min(1.0, k * model.dt_s / 0.1) * np.array([1.2, 0.0, 0.0, 0.0, 1.2, 0.0]) * 1e5
        loads = model.step_loads(p, wrench)
        fast = dynamics.compiled_step(st, state, model.dt_s, prm.hht_alpha, damping, loads,
                                      model._force_scale, model._dyn_options)
        assert fast is not None, f"the compiled step did not converge at step {k}"
        st.compiled = False
        try:
            slow = dynamics.safeguarded_step(st, state, model.dt_s, prm.hht_alpha, damping, loads,
                                             model._force_scale, "test step", model._dyn_options)
        finally:
            st.compiled = True
        worst = max(worst, np.abs(fast.x - slow.x).max())
        worst_q = max(worst_q, np.abs(fast.q - slow.q).max())
        assert np.abs(fast.v - slow.v).max() < 1e-3 * max(1.0, np.abs(slow.v).max())
        state = slow  # both continue from the same state
    moved = np.linalg.norm(state.x[model._tip] - start_tip)
    assert moved > 0.02  # a large motion: centimetres in 0.2 s
    # both stop within Newton's tolerance (0.55 mN, 28 uN m): about 1e-5 m and 1e-4 rad
    # in the softest modes
    assert worst < 1e-5
    assert worst_q < 1e-4
