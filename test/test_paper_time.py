"""Time integration of the paper model (HHT / Newmark average acceleration, 1 ms steps)."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from bha_ros.analysis.signal import dominant_period_s
from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.health import NumericalFault
from bha_ros.model.newmark import HHTIntegrator
from bha_ros.model.paper import PaperModel, build_arm_structure

CONFIG = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


@pytest.fixture(scope="module")
def params():
    return build_model(CONFIG).params


def free_vibration(params, seconds, rho_inf=1.0):
    """Release the arm from its static deflection under the plate forces (Table 1 pressures).

    Returns (time, u history, v history, K, M) of the undamped, unloaded motion.
    """
    structure = build_arm_structure(params)
    k = structure.stiffness(params.axial_forces_n(params.pressures_pa))
    m = structure.mass
    f = structure.load_vector({1: (params.plate_forces_n[0], 0.0), 2: (params.plate_forces_n[1], 0.0)})
    integ = HHTIntegrator(m, None, k, params.dt_s, rho_inf)
    u, v = np.linalg.solve(k, f), np.zeros(len(f))
    zero = np.zeros(len(f))
    a = integ.initial_acceleration(u, v, zero)
    steps = int(round(seconds / params.dt_s))
    us, vs = np.empty((steps + 1, len(f))), np.empty((steps + 1, len(f)))
    us[0], vs[0] = u, v
    for i in range(1, steps + 1):
        u, v, a = integ.step(u, v, a, zero, zero)
        us[i], vs[i] = u, v
    return np.arange(steps + 1) * params.dt_s, us, vs, k, m


def energies(us, vs, k, m):
    return 0.5 * np.einsum("ti,ij,tj->t", vs, m, vs) + 0.5 * np.einsum("ti,ij,tj->t", us, k, us)


def test_default_step_is_one_millisecond(params):
    assert params.dt_s == 1e-3
    assert build_model(CONFIG).dt_s == 1e-3


def test_undamped_energy_drifts_less_than_0_1_percent_over_10_s(params):
    _, us, vs, k, m = free_vibration(params, 10.0)
    e = energies(us, vs, k, m)
    assert np.max(np.abs(e / e[0] - 1.0)) < 1e-3


def test_numerical_damping_only_removes_energy(params):
    # HHT with rho_inf < 1 is dissipative: the energy never exceeds its start and falls
    # (not monotonically step by step: HHT only guarantees that for a modified energy).
    _, us, vs, k, m = free_vibration(params, 1.0, rho_inf=0.7)
    e = energies(us, vs, k, m)
    assert np.max(e) <= e[0] * (1 + 1e-12)
    assert e[-1] < 0.999 * e[0]


def test_period_of_free_vibration_is_one_over_f1(params):
    # A tip force switched on at rest from the equilibrium excites mostly mode 1.
    model = build_model(CONFIG)
    f1 = model.modes(1)[0]
    model.reset(params.pressures_pa)
    wrench = np.array([0.5, 0, 0, 0, 0, 0])
    steps = 10_000
    time, tip = np.empty(steps), np.empty(steps)
    for i in range(steps):
        snap = model.step(params.pressures_pa, wrench)
        time[i], tip[i] = snap.time_s, snap.tip_position_m[0]
    assert dominant_period_s(time, tip) == pytest.approx(1.0 / f1, rel=0.01)


@pytest.mark.parametrize("rho_inf, rayleigh", [(1.0, (0.0, 0.0)), (0.8, (0.3, 1e-4))])
def test_modal_run_equals_stepping(params, rho_inf, rayleigh):
    p = dataclasses.replace(params, rho_inf=rho_inf, rayleigh_mass_1_s=rayleigh[0],
                            rayleigh_stiffness_s=rayleigh[1])
    stepped, batched = PaperModel(p), PaperModel(p)
    wrench = np.array([0.2, 0, 0, 0, -0.01, 0])
    steps = 1234  # not a multiple of the block length
    tips = np.array([stepped.step(p.pressures_pa, wrench).tip_position_m for _ in range(steps)])
    trace = batched.run_constant(steps, p.pressures_pa, wrench)
    np.testing.assert_allclose(trace.time_s, np.arange(1, steps + 1) * p.dt_s, rtol=1e-12)
    np.testing.assert_allclose(trace.tip_position_m, tips, rtol=0, atol=1e-9)
    end_s, end_b = stepped.snapshot(), batched.snapshot()
    assert end_b.time_s == pytest.approx(end_s.time_s)
    for a, b in zip(end_s.node_positions_m, end_b.node_positions_m):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)


def test_pressure_change_rebuilds_the_matrices(params):
    # Same start, different pressures: different motion; back to the first set: same motion.
    model = PaperModel(params)
    low, high = params.pressures_pa, 2 * params.pressures_pa
    a = [model.step(low).tip_position_m[0] for _ in range(50)]
    model.reset()
    b = [model.step(high).tip_position_m[0] for _ in range(50)]
    model.reset()
    c = [model.step(low).tip_position_m[0] for _ in range(50)]
    assert a == c
    assert not np.allclose(a, b)


def test_reset_to_equilibrium_stays_there(params):
    model = PaperModel(params)
    rest = model.reset(params.pressures_pa)
    for _ in range(100):
        snap = model.step(params.pressures_pa)
    np.testing.assert_allclose(snap.tip_position_m, rest.tip_position_m, rtol=0, atol=1e-12)
    assert np.all(np.abs(snap.tip_velocity) < 1e-9)


# ---- dominant_period_s (bha_ros/analysis/signal.py) ----------------------------------------
@pytest.mark.parametrize("phase", [0.0, 1.1, 2.9])
def test_dominant_period_of_a_short_offset_sinusoid(phase):
    # 1.3 cycles only, with an offset: still within 1e-6.
    t = np.linspace(0.0, 1.3 * 0.45, 500)
    assert dominant_period_s(t, 0.2 + np.sin(2 * np.pi * t / 0.45 + phase)) == pytest.approx(0.45, rel=1e-6)


def test_dominant_period_with_jittered_times_and_a_weaker_tone():
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.8e-3, 1.2e-3, 4000))
    y = np.sin(2 * np.pi * t / 0.6) + 0.3 * np.sin(2 * np.pi * t / 0.11)
    assert dominant_period_s(t, y) == pytest.approx(0.6, rel=1e-3)


@pytest.mark.parametrize("t, y, match", [
    (np.arange(20.0), np.ones(20), "constant"),
    (np.linspace(0, 0.2, 100), np.sin(2 * np.pi * np.linspace(0, 0.2, 100)), "shorter than one period"),
    (np.array([0.0, 1, 1, 2, 3, 4, 5, 6]), np.arange(8.0), "increasing"),
    (np.arange(5.0), np.arange(5.0), "at least 8"),
])
def test_dominant_period_refuses_bad_records(t, y, match):
    with pytest.raises(BhaError, match=match):
        dominant_period_s(t, y)


def test_unstable_arm_still_integrates_and_grows(params):
    # Far beyond divergence the effective matrix is indefinite (LU instead of Cholesky);
    # the motion must then grow, as the negative omega^2 says, until it leaves the model's
    # bounds: then the step raises and the model keeps its last good state.
    model = PaperModel(dataclasses.replace(params, flow_velocities_m_s=np.full(6, 2000.0)))
    assert model.eigenvalues(1)[0] < 0
    tips = []
    with pytest.raises(NumericalFault, match="node speed"):
        for _ in range(100):
            tips.append(abs(model.step(params.pressures_pa).tip_position_m[0]))
    assert len(tips) >= 3 and np.all(np.isfinite(tips)) and tips[-1] > 10 * tips[1]
    last = model.snapshot()
    assert last.time_s == pytest.approx(len(tips) * model.dt_s)
    assert abs(last.tip_position_m[0]) == tips[-1]
