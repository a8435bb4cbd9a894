"""Tip estimator: constant curvature exact on arcs, the model correction, accuracy, covariance."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.estimation.accuracy import evaluate
from bha_ros.estimation.constant_curvature import plate_poses
from bha_ros.estimation.estimator import EstimatorConfig, LengthFilter, estimate
from bha_ros.estimation.model_correction import ModelCorrection
from bha_ros.model.build import build_model
from bha_ros.model.full.model import FullArmModel
from bha_ros.sensors.calibration_file import load_pot_calibration
from bha_ros.sensors.pressure_readback import PressureReadbackSpec
from bha_ros.sensors.string_pots import PotSensorSpec

ARM = "config/arm.yaml"


@pytest.fixture(scope="module")
def params():
    return build_model(ARM).params


def test_cc_straight_and_single_arc_closed_form():
    r = 0.04
    straight = plate_poses(np.full(6, 0.1), (r, r))
    assert np.allclose(straight[-1], [0, 0, 0.2, 0, 0, 0, 1])
    # Section 1 bent in the x-z plane towards +x (bellows 1 on +x shorter), section 2 straight:
    # l_i = l (1 - kappa r cos g_i).
    l, kappa = 0.1, 5.0
    g = np.arange(3) * 2 * np.pi / 3
    s1 = l * (1 - kappa * r * np.cos(g))
    poses = plate_poses(np.concatenate([s1, np.full(3, 0.1)]), (r, r))
    theta = kappa * l
    end1 = np.array([(1 - np.cos(theta)) / kappa, 0.0, np.sin(theta) / kappa])
    assert np.allclose(poses[0, :3], end1, atol=1e-12)
    assert np.allclose(poses[1, :3], end1 + 0.1 * np.array([np.sin(theta), 0, np.cos(theta)]), atol=1e-12)


def test_cc_is_exact_on_the_full_model_without_gravity(params):
    """Pressure alone bends each section at constant curvature (constant moment): the CC
    estimate from the model's own lengths must match its tip to well below a pot count."""
    plant = FullArmModel(params, gravity=False)
    rng = np.random.default_rng(4)
    for _ in range(5):
        snap = plant.static(rng.uniform(0, 1.5e5, 6))
        est = plate_poses(snap.bellows_lengths_m, params.bellows_offset_m)
        assert np.linalg.norm(est[-1, :3] - snap.tip_position_m) < 1e-5


def test_model_correction_removes_the_gravity_sag_of_exact_lengths(params):
    plant = build_model(ARM)
    corr = ModelCorrection(FullArmModel(params), params.bellows_offset_m)
    config = EstimatorConfig(params.bellows_offset_m, np.zeros(6), 0.0, 0.0)
    rng = np.random.default_rng(5)
    cc_err, corrected_err = [], []
    for _ in range(5):
        p = rng.uniform(0, 1.5e5, 6)
        snap = plant.static(p)
        cc_err.append(np.linalg.norm(estimate(snap.bellows_lengths_m, config).plate_poses[-1, :3]
                                     - snap.tip_position_m))
        est = estimate(snap.bellows_lengths_m, config, corr.at(p))
        corrected_err.append(np.linalg.norm(est.plate_poses[-1, :3] - snap.tip_position_m))
        # the orientation is corrected too
        assert abs(abs(float(est.plate_poses[-1, 3:] @ snap.plate_poses[-1, 3:])) - 1.0) < 1e-9
    assert min(cc_err) > 5e-4  # gravity makes CC miss by about a millimetre or more ...
    assert max(corrected_err) < 1e-6  # ... and the same model's correction removes it exactly


def test_covariance_follows_the_length_noise(params):
    lengths = np.array([0.11, 0.12, 0.13, 0.12, 0.11, 0.14])
    quiet = estimate(lengths, EstimatorConfig(params.bellows_offset_m, np.full(6, 1e-4), 0.0, 0.0))
    loud = estimate(lengths, EstimatorConfig(params.bellows_offset_m, np.full(6, 1e-3), 0.0, 0.0))
    assert np.allclose(loud.tip_covariance, 100 * quiet.tip_covariance, rtol=1e-6)
    assert np.all(np.linalg.eigvalsh(loud.tip_covariance) >= -1e-15)
    # Monte Carlo check of the position block
    rng = np.random.default_rng(0)
    cfg = EstimatorConfig(params.bellows_offset_m, np.full(6, 1e-3), 0.0, 0.0)
    tips = np.array([estimate(lengths + rng.normal(0, 1e-3, 6), cfg).plate_poses[-1, :3] for _ in range(2000)])
    assert np.allclose(np.cov(tips.T), loud.tip_covariance[:3, :3], rtol=0.15, atol=2e-7)


def test_estimate_rejects_bad_lengths(params):
    cfg = EstimatorConfig(params.bellows_offset_m, np.zeros(6), 0.0, 0.0)
    with pytest.raises(ValueError, match="6 finite positive"):
        estimate(np.array([0.1] * 5), cfg)


def test_length_filter_converges_and_its_noise_factor_is_right():
    f = LengthFilter(0.25)
    rng = np.random.default_rng(1)
    out = [f.update(k / 20.0, np.array([1.0 + rng.normal(0, 1.0)]))[0] for k in range(20000)]
    assert np.mean(out[100:]) == pytest.approx(1.0, abs=0.03)
    assert np.std(out[100:]) == pytest.approx(f.std_factor(0.05), rel=0.1)


def test_correction_from_the_lengths_alone_removes_the_gravity_sag(params):
    """No pressures: the pressures that explain the model's own lengths give back the
    correction, so the estimate from exact lengths is within solver tolerance of the tip."""
    plant = build_model(ARM)
    corr = ModelCorrection(FullArmModel(params), params.bellows_offset_m)
    config = EstimatorConfig(params.bellows_offset_m, np.zeros(6), 0.0, 0.0)
    rng = np.random.default_rng(6)
    for _ in range(3):
        snap = plant.static(rng.uniform(0, 1.5e5, 6))
        est = estimate(snap.bellows_lengths_m, config, corr.from_lengths(snap.bellows_lengths_m))
        assert np.linalg.norm(est.plate_poses[-1, :3] - snap.tip_position_m) < 1e-4


def _accuracy_with_gravity(params, filter_s: float) -> dict:
    """The benchmark's measurement (bench/estimator_accuracy.py runs 500 samples) on 30."""
    plant = FullArmModel(params, gravity=True)
    r = evaluate(plant, load_pot_calibration("config/string_pots.yaml"), PotSensorSpec(rate_hz=20.0),
                 PressureReadbackSpec(), filter_s=filter_s, samples=30, seed=9, gravity=True)
    return r.summary()["filtered"]


@pytest.mark.parametrize("method, filter_s", [("cc+model", 0.5), ("cc+lengths", 0.1)])
def test_accuracy_goal_on_a_few_samples_with_gravity(params, method, filter_s):
    """Within the goal (median 3 mm, p95 8 mm) and better than constant curvature alone:
    with pressures (pots averaged over 0.5 s at rest, as the node does) the correction at the
    measured pressures; without (0.1 s filter) the correction at the pressures inferred from
    the lengths."""
    s = _accuracy_with_gravity(params, filter_s)
    assert s[method]["median_mm"] <= 3.0 and s[method]["p95_mm"] <= 8.0, s
    assert s[method]["median_mm"] < s["cc"]["median_mm"], s


def test_pressure_aided_filter_passes_what_the_model_explains_at_once():
    from bha_ros.estimation.estimator import PressureAidedFilter

    f = PressureAidedFilter(plain_s=0.1, residual_s=0.5)
    model = np.full(6, 0.10)
    for k in range(100):
        out = f.update(k * 0.05, model + 0.002, model)  # the pots read 2 mm more than the model
    assert np.allclose(out, model + 0.002, atol=1e-6)
    # The pressures change: the model's lengths jump by 30 mm and the pots follow. The
    # estimate follows at once, with the learnt 2 mm offset kept.
    out = f.update(5.0, model + 0.032, model + 0.03)
    assert np.allclose(out, model + 0.032, atol=1e-6)
    plain = PressureAidedFilter(plain_s=0.5, residual_s=0.5)
    for k in range(100):
        plain.update(k * 0.05, model, None)
    lagged = plain.update(5.0, model + 0.03, None)
    assert np.all(lagged < model + 0.005)  # a plain filter of the same length lags far behind
    # Without model lengths it is the plain filter again.
    assert not plain.aided
