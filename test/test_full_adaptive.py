"""The error-controlled integrator (`integrator: adaptive`, bha_ros/model/full/adaptive.py):
order of convergence on the rod and the arm, energy without damping, the instant 1.5 bar
command in compiled substeps, more accurate than the fixed step at the default tolerance,
and its configuration's one-line errors."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.config_file import ConfigError
from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.full import FullArmModel, kernel
from bha_ros.model.full.rod import ClampedRod, RodSpec

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="the adaptive integrator runs compiled only")

CONFIG = "config/arm.yaml"
# the arm's equivalent rod (docs/validation.md, reference problems)
LENGTH, EI, MASS = 0.2028, 0.04055, 4.929
LARGE_FORCE = 1.7 * EI / LENGTH**2  # about 45 deg of static tip rotation
SPAN_S = 0.5


def _released(force_n: float, elements: int, consistent: bool, alpha: float = 0.0) -> ClampedRod:
    """The rod at rest in its static deflection under a tip force, the force just removed;
    the start acceleration is the equation of motion's (start_dynamics' zero would cost any
    Newmark scheme its second order)."""
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=elements, consistent_mass=consistent), hht_alpha=alpha)
    rod.static(np.array([force_n, 0.0, 0.0, 0.0, 0.0, 0.0]), load_steps=2)
    rod.start_dynamics()
    s = rod.state
    acc = np.linalg.solve(rod.structure.mass_matrix(s.x, s.q), -s.residual)
    rod.state = s._replace(a=acc)
    return rod


def _fixed(rod: ClampedRod, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """`steps` equal fixed steps over SPAN_S: output times (s), tips (m)."""
    tips = [rod.step(SPAN_S / steps, np.zeros(6)) for _ in range(steps)]
    return SPAN_S * np.arange(1, steps + 1) / steps, np.array(tips)


def _trajectory_error(times: np.ndarray, tips: np.ndarray, ref: tuple[np.ndarray, np.ndarray]) -> float:
    """Largest tip distance from the reference at the run's own output times, m."""
    ref_t, ref_x = ref
    at = np.stack([np.interp(times, ref_t, ref_x[:, i]) for i in range(3)], axis=1)
    return float(np.linalg.norm(tips - at, axis=1).max())


def _order(counts: list[int], errors: list[float]) -> float:
    """Least-squares slope of -log(error) over log(steps)."""
    return float(-np.polyfit(np.log(counts), np.log(errors), 1)[0])


def test_both_integrators_converge_at_second_order_on_the_rod():
    """Free vibration of the 2-element rod (lumped mass) after a small tip force (0.05 N,
    about 1.3 deg) is released, trapezoidal (alpha 0): the trajectory error against 16 000
    fixed steps falls as steps^-2 for the fixed step and for the adaptive one, whose error
    also follows its tolerance as tol^(2/3) (local error control of a second-order scheme).
    (The consistent-mass rod is not in its asymptotic range at these steps: its higher
    modes keep the error from falling regularly; docs/validation.md.)"""
    ref = _fixed(_released(0.05, 2, False), 16000)
    fixed_n = [200, 400, 800]
    fixed_e = [_trajectory_error(*_fixed(_released(0.05, 2, False), n), ref) for n in fixed_n]
    tolerances = [3e-8, 3e-9, 3e-10]
    adaptive_n, adaptive_e = [], []
    for tol in tolerances:
        times, tips = _released(0.05, 2, False).run_adaptive(SPAN_S, np.zeros(6), tol)
        adaptive_n.append(len(times))
        adaptive_e.append(_trajectory_error(times, tips, ref))
    print("fixed", fixed_n, fixed_e, "adaptive", adaptive_n, adaptive_e)
    assert 1.8 <= _order(fixed_n, fixed_e) <= 2.2
    assert 1.7 <= _order(adaptive_n, adaptive_e) <= 2.3
    tol_slope = float(np.polyfit(np.log(tolerances), np.log(adaptive_e), 1)[0])
    assert 0.5 <= tol_slope <= 0.8


def test_adaptive_keeps_the_energy_without_damping():
    """Trapezoidal substeps (alpha 0, no Rayleigh damping), free vibration of the
    4-element consistent-mass rod after a 45 deg deflection is released: strain plus
    kinetic energy stays within 1 % of its start over 2 s (about 2.5 periods; the
    nonlinear trapezoidal rule conserves it only approximately); the fixed step with as
    many steps is printed beside it."""
    rod = _released(LARGE_FORCE, 4, True)
    st = rod.structure

    def energy() -> float:
        s = rod.state
        return float(st.internal(s.x, s.q, rod.material, False)[0] + 0.5 * s.v @ st.mass_matrix(s.x, s.q) @ s.v)

    start = energy()
    drift, steps = [], 0
    for _ in range(40):
        steps += len(rod.run_adaptive(0.05, np.zeros(6), 1e-4)[0])
        drift.append(energy() / start - 1.0)
    rod = _released(LARGE_FORCE, 4, True)
    for _ in range(steps):
        rod.step(2.0 / steps, np.zeros(6))
    print("adaptive drift", max(np.abs(drift)), "steps", steps, "fixed end drift", energy() / start - 1.0)
    assert max(np.abs(drift)) < 0.01


def _arm_run(model: FullArmModel, commands: np.ndarray, substeps: int = 1) -> np.ndarray:
    """Tip after each command step, `substeps` model steps per command step with the
    command ramped linearly over them (what one step of the coarse model sees)."""
    model.reset()
    prev, tips = np.zeros(6), []
    for k, c in enumerate(commands, start=1):
        for j in range(1, substeps + 1):
            snap = model.step(prev + j / substeps * (c - prev))
        prev = c
        tips.append(snap.tip_position_m)
        # whatever its substeps, a step advances the model by its dt (the simulator's period)
        assert snap.time_s == pytest.approx(k * substeps * model.dt_s, rel=1e-12)
    return np.array(tips)


@pytest.fixture(scope="module")
def arm_commands() -> np.ndarray:
    """0.3 s at 10 ms: a 0.1 s ramp to a bent pose, then an instant 0 -> 1.5 bar command in
    two bellows (the command that takes the fixed step into its safeguarded substeps)."""
    ramp = np.array([min(1.0, k / 10) * np.array([0.8, 0.2, 0.0, 0.3, 0.0, 0.6]) * 1e5 for k in range(1, 16)])
    step = np.tile(np.array([1.5, 0.0, 0.0, 0.0, 1.5, 0.0]) * 1e5, (15, 1))
    return np.vstack([ramp, step])


@pytest.fixture(scope="module")
def arm_reference(arm_commands) -> np.ndarray:
    return _arm_run(build_model(CONFIG, dt_s=0.0005), arm_commands, substeps=20)


def test_the_adaptive_arm_is_more_accurate_than_the_fixed_step_and_needs_no_python_fallback(arm_commands,
                                                                                            arm_reference,
                                                                                            monkeypatch):
    fixed = _arm_run(build_model(CONFIG), arm_commands)
    model = build_model(CONFIG, integrator="adaptive")

    def no_fallback(*_):
        raise AssertionError("the adaptive step fell back to the safeguarded substeps")

    monkeypatch.setattr(model, "_safeguarded_step", no_fallback)
    adaptive = _arm_run(model, arm_commands)
    err_fixed = np.linalg.norm(fixed - arm_reference, axis=1).max()
    err_adaptive = np.linalg.norm(adaptive - arm_reference, axis=1).max()
    print("max tip error, fixed", err_fixed, "adaptive", err_adaptive, "substeps", model.substeps)
    assert err_adaptive < 0.5 * err_fixed
    assert model.substeps < 4 * len(arm_commands)


def test_the_adaptive_arm_converges_with_the_tolerance(arm_commands, arm_reference):
    """Whole arm (consistent mass, Rayleigh damping, the instant command included): the tip
    error against the reference falls with the number of substeps, measured at order 1.57
    over 92-358 substeps (docs/validation.md: the consistent-mass structures are not in
    the asymptotic range of the second-order scheme at these steps; 1.2 is the bound)."""
    counts, errors = [], []
    for tol in (1e-3, 1e-4, 1e-5):
        model = build_model(CONFIG, integrator="adaptive", error_tolerance_m=tol)
        tips = _arm_run(model, arm_commands)
        counts.append(model.substeps)
        errors.append(float(np.linalg.norm(tips - arm_reference, axis=1).max()))
    print("arm substeps", counts, "errors", errors)
    assert 1.2 <= _order(counts, errors) <= 3.0
    assert errors == sorted(errors, reverse=True)


@pytest.mark.parametrize("key, value, match", [
    ("integrator", "rk4", "integrator"),
    ("error_tolerance", {"value": 0.0, "unit": "m", "source": "test"}, "error_tolerance"),
    ("error_tolerance", {"value": 1e-4, "unit": "mm", "source": "test"}, "error_tolerance"),
])
def test_bad_integrator_settings_are_one_line_errors(tmp_path, key, value, match):
    import yaml

    data = yaml.safe_load(open(CONFIG))
    data["numerics"][key] = value
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=match) as info:
        build_model(path)
    assert "\n" not in str(info.value)


def test_bad_integrator_overrides_are_refused():
    with pytest.raises(BhaError, match="integrator 'rk4' not allowed"):
        build_model(CONFIG, integrator="rk4")
    with pytest.raises(BhaError, match="error tolerance"):
        build_model(CONFIG, error_tolerance_m=-1.0)
