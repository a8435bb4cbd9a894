"""Compiled multi-step runs (advance, run) and simulate_batch: the same steps as `step`,
and a batch is its simulations run one by one."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.model.batch import simulate_batch
from bha_ros.model.build import build_model
from bha_ros.model.full import FullArmModel
from bha_ros.model.paper import PaperModel

RNG = np.random.default_rng(5)


def _walk(steps: int, top_pa: float, scale_pa: float) -> np.ndarray:
    """A random pressure walk inside 0..top_pa: new pressures every step."""
    return np.clip(np.cumsum(RNG.normal(0.0, scale_pa, size=(steps, 6)), axis=0), 0.0, top_pa)


@pytest.mark.parametrize("config, top, overrides", [("config/arm.yaml", 1.5e5, {}),
                                                    ("config/arm.yaml", 1.5e5, {"integrator": "adaptive"}),
                                                    ("config/paper.yaml", 2000.0, {})])
def test_run_and_advance_take_the_steps_step_takes(config, top, overrides):
    """Bit-identical (1e-12 m, equal plate poses) for both integrators of the full model:
    run takes adaptive steps through the same compiled call as step."""
    pressures = _walk(40, top, top / 20)
    stepped = build_model(config, **overrides)
    stepped.reset()
    snaps = [stepped.step(p) for p in pressures]
    ran = build_model(config, **overrides)
    ran.reset()
    trajectory = ran.run(pressures)
    tips = np.array([s.tip_position_m for s in snaps])
    assert np.abs(trajectory.tip_position_m - tips).max() < 1e-12
    assert np.abs(trajectory.bellows_lengths_m - np.array([s.bellows_lengths_m for s in snaps])).max() < 1e-12
    assert np.allclose(trajectory.time_s, [s.time_s for s in snaps], rtol=0, atol=1e-12)
    advanced = build_model(config, **overrides)
    advanced.reset()
    last = advanced.advance(pressures)
    assert np.array_equal(last.plate_poses, snaps[-1].plate_poses)
    assert last.time_s == pytest.approx(snaps[-1].time_s)


@pytest.mark.parametrize("rho_inf, rayleigh", [(1.0, (0.0, 0.0)), (0.8, (0.3, 1e-4))])
def test_paper_compiled_steps_match_the_dense_numpy_integrator(rho_inf, rayleigh):
    pressures = _walk(200, 3000.0, 100.0)
    params = dataclasses.replace(build_model("config/paper.yaml").params, rho_inf=rho_inf,
                                 rayleigh_mass_1_s=rayleigh[0], rayleigh_stiffness_s=rayleigh[1])
    compiled, dense = PaperModel(params), PaperModel(params)
    dense.compiled = False
    for model in (compiled, dense):
        model.reset()
    a, b = compiled.run(pressures), dense.run(pressures)
    scale = np.abs(b.tip_position_m[:, 0]).max()
    assert scale > 1e-3
    assert np.abs(a.tip_position_m - b.tip_position_m).max() < 1e-10 * scale
    assert np.abs(a.tip_rotation - b.tip_rotation).max() < 1e-10


def test_a_batch_is_its_simulations_run_one_by_one():
    base = build_model("config/arm.yaml").params
    factors = (0.8, 1.0, 1.25)
    pressures = np.linspace(0.0, 1.0, 30)[:, None] * np.array([1.2, 0.0, 0.0, 0.0, 0.6, 0.6]) * 1e5
    result = simulate_batch([FullArmModel(base.scaled(axial_stiffness=f)) for f in factors], pressures)
    assert result.tip_position_m.shape == (3, 30, 3) and result.errors == [None] * 3
    for i, f in enumerate(factors):
        alone = FullArmModel(base.scaled(axial_stiffness=f))
        alone.reset()
        assert np.array_equal(alone.run(pressures).tip_position_m, result.tip_position_m[i])
    # a stiffer bellows stretches less under the same pressure
    stretched = result.bellows_lengths_m[:, -1, 0]
    assert stretched[0] > stretched[1] > stretched[2]


def test_a_failing_simulation_is_reported_and_the_others_run():
    model = build_model("config/paper.yaml")
    steps = 1500
    calm = np.zeros((steps, 6))
    result = simulate_batch(model, np.stack([calm, calm]), tip_wrench=np.array([90.0, 0, 0, 0, 0, 0]))
    assert all("outside the model's bounds" in e for e in result.errors)
    gentle = simulate_batch(model, np.stack([calm, calm]), tip_wrench=np.array([0.5, 0, 0, 0, 0, 0]))
    assert gentle.errors == [None, None] and np.isfinite(gentle.tip_position_m).all()
    failed_at = int(np.argmax(np.isnan(result.tip_position_m[0, :, 0])))
    assert 0 < failed_at < steps
    assert np.isfinite(result.tip_position_m[0, :failed_at]).all()
    assert np.isnan(result.tip_position_m[0, failed_at:]).all()


@pytest.mark.parametrize("pressures, match", [
    (np.zeros((10, 5)), "must be \\(steps, 6\\)"),
    (np.full((10, 6), 2e5), "within 0..150000 Pa"),
    (np.zeros((4, 10, 6)), "4 sequences for 2 models"),
])
def test_bad_batches_are_one_line_errors(pressures, match):
    models = [build_model("config/arm.yaml") for _ in range(2)]
    with pytest.raises(BhaError, match=match):
        simulate_batch(models, pressures)
