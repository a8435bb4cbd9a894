"""examples/train_reach_sb3.py's export: the policy file acts as the trained PPO actor does.

Stable-Baselines3 is an optional extra (not installed by `make setup`): without it this test
is reported as skipped, not passed."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="optional extra: pip install stable-baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

from bha_ros.learn.policy import PolicyLaw, load_policy  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "train_reach_sb3.py"


def _example():
    spec = importlib.util.spec_from_file_location("train_reach_sb3", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules["train_reach_sb3"] = module
    spec.loader.exec_module(module)
    return module


def test_the_exported_file_gives_the_ppo_actors_set_points(tmp_path):
    ex = _example()
    envs = VecNormalize(DummyVecEnv([lambda: ex.make_env(0)]), norm_reward=False)
    model = PPO("MlpPolicy", envs, n_steps=64, batch_size=32, policy_kwargs={"net_arch": [16, 16]}, seed=1)
    model.learn(total_timesteps=128)  # enough to move the weights and the normalisation off their start
    path = tmp_path / "ppo.npz"
    ex.export(model, envs, path)
    law = PolicyLaw(load_policy(path), "sensors")
    assert load_policy(path).control_period_s == pytest.approx(0.05)
    env = ex.make_env(3)
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        raw, _ = model.predict(envs.normalize_obs(obs[None]), deterministic=True)
        expected = (np.tanh(raw[0]) + 1.0) * 0.5 * 1.5e5  # the env's tanh, then the normalised action's Pa
        np.testing.assert_allclose(law(obs), expected, rtol=1e-5, atol=1.0)  # float32 network, Pa
        obs, *_ = env.step(raw[0])
