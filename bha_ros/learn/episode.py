"""One arm's episode: action in, observation, reward and the episode's end out.

Shared by the single environment (env.py) and the vector environment (vector_env.py), so
both step the same arm the same way. Reward, termination and the action's scaling are
documented in docs/learning.md; the constants here are the ones it names.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.learn import observation
from bha_ros.learn.randomise import randomised
from bha_ros.learn.tasks import Task
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.newton import ConvergenceError
from bha_ros.model.health import NumericalFault
from bha_ros.sensed_arm import SensedArm

ACTION_UNITS = ("normalised", "pa")
# reward = -|tip - target| / REWARD_LENGTH_M - RATE_WEIGHT * |d setpoint / max|^2 per step
REWARD_LENGTH_M = 0.01
RATE_WEIGHT = 1.0
# a step the plant cannot take (Newton failure, a state outside the model's bounds) ends
# the episode with this reward
FAULT_REWARD = -100.0
PLANT_FAULTS = (ConvergenceError, NumericalFault)


@dataclass(frozen=True)
class EpisodeOptions:
    """observation: "sensors" or "truth" (bha_ros.learn.observation); action_unit:
    "normalised" (-1..1 mapped linearly to 0..max_pressure) or "pa"; steps_per_action: model
    steps (dt_s each) one action is held for; randomise_spread: None, or the relative
    half-width of the plant's parameter factors drawn at every reset (learn/randomise.py)."""

    observation: str = "sensors"
    action_unit: str = "normalised"
    steps_per_action: int = 1
    randomise_spread: float | None = None

    def __post_init__(self) -> None:
        observation.check_source(self.observation)
        if self.action_unit not in ACTION_UNITS:
            raise BhaError(f"action_unit {self.action_unit!r}: allowed {', '.join(ACTION_UNITS)}")
        if not (isinstance(self.steps_per_action, int) and self.steps_per_action >= 1):
            raise BhaError(f"steps_per_action = {self.steps_per_action!r}: must be a whole number >= 1")


def episode_options(**options: Any) -> EpisodeOptions:
    """EpisodeOptions from keyword arguments, an unknown name refused by name."""
    known = [f.name for f in fields(EpisodeOptions)]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise BhaError(f"unknown environment option {unknown[0]!r}; allowed: {', '.join(known)}")
    return EpisodeOptions(**options)


def setpoint_pa(action: np.ndarray, unit: str, max_pressure_pa: float) -> np.ndarray:
    """The set-point (Pa) an action asks for: normalised -1..1 -> 0..max linearly, or Pa as
    given. Out-of-range values are passed on as they are: the gateway's check refuses them."""
    a = np.asarray(action, dtype=float).reshape(-1)
    return (a + 1.0) * (0.5 * max_pressure_pa) if unit == "normalised" else a


class ArmEpisode:
    """A SensedArm with a task: `reset` and `step` in the terms of gymnasium.Env."""

    def __init__(self, arm: SensedArm, task: Task, options: EpisodeOptions) -> None:
        self.arm = arm
        self.task = task
        self.options = options
        self.nominal_params = arm.plant.params
        # Every episode starts from a copy of the plant as built: its static solves start
        # from its last solution, so a reused plant would make an episode depend (by the
        # solver's tolerance) on the ones before it, and a seed would not repeat it exactly.
        self._pristine_plant = copy.deepcopy(arm.plant)
        self.gravity = bool(np.any(arm.plant.gravity_base))
        self.max_pressure_pa = arm.max_pressure_pa
        self.steps_per_episode = max(1, int(round(task.episode_s / (arm.dt_s * options.steps_per_action))))
        self._steps = 0

    def reset(self, rng: np.random.Generator) -> tuple[np.ndarray, dict]:
        info: dict = {}
        if self.options.randomise_spread is not None:
            params, factors = randomised(self.nominal_params, rng, self.options.randomise_spread)
            plant = FullArmModel(params, gravity=self.gravity)
            info["parameter_factors"] = factors
        else:
            plant = copy.deepcopy(self._pristine_plant)
        self.task.reset(rng, plant)
        reading = self.arm.reset(rng, plant)
        self._steps = 0
        self._last_setpoint = reading.setpoint_pa
        return self._observe(reading), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        info = self.begin(action)
        fault = None
        try:
            for _ in range(self.options.steps_per_action):
                self.arm.step()
        except PLANT_FAULTS as exc:
            fault = str(exc)
        return self.finish(info, fault)

    def begin(self, action: np.ndarray) -> dict:
        """The first part of `step`: the action offered to the gateway's check; the step's
        info so far. Then the arm's steps_per_action steps, then `finish`."""
        info: dict = {}
        rejection = self.arm.command(setpoint_pa(action, self.options.action_unit, self.max_pressure_pa))
        if rejection is not None:
            info["rejected"] = rejection.message
        return info

    def finish(self, info: dict, fault: str | None) -> tuple[np.ndarray, float, bool, bool, dict]:
        """The last part of `step`, after the arm's steps (`fault`: why the plant could not
        take one, else None): observation, reward, terminated, truncated, info."""
        arm = self.arm
        if fault is not None:
            info["fault"] = fault
        self._steps += 1
        reading = arm.reading()
        error = float(np.linalg.norm(reading.tip_m - self.task.target_m(arm.time_s)))
        rate = (reading.setpoint_pa - self._last_setpoint) / self.max_pressure_pa
        self._last_setpoint = reading.setpoint_pa
        reward = FAULT_REWARD if fault else -error / REWARD_LENGTH_M - RATE_WEIGHT * float(rate @ rate)
        info["tip_error_m"] = error
        truncated = fault is None and self._steps >= self.steps_per_episode
        return self._observe(reading), reward, fault is not None, truncated, info

    def _observe(self, reading) -> np.ndarray:
        return observation.observe(reading, self.task.target_m(self.arm.time_s), self.options.observation,
                                   self.max_pressure_pa)
