"""The vector environment (bha_ros.learn.vector_env): N arms, each the single environment's."""
from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import bha_ros.learn  # noqa: F401  (registers the ids)
from bha_ros.errors import BhaError
from bha_ros.learn.env import ArmEnv
from bha_ros.learn.vector_env import ArmVectorEnv
from bha_ros.sensed_arm import ArmChain

FILES = {"arm_config": "config/arm.yaml", "pot_calibration": "config/string_pots.yaml"}
CHAIN = ArmChain(estimator_correction=False)


def test_each_arm_of_the_vector_is_the_single_environment_with_its_seed():
    envs = ArmVectorEnv(3, "reach", chain=CHAIN, **FILES)
    single = ArmEnv("reach", chain=CHAIN, **FILES)
    actions = np.random.default_rng(0).uniform(-1, 1, (8, 3, 6)).astype(np.float32)
    obs, _ = envs.reset(seed=10)
    assert obs.shape == (3, 27) and envs.observation_space.contains(obs)
    trace = [obs]
    for a in actions:
        obs, rewards, terminated, truncated, infos = envs.step(a)
        trace.append(obs)
    assert rewards.shape == (3,) and not terminated.any() and infos["tip_error_m"].shape == (3,)
    for i in range(3):
        one = [single.reset(seed=10 + i)[0]] + [single.step(a[i])[0] for a in actions]
        np.testing.assert_array_equal(np.array(trace)[:, i], np.array(one))
    assert not np.array_equal(trace[-1][0], trace[-1][1])


def test_an_ended_arm_is_reset_on_the_next_step_the_others_go_on():
    envs = ArmVectorEnv(2, "track", chain=CHAIN, observation="truth", **FILES)
    envs.reset(seed=0)
    envs.episodes[0].steps_per_episode = 2
    zero = np.zeros((2, 6), dtype=np.float32)
    envs.step(zero)
    _, _, _, truncated, _ = envs.step(zero)
    assert truncated.tolist() == [True, False]
    obs, rewards, terminated, truncated, _ = envs.step(zero)
    assert rewards[0] == 0.0 and not truncated.any() and not terminated.any()
    assert envs.episodes[0].arm.time_s == 0.0 and envs.episodes[1].arm.time_s == pytest.approx(0.03)


def test_make_vec_builds_it_from_the_registered_id():
    envs = gymnasium.make_vec("bha_ros/Reach-v0", num_envs=2, vectorization_mode="vector_entry_point",
                              chain=CHAIN, **FILES)
    assert isinstance(envs.unwrapped, ArmVectorEnv) and envs.num_envs == 2
    obs, _ = envs.reset(seed=1)
    assert obs.shape == (2, 27)


def test_bad_vector_input_is_a_one_line_error():
    envs = ArmVectorEnv(2, "reach", chain=CHAIN, **FILES)
    envs.reset(seed=0)
    with pytest.raises(BhaError, match=r"actions must be \(2, 6\), got shape \(6,\)"):
        envs.step(np.zeros(6))
    with pytest.raises(BhaError, match="num_envs = 0"):
        ArmVectorEnv(0, "reach", **FILES)


def test_the_batched_plants_step_as_the_arms_own_and_randomised_plants_step_alone():
    batched = ArmVectorEnv(3, "track", chain=CHAIN, observation="truth", steps_per_action=2, **FILES)
    alone = ArmVectorEnv(3, "track", chain=CHAIN, observation="truth", steps_per_action=2, batched=False, **FILES)
    assert batched.batch is not None and alone.batch is None
    actions = np.random.default_rng(3).uniform(-1, 1, (6, 3, 6)).astype(np.float32)
    one, two = [batched.reset(seed=4)[0]], [alone.reset(seed=4)[0]]
    for a in actions:
        one.append(batched.step(a)[0])
        two.append(alone.step(a)[0])
    np.testing.assert_array_equal(np.array(one), np.array(two))
    assert ArmVectorEnv(2, "reach", chain=CHAIN, randomise_spread=0.1, **FILES).batch is None
