"""The MPC's QP solver against known optima, and the MPC law on a toy arm: pressure and
rate limits kept, offset-free against a wrong model."""
import numpy as np
import pytest
from scipy.optimize import minimize
from test_control_tip import TOY_GAINS, LaggedPlant, LinearArm

from bha_ros.control.qp import solve_qp
from bha_ros.control.tip_controller import ControllerGains, TipController
from bha_ros.errors import BhaError


def test_box_constrained_least_squares_is_the_clipped_point():
    c = np.array([-0.5, 0.3, 1.7, 0.9])
    result = solve_qp(np.eye(4), -c, np.eye(4), np.zeros(4), np.ones(4), tolerance=1e-8, max_iterations=2000)
    assert result.converged
    np.testing.assert_allclose(result.x, np.clip(c, 0, 1), atol=1e-6)


def test_general_constraints_match_a_reference_solver():
    rng = np.random.default_rng(3)
    m = rng.normal(size=(8, 6))
    p, q = m.T @ m + 0.1 * np.eye(6), rng.normal(size=6) * 5
    diff = np.eye(6) - np.eye(6, k=-1)  # x0, x1 - x0, ...: a rate limit of 0.3 and a box
    a = np.vstack([np.eye(6), diff])
    lower, upper = np.r_[np.full(6, -1.0), np.full(6, -0.3)], np.r_[np.full(6, 1.0), np.full(6, 0.3)]
    result = solve_qp(p, q, a, lower, upper, tolerance=1e-9, max_iterations=20000)
    reference = minimize(lambda x: 0.5 * x @ p @ x + q @ x, np.zeros(6), jac=lambda x: p @ x + q, method="SLSQP",
                         constraints=[{"type": "ineq", "fun": lambda x: a @ x - lower, "jac": lambda x: a},
                                      {"type": "ineq", "fun": lambda x: upper - a @ x, "jac": lambda x: -a}],
                         options={"ftol": 1e-12, "maxiter": 500})
    assert reference.success
    assert np.any(np.isclose(np.abs(a @ reference.x), np.r_[np.ones(6), np.full(6, 0.3)], atol=1e-6))  # active
    np.testing.assert_allclose(result.x, reference.x, atol=1e-5)


def test_bad_qp_is_a_clear_error():
    with pytest.raises(BhaError, match="constraint 1: lower bound 2.0 above upper bound 1.0"):
        solve_qp(np.eye(2), np.zeros(2), np.eye(2), np.array([0.0, 2.0]), np.array([1.0, 1.0]))


def _run(ctl, plant, target, seconds, dt=0.02):
    ctl.set_target(np.asarray(target))
    tips, outputs = [], []
    tip = plant.tip
    for _ in range(int(round(seconds / dt))):
        u = ctl.update(tip, dt)
        tip = plant.step(u, dt)
        tips.append(tip.copy())
        outputs.append(u)
    return np.array(tips), np.array(outputs)


def test_mpc_keeps_the_limits_and_is_offset_free_with_a_wrong_model():
    true_arm = LinearArm(gain_m_per_bar=0.1, axial_m_per_bar=0.03)
    wrong = LinearArm(gain_m_per_bar=0.13, axial_m_per_bar=0.02)  # 30 % and -33 % off
    gains = ControllerGains(**{**TOY_GAINS, "law": "mpc", "feedback_delay_s": 0.0})
    ctl = TipController(wrong, 6, gains)
    plant = LaggedPlant(true_arm, tau_s=0.05)
    rng = np.random.default_rng(7)
    slew_pa = 1e6 * 0.02  # the gateway's default 10 bar/s over one period
    previous = np.zeros(6)
    for _ in range(4):
        target = true_arm.static_tip(rng.uniform(0.1, 1.0, 6) * 1e5)
        tips, outputs = _run(ctl, plant, target, seconds=3.0)
        assert np.all(outputs >= 0) and np.all(outputs <= gains.max_pressure_pa)
        moves = np.diff(np.vstack([previous, outputs]), axis=0)
        assert np.abs(moves).max() <= slew_pa + 1e-6
        previous = outputs[-1]
        assert np.linalg.norm(tips[-1] - target) < 0.5e-3, f"{np.linalg.norm(tips[-1] - target) * 1e3:.2f} mm"


def test_bad_control_law_is_a_clear_error():
    with pytest.raises(BhaError, match="control law 'pid' not allowed: choose one of integral, mpc"):
        TipController(LinearArm(), 6, ControllerGains(law="pid"))
