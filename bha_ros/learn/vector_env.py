"""N arms stepped together as one gymnasium vector environment.

    import gymnasium, bha_ros.learn
    envs = gymnasium.make_vec("bha_ros/Reach-v0", num_envs=16, vectorization_mode="vector_entry_point")
    # or bha_ros.learn.vector_env.ArmVectorEnv(16, task="reach", ...)

Each arm is an ArmEpisode (the single environment's), in one process: no worker processes,
no pickling, one call steps all N. The arms' episodes end independently; an arm whose
episode ended is reset by the next `step` instead of stepped (gymnasium's next-step
autoreset: its reward there is 0, its terminated and truncated False).

Where the time goes (bench/learn_throughput.py measures it): each arm's model step is one
compiled call of the full model's public `step`; the gateway check, slew limiter, valves,
sensors and estimator around it are numpy on six channels. The full model has no entry
point that steps many arms' states in one compiled call (bha_ros/model/batch.py runs whole
sequences one after another), so N arms cost N model calls per step.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from bha_ros.errors import BhaError
from bha_ros.learn import observation
from bha_ros.learn.env import action_space, make_episode
from bha_ros.learn.episode import episode_options
from bha_ros.learn.tasks import Task
from bha_ros.sensed_arm import ArmChain


class ArmVectorEnv(VectorEnv):
    """`num_envs` arms of one task (module docstring); the other keyword arguments as
    bha_ros.learn.env.ArmEnv's. `render_mode` is accepted for gymnasium.make_vec and must be
    None."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, task: str | Task = "reach", arm_config: str | Path | None = None,
                 pot_calibration: str | Path | None = None, chain: ArmChain | None = None,
                 render_mode: str | None = None, **options: Any) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise BhaError(f"num_envs = {num_envs!r}: must be a whole number >= 1")
        if render_mode is not None:
            raise BhaError(f"render_mode {render_mode!r}: these environments do not render")
        opts = episode_options(**options)
        if not isinstance(task, str):
            raise BhaError("a vector environment takes its task by name (each arm needs its own)")
        self.episodes = [make_episode(task, arm_config, pot_calibration, chain, opts) for _ in range(num_envs)]
        self.num_envs = num_envs
        self.single_action_space = action_space(opts.action_unit, self.episodes[0].max_pressure_pa)
        self.single_observation_space = observation.space()
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._obs = np.zeros((num_envs, observation.SIZE), dtype=np.float32)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._rngs: list[np.random.Generator] = []

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Every arm from rest; arm i's generator is seeded from `seed` + i (or seed[i])."""
        seeds = seed if isinstance(seed, list) else [None if seed is None else seed + i for i in range(self.num_envs)]
        if len(seeds) != self.num_envs:
            raise BhaError(f"{len(seeds)} seeds for {self.num_envs} arms")
        if seed is not None or not self._rngs:
            self._rngs = [np.random.default_rng(s) for s in seeds]
        infos: dict[str, Any] = {}
        for i, episode in enumerate(self.episodes):
            self._obs[i], info = episode.reset(self._rngs[i])
            infos = self._add_info(infos, info, i)
        self._ended[:] = False
        return self._obs.copy(), infos

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every arm with its row of `actions` ((num_envs, 6)); reset the ones whose
        episode ended at the previous step."""
        a = np.asarray(actions)
        if a.shape != (self.num_envs, 6):
            raise BhaError(f"actions must be ({self.num_envs}, 6), got shape {a.shape}")
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        for i, episode in enumerate(self.episodes):
            if self._ended[i]:
                self._obs[i], info = episode.reset(self._rngs[i])
            else:
                self._obs[i], rewards[i], terminated[i], truncated[i], info = episode.step(a[i])
            infos = self._add_info(infos, info, i)
        self._ended = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos
