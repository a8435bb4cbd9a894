"""A reaching policy fitted on the model's statics: a policy file without reinforcement learning.

Random pressures (0..`max_sample_pa` per bellows, the Reach task's range) give static tips;
an MLP maps the target to the set-point: random tanh features of the (normalised) target, the
output layer by least squares, fitted in the output tanh's argument so the set-point stays
inside 0..max_pressure (the gateway's range). It reads only `target_m`: an open-loop
inverse of the statics (six pressures for three coordinates; from 1000 samples, about 5 s,
the static tip lands 0.5-3 cm from a target, about 1 cm typically; from 120, 1-6 cm),
enough to show a policy driving the arm through the gateway, and a baseline for a trained
policy.
"""
from __future__ import annotations

import numpy as np

from bha_ros.learn import observation
from bha_ros.learn.policy import MlpPolicy
from bha_ros.model.interface import ArmModel

TARGET = slice(15, 18)  # target_m in observation.FIELDS
assert [name for name, _ in observation.FIELDS][3] == "target_m"
# The action's tanh argument is fitted up to this (arctanh(+-1) is infinite).
_ACTION_LIMIT = 0.97


def fit_static_reach_policy(model: ArmModel, samples: int, seed: int, source: str = "sensors",
                            max_pressure_pa: float = 1.5e5, max_sample_pa: float = 1.0e5,
                            hidden: int = 40) -> MlpPolicy:
    """The policy of the module docstring, fitted on `samples` static solves of `model`.

    `source` is the observation it declares (it reads only the target, which both give);
    `max_pressure_pa` is what the normalised action's 1 stands for (the gateway's limit).
    """
    if samples < hidden + 1:
        raise ValueError(f"samples = {samples}: need more than hidden = {hidden} for the least squares")
    rng = np.random.default_rng(seed)
    pressures = rng.uniform(0.0, max_sample_pa, (samples, 6))
    tips = np.array([model.static(p).tip_position_m for p in pressures])
    mean = np.zeros(observation.SIZE)
    std = np.ones(observation.SIZE)
    mean[TARGET], std[TARGET] = tips.mean(axis=0), tips.std(axis=0)
    w0 = np.zeros((hidden, observation.SIZE))
    w0[:, TARGET] = rng.normal(0.0, 0.7, (hidden, 3))
    b0 = rng.normal(0.0, 0.5, hidden)
    features = np.tanh(((tips - mean[TARGET]) / std[TARGET]) @ w0[:, TARGET].T + b0)
    design = np.hstack([features, np.ones((samples, 1))])
    actions = np.arctanh(np.clip(pressures / max_pressure_pa * 2.0 - 1.0, -_ACTION_LIMIT, _ACTION_LIMIT))
    solution, *_ = np.linalg.lstsq(design, actions, rcond=None)
    return MlpPolicy((w0, solution[:-1].T.copy()), (b0, solution[-1].copy()), "tanh", "tanh",
                     mean, std, source, "normalised", max_pressure_pa)
