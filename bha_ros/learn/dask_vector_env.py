"""N arms on the workers of a Dask cluster, as one gymnasium vector environment.

    envs = DaskVectorEnv("tcp://127.0.0.1:8786", num_envs=256, parts=8, task="reach")

The arms are split into `parts` consecutive slices, each an ArmVectorEnv (its plants in one
compiled call) living on a worker as a Dask actor; a step sends each actor its slice of the
actions at once and gathers the results. Arm i is the same arm as in one ArmVectorEnv of
`num_envs` arms reset with the same seed (seed + i), so a cluster changes the speed, not the
episodes (test/test_learn_dask.py). Dask is the cluster `bha identify --dask` uses too
(requirements.txt pins dask and distributed).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from bha_ros.errors import BhaError
from bha_ros.learn import observation
from bha_ros.learn.env import action_space
from bha_ros.learn.episode import episode_options
from bha_ros.learn.vector_env import ArmVectorEnv


def dask_client(address: Any):
    """A dask.distributed Client of the scheduler at `address` (or `address` if it is one).

    Raises:
        BhaError: distributed is not installed, or no scheduler answers there.
    """
    try:
        from distributed import Client
    except ImportError:
        raise BhaError("--dask needs the optional dependency dask.distributed: pip install 'bha_ros[dask]' "
                       "(or the pinned requirements.txt)") from None
    if isinstance(address, Client):
        return address
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise BhaError(f"--dask {address}: cannot reach a Dask scheduler there ({exc})") from None


class DaskVectorEnv(VectorEnv):
    """`num_envs` arms in `parts` ArmVectorEnv actors on the cluster at `address` (module
    docstring); the other keyword arguments are ArmVectorEnv's (the task by name)."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, address: Any, num_envs: int, parts: int, task: str = "reach", **kwargs: Any) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise BhaError(f"num_envs = {num_envs!r}: must be a whole number >= 1")
        if not (isinstance(parts, int) and 1 <= parts <= num_envs):
            raise BhaError(f"parts = {parts!r}: must be a whole number in 1..num_envs ({num_envs})")
        options = {k: v for k, v in kwargs.items() if k not in ("arm_config", "pot_calibration", "chain", "batched")}
        opts = episode_options(**options)
        self.client = dask_client(address)
        self.num_envs = num_envs
        self.slices = np.array_split(np.arange(num_envs), parts)
        futures = [self.client.submit(ArmVectorEnv, len(s), task, actor=True, pure=False, **kwargs)
                   for s in self.slices]
        self.actors = [f.result() for f in futures]
        self.single_action_space = action_space(opts.action_unit, 150_000.0 if "chain" not in kwargs
                                                else kwargs["chain"].max_pressure_pa)
        self.single_observation_space = observation.space()
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Every arm from rest; arm i seeded with seed + i as in one ArmVectorEnv."""
        calls = [actor.reset(seed=None if seed is None else seed + int(s[0]))
                 for actor, s in zip(self.actors, self.slices)]
        parts = [c.result() for c in calls]
        return np.concatenate([p[0] for p in parts]), self._merge([p[1] for p in parts])

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = np.asarray(actions)
        if a.shape != (self.num_envs, 6):
            raise BhaError(f"actions must be ({self.num_envs}, 6), got shape {a.shape}")
        calls = [actor.step(a[s]) for actor, s in zip(self.actors, self.slices)]
        parts = [c.result() for c in calls]
        obs, rewards, terminated, truncated = (np.concatenate([p[k] for p in parts]) for k in range(4))
        return obs, rewards, terminated, truncated, self._merge([p[4] for p in parts])

    def _merge(self, infos: list[dict]) -> dict:
        """The parts' vector infos (gymnasium's layout: key arrays and `_key` masks) as one."""
        out: dict = {}
        for part, s in zip(infos, self.slices):
            for j, i in enumerate(s):
                one = {k: v[j] for k, v in part.items() if not k.startswith("_") and part[f"_{k}"][j]}
                out = self._add_info(out, one, int(i))
        return out

    def close_extras(self, **kwargs: Any) -> None:
        self.actors = []
