"""Policy files and PolicyLaw (bha_ros.learn.policy), with a policy fitted here on the model."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bha_ros.learn import observation
from bha_ros.learn.env import ArmEnv
from bha_ros.learn.policy import FORMAT, MlpPolicy, PolicyFileError, PolicyLaw, load_policy, save_policy
from bha_ros.learn.policy_inputs import PolicyInputs
from bha_ros.learn.statics_fit import TARGET, fit_static_reach_policy
from bha_ros.model.build import build_model
from bha_ros.sensed_arm import ArmChain

ARM = "config/arm.yaml"
FILES = {"arm_config": ARM, "pot_calibration": "config/string_pots.yaml"}
MAX_PA = 1.5e5


def _random_policy(rng, hidden=8, source="truth", output="tanh") -> MlpPolicy:
    n = observation.SIZE
    return MlpPolicy((rng.normal(size=(hidden, n)), rng.normal(size=(6, hidden))),
                     (rng.normal(size=hidden), rng.normal(size=6)), "tanh", output,
                     rng.normal(size=n), rng.uniform(0.5, 2.0, n), source, "normalised", MAX_PA)


def test_a_saved_policy_loads_and_acts_the_same(tmp_path):
    rng = np.random.default_rng(0)
    policy = _random_policy(rng)
    path = tmp_path / "policy.npz"
    save_policy(path, policy)
    loaded = load_policy(path)
    obs = rng.normal(size=(5, observation.SIZE))
    law, again = PolicyLaw(policy, "truth"), PolicyLaw(loaded, "truth")
    for o in obs:
        np.testing.assert_array_equal(law(o), again(o))
        assert np.all((law(o) >= 0) & (law(o) <= MAX_PA))  # tanh output: within the range
    assert not np.allclose(law(obs[0]), law(obs[1]))


def _arrays(policy: MlpPolicy) -> dict:
    out = {"format": np.array(FORMAT), "observation_layout": np.array(policy.observation_layout),
           "observation_source": np.array(policy.observation_source), "action_unit": np.array(policy.action_unit),
           "activation": np.array(policy.activation), "output_activation": np.array(policy.output_activation),
           "max_pressure_pa": np.array(policy.max_pressure_pa), "obs_mean": policy.obs_mean, "obs_std": policy.obs_std}
    for k, (w, b) in enumerate(zip(policy.weights, policy.biases)):
        out[f"W{k}"], out[f"b{k}"] = w, b
    return out


@pytest.mark.parametrize("change, match", [
    ({"W1": None}, "missing array 'W1'|array 'b1' after the last layer"),
    ({"b0": None}, "missing array 'b0'"),
    ({"obs_std": None}, "missing array 'obs_std'"),
    ({"W0": np.zeros((8, observation.SIZE - 1))}, r"W0 has shape \(8, 26\); need \(units, 27\)"),
    ({"W1": np.zeros((5, 8))}, r"W1 has shape \(5, 8\); need \(6, 8\)"),
    ({"b1": np.zeros(5)}, r"b1 has shape \(5,\); need \(6,\)"),
    ({"obs_std": np.zeros(observation.SIZE)}, "obs_std must be > 0"),
    ({"format": np.array("something/else")}, "format 'something/else'"),
    ({"activation": np.array("sigmoid")}, "activation 'sigmoid'; allowed"),
    ({"observation_layout": np.array("tip_m:3")}, "observation layout 'tip_m:3'"),
    ({"action_unit": np.array(3.0)}, "action_unit must be a string"),
])
def test_a_wrong_policy_file_is_a_one_line_error(tmp_path, change, match):
    arrays = _arrays(_random_policy(np.random.default_rng(1)))
    for name, value in change.items():
        if value is None:
            del arrays[name]
        else:
            arrays[name] = value
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(PolicyFileError, match=match) as info:
        load_policy(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_not_a_policy_file_and_the_wrong_observation_are_refused(tmp_path):
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(PolicyFileError, match="not an .npz policy file"):
        load_policy(tmp_path / "text.npz")
    with pytest.raises(PolicyFileError, match="no such file"):
        load_policy(tmp_path / "missing.npz")
    with pytest.raises(PolicyFileError, match="trained on observation 'truth', this loop gives 'sensors'"):
        PolicyLaw(_random_policy(np.random.default_rng(2), source="truth"), "sensors")
    law = PolicyLaw(_random_policy(np.random.default_rng(2), source="sensors"))
    with pytest.raises(Exception, match="observation must be 27 finite values"):
        law(np.zeros(26))


def _fitted_reach_policy(samples: int, seed: int) -> MlpPolicy:
    return fit_static_reach_policy(build_model(ARM), samples, seed, source="truth", max_pressure_pa=MAX_PA)


def test_a_policy_fitted_on_the_model_reaches_targets_through_the_chain(tmp_path):
    path = tmp_path / "reach.npz"
    save_policy(path, _fitted_reach_policy(120, seed=0))
    law = PolicyLaw(load_policy(path), "truth")
    env = ArmEnv("reach", observation="truth", action_unit="pa", chain=ArmChain(estimator_correction=False), **FILES)
    reached, vented = [], []
    for seed in range(3):
        obs, _ = env.reset(seed=100 + seed)
        target = obs[TARGET].astype(float)
        vented.append(np.linalg.norm(target - env.episode.arm.reading().tip_m))
        tips = []
        for _ in range(250):  # 2.5 s: slew and valves done, the swing decaying
            obs, _, terminated, _, info = env.step(law(obs).astype(np.float32))
            assert not terminated and "rejected" not in info
            tips.append(env.episode.arm.reading().tip_m)
        reached.append(np.linalg.norm(np.mean(tips[-100:], axis=0) - target))  # the swing's mean
    # open loop, fitted from 120 statics: 1-2 cm off (the inverse is not unique: 6 pressures,
    # 3 coordinates), against 9-15 cm vented
    assert all(r < 0.3 * v for r, v in zip(reached, vented)), (reached, vented)
    assert max(reached) < 0.025, reached


def test_the_fitted_policy_beats_a_policy_that_ignores_the_target():
    fitted = _fitted_reach_policy(120, seed=0)
    blind = replace(fitted, weights=(fitted.weights[0] * 0.0, fitted.weights[1]))
    model = build_model(ARM)
    rng = np.random.default_rng(5)
    errors = {"fitted": [], "blind": []}
    for _ in range(5):
        target = model.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m
        obs = np.zeros(observation.SIZE)
        obs[TARGET] = target
        for name, policy in (("fitted", fitted), ("blind", blind)):
            p = PolicyLaw(policy, "truth")(obs)
            errors[name].append(np.linalg.norm(model.static(p).tip_position_m - target))
    assert np.mean(errors["fitted"]) < 0.25 * np.mean(errors["blind"]), errors


def test_the_control_period_round_trips_and_a_wrong_one_is_refused(tmp_path):
    policy = replace(_random_policy(np.random.default_rng(3)), control_period_s=0.02)
    save_policy(tmp_path / "p.npz", policy)
    assert load_policy(tmp_path / "p.npz").control_period_s == 0.02
    arrays = _arrays(policy)  # written without the optional array: the environments' 10 ms
    np.savez(tmp_path / "old.npz", **arrays)
    assert load_policy(tmp_path / "old.npz").control_period_s == 0.01
    np.savez(tmp_path / "bad.npz", **arrays, control_period_s=np.array(0.0))
    with pytest.raises(PolicyFileError, match=r"bad.npz: control_period_s = 0.0: must be finite, > 0 and <= 1 s"):
        load_policy(tmp_path / "bad.npz")


def test_a_nodes_inputs_give_the_environments_observation_and_set_point():
    """PolicyInputs (what the controller node keeps of its topics) builds the observation the
    policy was trained on: fed the sensed values of an environment's arm, it gives the
    set-point the law gives on the environment's own observation, step after step."""
    law = PolicyLaw(_random_policy(np.random.default_rng(4), source="sensors"), "sensors")
    inputs = PolicyInputs(law, 6, max_age_s=0.5)
    assert inputs.missing(0.0) == "no string_pots yet"
    env = ArmEnv("reach", action_unit="pa", chain=ArmChain(estimator_correction=False), **FILES)
    obs, _ = env.reset(seed=9)
    target = obs[TARGET].astype(float)
    for step in range(20):
        r = env.episode.arm.reading()
        now = step * 0.01
        for name, value in (("string_pots", r.pot_lengths_m), ("pressures", r.readback_pa),
                            ("tip", r.estimated_tip_m), ("target", target)):
            inputs.offer(name, now, value)
        assert inputs.missing(now) is None
        expected = law(obs)
        setpoint = inputs.setpoint()
        np.testing.assert_allclose(setpoint, expected, rtol=1e-5, atol=1e-2)  # float32 observation
        obs, *_ = env.step(setpoint.astype(np.float32))
    assert inputs.missing(now + 0.6) == "string_pots 0.60 s old (> 0.5 s)"
    inputs.reset()
    np.testing.assert_array_equal(inputs.last_setpoint_pa, np.zeros(6))
