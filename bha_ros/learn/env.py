"""`bha_ros/Reach-v0` and `bha_ros/Track-v0`: one simulated arm as a gymnasium environment.

    import gymnasium, bha_ros.learn
    env = gymnasium.make("bha_ros/Reach-v0", observation="truth", randomise_spread=0.1)

The arm, the action, the observation, the reward and the episode's end: docs/learning.md.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from bha_ros.errors import BhaError
from bha_ros.learn import observation
from bha_ros.learn.episode import ArmEpisode, EpisodeOptions, episode_options
from bha_ros.learn.tasks import ReachTask, Task, TrackTask
from bha_ros.model.build import build_model
from bha_ros.model.full.model import FullArmModel
from bha_ros.sensed_arm import ArmChain, SensedArm
from bha_ros.sensors.calibration_file import load_pot_calibration
from bha_ros.share import share_config

TASKS = {"reach": ReachTask, "track": TrackTask}


def make_task(task: str | Task) -> Task:
    if isinstance(task, str):
        if task not in TASKS:
            raise BhaError(f"task {task!r}: allowed {', '.join(TASKS)}")
        return TASKS[task]()
    return task


def make_episode(task: str | Task = "reach", arm_config: str | Path | None = None,
                 pot_calibration: str | Path | None = None, chain: ArmChain | None = None,
                 options: EpisodeOptions | None = None) -> ArmEpisode:
    """An ArmEpisode on the full model of `arm_config` (default: the installed
    config/arm.yaml) with gravity, pots calibrated by `pot_calibration` (default: the
    installed config/string_pots.yaml).

    Raises:
        BhaError / ConfigError: a file is missing or not valid, the config's model is not
            `full`, or an option is not allowed.
    """
    config = Path(arm_config) if arm_config is not None else share_config("arm.yaml")
    plant = build_model(config)
    if not isinstance(plant, FullArmModel):
        raise BhaError(f"{config}: model must be 'full' for learning (the estimator and the batch need it)")
    calibration = load_pot_calibration(pot_calibration if pot_calibration is not None
                                       else share_config("string_pots.yaml"))
    chain = chain or ArmChain()
    max_pa = min(chain.max_pressure_pa, float(plant.params.max_pressure_pa))
    if max_pa != chain.max_pressure_pa:
        raise BhaError(f"gateway max_pressure {chain.max_pressure_pa:g} Pa is above the model's "
                       f"{plant.params.max_pressure_pa:g} Pa ({config})")
    estimator = FullArmModel(plant.params, gravity=True)
    arm = SensedArm(plant, estimator, calibration, chain)
    return ArmEpisode(arm, make_task(task), options or EpisodeOptions())


def action_space(unit: str, max_pressure_pa: float) -> spaces.Box:
    """The action space of one arm: six set-points, -1..1 or 0..max Pa (float32)."""
    if unit == "normalised":
        return spaces.Box(-1.0, 1.0, (6,), dtype=np.float32)
    return spaces.Box(0.0, np.float32(max_pressure_pa), (6,), dtype=np.float32)


class ArmEnv(gym.Env[np.ndarray, np.ndarray]):
    """One arm (module docstring). Keyword arguments: those of `make_episode` and of
    EpisodeOptions (observation, action_unit, steps_per_action, randomise_spread)."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, task: str | Task = "reach", arm_config: str | Path | None = None,
                 pot_calibration: str | Path | None = None, chain: ArmChain | None = None,
                 **options: Any) -> None:
        self.episode = make_episode(task, arm_config, pot_calibration, chain, episode_options(**options))
        self.action_space = action_space(self.episode.options.action_unit, self.episode.max_pressure_pa)
        self.observation_space = observation.space()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return self.episode.reset(self.np_random)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        return self.episode.step(action)
