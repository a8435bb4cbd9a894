"""Learning on the suite's own arm: gymnasium environments, batched stepping, policy files.

Importing this package registers `bha_ros/Reach-v0` and `bha_ros/Track-v0` with gymnasium
(docs/learning.md), so `gymnasium.make("bha_ros/Reach-v0")` works after `import bha_ros.learn`.
"""
from __future__ import annotations

import gymnasium

ENV_IDS = {"bha_ros/Reach-v0": "reach", "bha_ros/Track-v0": "track"}

for _id, _task in ENV_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point="bha_ros.learn.env:ArmEnv", kwargs={"task": _task},
                           vector_entry_point="bha_ros.learn.vector_env:ArmVectorEnv")
