"""The learning environments (bha_ros.learn): gymnasium's checker, the chain, seeds, options."""
from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bha_ros.learn  # noqa: F401  (registers the ids)
from bha_ros.errors import BhaError
from bha_ros.learn import observation
from bha_ros.learn.env import ArmEnv
from bha_ros.learn.episode import FAULT_REWARD

ARM = "config/arm.yaml"
POTS = "config/string_pots.yaml"
FILES = {"arm_config": ARM, "pot_calibration": POTS}


def _field(obs: np.ndarray, name: str) -> np.ndarray:
    start = 0
    for field, n in observation.FIELDS:
        if field == name:
            return obs[start:start + n]
        start += n
    raise KeyError(name)


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # the "pa" action space, on purpose
@pytest.mark.parametrize("env_id, options", [
    ("bha_ros/Reach-v0", {}), ("bha_ros/Track-v0", {}),
    ("bha_ros/Reach-v0", {"action_unit": "pa", "observation": "truth", "randomise_spread": 0.1})])
def test_gymnasium_checker_passes(env_id, options):
    # correction off: the checker's dozens of random steps would each pay its static solves
    from bha_ros.sensed_arm import ArmChain
    env = gymnasium.make(env_id, chain=ArmChain(estimator_correction=False), **FILES, **options)
    check_env(env.unwrapped, skip_render_check=True)


def test_same_seed_same_episode_other_seed_another():
    env = ArmEnv("reach", observation="sensors", **FILES)
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, (15, 6)).astype(np.float32)

    def run(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            out.append(env.step(a)[0])
        return np.array(out)

    first, again, other = run(7), run(7), run(8)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(_field(first[0], "target_m"), _field(other[0], "target_m"))


def test_the_action_passes_the_gateway_slew_limit_and_valves():
    env = ArmEnv("reach", observation="truth", **FILES)
    env.reset(seed=0)
    arm = env.episode.arm
    full = np.ones(6, dtype=np.float32)  # 1.5 bar everywhere
    env.step(full)
    # the gateway's slew update at the start of the step had no time to move (as sampled_loop)
    np.testing.assert_array_equal(arm.reading().command_pa, 0.0)
    env.step(full)
    # then 1e6 Pa/s * 0.01 s per step; the valves lag behind the command
    np.testing.assert_allclose(arm.reading().command_pa, 1.0e4)
    assert np.all((arm.reading().pressures_pa > 0) & (arm.reading().pressures_pa < 1.0e4))
    np.testing.assert_allclose(arm.reading().setpoint_pa, 1.5e5)


def test_a_refused_setpoint_leaves_the_last_one_and_says_why():
    env = ArmEnv("reach", action_unit="pa", **FILES)
    env.reset(seed=0)
    env.step(np.full(6, 5.0e4, dtype=np.float32))
    bad = np.full(6, 5.0e4, dtype=np.float32)
    bad[2] = 2.0e5
    _, _, terminated, _, info = env.step(bad)
    assert "s1_b3" in info["rejected"] and "above max_pressure" in info["rejected"]
    np.testing.assert_array_equal(env.episode.arm.reading().setpoint_pa, np.full(6, 5.0e4))
    assert not terminated


def test_reward_is_the_true_tip_error_and_truth_observation_is_the_plant():
    env = ArmEnv("reach", observation="truth", **FILES)
    obs, _ = env.reset(seed=1)
    obs, reward, *_, info = env.step(np.zeros(6, dtype=np.float32))
    reading = env.episode.arm.reading()
    np.testing.assert_allclose(_field(obs, "tip_m"), reading.tip_m, atol=1e-6)
    error = np.linalg.norm(reading.tip_m - _field(obs, "target_m"))
    assert info["tip_error_m"] == pytest.approx(error, abs=1e-6)
    rate = 0.5  # the set-point went from 0 to half the range on every channel
    assert reward == pytest.approx(-error / 0.01 - 6 * rate**2, rel=1e-5)


def test_sensed_tip_follows_the_true_tip_within_the_estimators_error():
    env = ArmEnv("reach", observation="sensors", **FILES)
    env.episode.steps_per_episode = 1000
    env.reset(seed=2)
    action = np.array([0.3, -1, -1, -1, 0.0, -1], dtype=np.float32)
    sensed, true = [], []
    for _ in range(300):  # a step to about point B of docs/sensitivity.md; the arm swings for seconds
        obs, *_ = env.step(action)
        sensed.append(_field(obs, "tip_m"))
        true.append(env.episode.arm.reading().tip_m)
    # the estimator's filters average the swing: compare means over the last second
    mean_sensed, mean_true = np.mean(sensed[-100:], axis=0), np.mean(true[-100:], axis=0)
    assert np.linalg.norm(mean_sensed - mean_true) < 4e-3  # docs/validation.md: up to 3 mm
    assert np.linalg.norm(mean_true - [0.0, 0.0, 0.2018]) > 0.1  # and the arm did bend
    assert np.ptp(np.array(true)[-100:, 0]) > 3 * np.ptp(np.array(sensed)[-100:, 0])  # filtered


def test_an_episode_ends_by_truncation_after_its_time():
    env = ArmEnv("track", observation="truth", **FILES)
    env.episode.steps_per_episode = 5
    env.reset(seed=0)
    ends = [env.step(np.zeros(6, dtype=np.float32))[3] for _ in range(5)]
    assert ends == [False] * 4 + [True]


def test_a_plant_fault_terminates_with_the_fault_reward(monkeypatch):
    from bha_ros.model.health import NumericalFault
    env = ArmEnv("reach", **FILES)
    env.reset(seed=0)

    def broken(_pressures):
        raise NumericalFault("time step at t = 0.01 s: strain out of bounds")

    monkeypatch.setattr(env.episode.arm.plant, "step", broken)
    _, reward, terminated, truncated, info = env.step(np.zeros(6, dtype=np.float32))
    assert (reward, terminated, truncated) == (FAULT_REWARD, True, False)
    assert "strain" in info["fault"]


def test_randomisation_draws_plants_within_the_spread():
    env = ArmEnv("reach", randomise_spread=0.1, **FILES)
    factors = [env.reset(seed=s)[1]["parameter_factors"] for s in range(3)]
    values = np.array([list(f.values()) for f in factors])
    assert np.all(np.abs(values - 1.0) <= 0.1) and values.std() > 0.01
    assert env.episode.arm.plant.params.axial_stiffness_n_m == pytest.approx(
        env.episode.nominal_params.axial_stiffness_n_m * factors[-1]["bellows.axial_stiffness"])


@pytest.mark.parametrize("kwargs, match", [
    ({"observation": "camera"}, "observation source 'camera'"),
    ({"action_unit": "bar"}, "action_unit 'bar'"),
    ({"steps_per_action": 0}, "steps_per_action"),
    ({"randomise_spread": 1.5}, "spread"),
    ({"colour": "red"}, "unknown environment option 'colour'"),
])
def test_bad_options_are_one_line_errors(kwargs, match):
    with pytest.raises(BhaError, match=match):
        ArmEnv("reach", **FILES, **kwargs).reset(seed=0)


@pytest.mark.parametrize("corrected", [False, True])
def test_the_arms_tip_is_the_estimators(corrected):
    from bha_ros.estimation.estimator import EstimatorConfig, estimate
    env = ArmEnv("reach", **FILES)
    env.reset(seed=4)
    for _ in range(30):
        env.step(np.array([0.2, -1, -0.5, -1, 0.4, -1], dtype=np.float32))
    arm = env.episode.arm
    correction = arm.correction if corrected else None
    assert correction is not None or not corrected
    lengths = arm.pot_lengths_m
    expected = estimate(lengths, EstimatorConfig(arm.offsets_m, np.zeros(6), 0.0, 0.0), correction).plate_poses[-1, :3]
    np.testing.assert_allclose(arm.tip_from_lengths(lengths, correction), expected, atol=1e-12)


def test_track_targets_are_reachable_on_the_model():
    from scipy.optimize import least_squares

    from bha_ros.learn.tasks import TrackTask
    from bha_ros.model.build import build_model
    model = build_model(ARM)
    task = TrackTask(radius_m=(0.04, 0.04))  # the largest radius drawn
    task.reset(np.random.default_rng(0), model)
    for time_s in (0.0, 1.0, 2.0):
        target = task.target_m(time_s)
        fit = least_squares(lambda x, t=target: (model.static(x * 1.5e5).tip_position_m - t) * 1e3,
                            np.full(6, 0.4), bounds=(0.0, 1.0), max_nfev=40, diff_step=1e-3)
        assert np.max(np.abs(fit.fun)) < 0.5, (time_s, fit.fun)  # mm
