"""N arms stepped together as one gymnasium vector environment.

    import gymnasium, bha_ros.learn
    envs = gymnasium.make_vec("bha_ros/Reach-v0", num_envs=16, vectorization_mode="vector_entry_point")
    # or bha_ros.learn.vector_env.ArmVectorEnv(16, task="reach", ...)

Each arm is an ArmEpisode (the single environment's), in one process: no worker processes,
no pickling, one call steps all N. The arms' episodes end independently; an arm whose
episode ended is reset by the next `step` instead of stepped (gymnasium's next-step
autoreset: its reward there is 0, its terminated and truncated False).

The plants: with one set of parameters for all arms (no `randomise_spread`) the N model
steps of a vector step are one compiled call (bha_ros.model.full.arms.ArmBatch, bit for bit
each arm's own `FullArmModel.step`); randomised plants differ, and each steps on its own
(`batched=False` forces that too). The gateway check, slew limiter, valves, sensors and
estimator around the plant are each arm's own (numpy on six channels); bench/learn_throughput.py
measures where the time goes.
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
from bha_ros.learn.episode import PLANT_FAULTS, ArmEpisode, episode_options
from bha_ros.learn.tasks import Task
from bha_ros.model.full.arms import ArmBatch
from bha_ros.sensed_arm import ArmChain, PlantOutput


class ArmVectorEnv(VectorEnv):
    """`num_envs` arms of one task (module docstring); the other keyword arguments as
    bha_ros.learn.env.ArmEnv's. `render_mode` is accepted for gymnasium.make_vec and must be
    None. batched: step the plants in one compiled call where they share their parameters."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, task: str | Task = "reach", arm_config: str | Path | None = None,
                 pot_calibration: str | Path | None = None, chain: ArmChain | None = None,
                 render_mode: str | None = None, batched: bool = True, **options: Any) -> None:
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
        shared = opts.randomise_spread is None
        self.batch = ArmBatch([e.arm.plant for e in self.episodes]) if batched and shared else None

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
            self._obs[i], info = self._reset_arm(i, episode)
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
        stepping = ~self._ended
        if self.batch is None:
            results = {int(i): self.episodes[i].step(a[i]) for i in np.flatnonzero(stepping)}
        else:
            results = self._step_batched(a, stepping)
        for i, episode in enumerate(self.episodes):
            if self._ended[i]:
                self._obs[i], info = self._reset_arm(i, episode)
            else:
                self._obs[i], rewards[i], terminated[i], truncated[i], info = results[i]
            infos = self._add_info(infos, info, i)
        self._ended = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos

    def _reset_arm(self, i: int, episode: ArmEpisode) -> tuple[np.ndarray, dict]:
        obs, info = episode.reset(self._rngs[i])
        if self.batch is not None:
            self.batch.load(i, episode.arm.plant)  # a fresh plant each episode
        return obs, info

    def _step_batched(self, actions: np.ndarray, stepping: np.ndarray) -> dict[int, tuple]:
        """ArmEpisode.step of every stepping arm, the plants' steps one batch call per model
        step (the same steps, in the same order per arm)."""
        assert self.batch is not None
        arms = [e.arm for e in self.episodes]
        begun = {int(i): self.episodes[i].begin(actions[i]) for i in np.flatnonzero(stepping)}
        faults: dict[int, str] = {}
        pressures = np.zeros((self.num_envs, 6))
        for _ in range(self.episodes[0].options.steps_per_action):
            active = stepping.copy()
            active[list(faults)] = False
            for i in np.flatnonzero(active):
                pressures[i] = arms[i].begin_step()
            errors = self.batch.step(pressures, active)
            for i in np.flatnonzero(active):
                error = errors[i]
                if error is None:
                    arms[i].end_step(pressures[i], PlantOutput(self.batch.lengths_m[i].copy(),
                                                               self.batch.tips_m[i].copy()))
                elif isinstance(error, PLANT_FAULTS):
                    faults[int(i)] = str(error)
                else:
                    raise error  # bad pressures: what the arm's own plant.step raises
        return {i: self.episodes[i].finish(info, faults.get(i)) for i, info in begun.items()}
