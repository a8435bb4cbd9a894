"""Babbling without ROS: simulated arms in this process or on a Dask cluster (`bha babble --offline`).

Each arm is a SensedArm (bha_ros.sensed_arm: the gateway's check and slew limit, valves, the
full model, sensors, the estimator with its model correction, as the suite runs them) with
its own babbler (bha_ros.learn.babble) seeded `seed + arm`; one row per hold goes into the
samples, as `bha babble` on a suite writes them (the true tip from the plant). Arms are
independent: they run one after another here, or one task per arm on the workers of a Dask
scheduler (`dask_address`), with the same rows either way.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from bha_ros.learn.babble import make_babbler
from bha_ros.learn.babble_samples import BabbleSamples
from bha_ros.learn.env import make_episode
from bha_ros.model.interface import ArmModel

GOALS = 60  # static solves for goal babbling's goal set (as the command on a suite)


def goal_set(model: ArmModel, max_pressure_pa: float, rng: np.random.Generator, count: int = GOALS) -> np.ndarray:
    """Goal babbling's goals: the model's static tips at `count` random pressures in 0..max."""
    return np.array([model.static(p).tip_position_m for p in rng.uniform(0.0, max_pressure_pa, (count, 6))])


def babble_arm(arm_index: int, mode: str, seed: int, duration_s: float, hold_s: float, max_pressure_pa: float,
               arm_config: str | Path | None = None, pot_calibration: str | Path | None = None) -> list[tuple]:
    """One simulated arm babbling for `duration_s` (s, simulated): its rows as
    (time_s, arrays by name) of BabbleSamples, each tagged with `arm_index`."""
    episode = make_episode("reach", arm_config, pot_calibration)
    arm = episode.arm
    rng = np.random.default_rng(seed + arm_index)
    goals = goal_set(arm.plant, max_pressure_pa, rng) if mode == "goal" else None
    babbler = make_babbler(mode, rng, max_pressure_pa, goals)
    arm.reset(rng)
    steps_per_hold = max(1, int(round(hold_s / arm.dt_s)))
    samples = BabbleSamples(mode, seed)
    for _ in range(max(1, int(round(duration_s / hold_s)))):
        setpoint = babbler.next_setpoint()
        arm.command(setpoint)
        for _ in range(steps_per_hold):
            arm.step()
        r = arm.reading()
        babbler.observe(setpoint, r.tip_m)
        samples.add(arm.time_s, setpoint_pa=setpoint, pressure_pa=r.readback_pa, pot_lengths_m=r.pot_lengths_m,
                    tip_estimate_m=r.estimated_tip_m, tip_true_m=r.tip_m, goal_m=getattr(babbler, "goal_m", None),
                    arm=arm_index)
    return samples.rows


def babble_arms(arms: int, mode: str, seed: int, duration_s: float, hold_s: float, max_pressure_pa: float,
                arm_config: str | Path | None = None, pot_calibration: str | Path | None = None,
                dask_address: object | None = None, done: Callable[[], None] = lambda: None) -> BabbleSamples:
    """`arms` arms babbling (babble_arm each), here or on the Dask scheduler at
    `dask_address`; their rows in arm order. `done()` is called as each arm finishes."""
    args = (mode, seed, duration_s, hold_s, max_pressure_pa, arm_config, pot_calibration)
    out = BabbleSamples(mode, seed)
    if dask_address is None:
        for i in range(arms):
            out.rows += babble_arm(i, *args)
            done()
        return out
    from bha_ros.learn.dask_vector_env import dask_client

    client = dask_client(dask_address)
    from distributed import as_completed

    futures = [client.submit(babble_arm, i, *args, pure=False) for i in range(arms)]
    for _ in as_completed(futures):
        done()
    for f in futures:
        out.rows += f.result()
    return out
