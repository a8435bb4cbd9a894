"""Train a reaching policy with Stable-Baselines3 (PPO) on the suite's arm, export it as a policy file.

Stable-Baselines3 and torch are an optional extra, not needed by `make test`:

    pip install stable-baselines3          # pulls torch
    python examples/train_reach_sb3.py --out reach_ppo.npz [--timesteps 200000]
    bha bringup --policy reach_ppo.npz     # then send targets on /bha/tip_target

The environment is `bha_ros/Reach-v0` (docs/learning.md) as the arm will run it: the sensors'
observation (pots, read-back, the estimator's tip), the gateway's check and slew limit, the
valves; one action held for 5 model steps (50 ms; the policy file says so, and the
controller node runs it at that period). The estimator's model correction is off while
training (50 times cheaper; the estimate differs from the node's default by the
correction, a few mm). PPO's Gaussian actions go through tanh before the environment, so
the exported network ends in tanh and its set-points stay inside 0..1.5 bar (the gateway
refuses others). Observations are normalised by VecNormalize; its mean and standard
deviation go into the file (its clip at 10 standard deviations does not).

It prints JSON: training time (wall and CPU), the success rate (final true tip within
--success-mm of the target) and final errors of the trained policy over --episodes seeded
test episodes, beside two baselines on the same episodes: the statics-fitted policy of
bha_ros.learn.statics_fit and a constant 0.5 bar.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bha_ros.learn import observation  # noqa: E402
from bha_ros.learn.env import ArmEnv  # noqa: E402
from bha_ros.learn.policy import MlpPolicy, PolicyLaw, save_policy  # noqa: E402
from bha_ros.learn.statics_fit import fit_static_reach_policy  # noqa: E402
from bha_ros.model.build import build_model  # noqa: E402
from bha_ros.sensed_arm import ArmChain  # noqa: E402

FILES = {"arm_config": ROOT / "config/arm.yaml", "pot_calibration": ROOT / "config/string_pots.yaml"}
STEPS_PER_ACTION = 5           # 50 ms per action
ACTION_BOUND = 3.0             # PPO's actions are clipped here, then squashed by tanh
MAX_PRESSURE_PA = 1.5e5


class TanhActions(gym.ActionWrapper):
    """The environment's normalised action is tanh of the agent's (bounded, smooth)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.action_space = gym.spaces.Box(-ACTION_BOUND, ACTION_BOUND, (6,), dtype=np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        return np.tanh(action).astype(np.float32)


def make_env(seed: int = 0) -> gym.Env:
    env = ArmEnv("reach", chain=ArmChain(estimator_correction=False), steps_per_action=STEPS_PER_ACTION, **FILES)
    env.reset(seed=seed)
    return TanhActions(env)


def env_factory(seed: int) -> Callable[[], gym.Env]:
    return lambda: make_env(seed)


def export(model, normalize, path: Path) -> MlpPolicy:
    """The PPO actor's deterministic action, tanh-squashed, as a bha_ros.mlp_policy/1 file."""
    import torch

    layers = [m for m in model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    layers.append(model.policy.action_net)
    weights = tuple(layer.weight.detach().cpu().numpy().astype(float) for layer in layers)
    biases = tuple(layer.bias.detach().cpu().numpy().astype(float) for layer in layers)
    policy = MlpPolicy(weights, biases, "tanh", "tanh", normalize.obs_rms.mean.astype(float),
                       np.sqrt(normalize.obs_rms.var + normalize.epsilon).astype(float), "sensors", "normalised",
                       MAX_PRESSURE_PA, control_period_s=0.01 * STEPS_PER_ACTION)
    save_policy(path, policy)
    return policy


def evaluate(act, episodes: int, success_m: float) -> dict:
    """Final true-tip errors of `act(obs) -> set-point Pa` on seeded Reach episodes."""
    env = ArmEnv("reach", chain=ArmChain(estimator_correction=False), steps_per_action=STEPS_PER_ACTION,
                 action_unit="pa", **FILES)
    finals = []
    for k in range(episodes):
        obs, _ = env.reset(seed=10_000 + k)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(np.asarray(act(obs), dtype=np.float32))
            done = terminated or truncated
        finals.append(info["tip_error_m"])
    finals_mm = np.array(finals) * 1e3
    return {"success_rate": float(np.mean(finals_mm < success_m * 1e3)),
            "final_error_mm": {"median": round(float(np.median(finals_mm)), 1),
                               "mean": round(float(finals_mm.mean()), 1), "max": round(float(finals_mm.max()), 1)}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="policy file to write (.npz)")
    ap.add_argument("--timesteps", type=int, default=200_000, help="PPO actions (each 5 model steps)")
    ap.add_argument("--envs", type=int, default=4, help="environments stepped per PPO rollout")
    ap.add_argument("--episodes", type=int, default=20, help="test episodes")
    ap.add_argument("--success-mm", type=float, default=20.0, help="success: final tip error below this, mm")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ImportError as exc:
        print(f"train_reach_sb3: needs {exc.name} (pip install stable-baselines3)", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    envs = VecNormalize(DummyVecEnv([env_factory(a.seed + i) for i in range(a.envs)]), norm_reward=False)
    model = PPO("MlpPolicy", envs, n_steps=512, batch_size=256, learning_rate=3e-4, gamma=0.98,
                policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]}}, seed=a.seed, verbose=0)
    wall, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=a.timesteps)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    policy = export(model, envs, a.out)
    trained = PolicyLaw(policy, "sensors")
    statics = PolicyLaw(fit_static_reach_policy(build_model(FILES["arm_config"]), 1000, seed=a.seed), "sensors")
    hold = np.full(6, 0.5e5)
    report = {
        "timesteps": a.timesteps, "model_steps": a.timesteps * STEPS_PER_ACTION,
        "training_wall_s": round(wall, 1), "training_cpu_s": round(cpu, 1),
        "policy_file": str(a.out), "success_mm": a.success_mm, "test_episodes": a.episodes,
        "ppo": evaluate(trained, a.episodes, a.success_mm * 1e-3),
        "statics_fit_baseline": evaluate(statics, a.episodes, a.success_mm * 1e-3),
        "constant_0.5_bar": evaluate(lambda obs: hold, a.episodes, a.success_mm * 1e-3),
        "observation": observation.LAYOUT,
    }
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
