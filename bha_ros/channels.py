"""The six bellows' values out of a message that carries some or all of the valve channels
(pure code): a `pressure` or `pressure_readback` message names the six bellows, or all
eight channels (bha_ros.names.CHANNEL_NAMES) when the arm has its end effector.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES


def bellows_values(names: Sequence[str], values: Sequence[float]) -> np.ndarray:
    """(6,) values in BELLOWS_NAMES order, from named channels (each bellows exactly once,
    rotation/gripper allowed and left out) or, without names, 6 or 8 values in channel order.

    Raises:
        ValueError: a count, a name or a repeated name not allowed (one line naming it).
    """
    values = [float(v) for v in values]
    if not names:
        if len(values) not in (len(BELLOWS_NAMES), len(CHANNEL_NAMES)):
            raise ValueError(f"{len(values)} values without names: need {len(BELLOWS_NAMES)} (bellows) or "
                             f"{len(CHANNEL_NAMES)} (all channels) in the order {' '.join(CHANNEL_NAMES)}")
        return np.array(values[:len(BELLOWS_NAMES)])
    names = list(names)
    if len(names) != len(values):
        raise ValueError(f"{len(names)} names but {len(values)} values")
    unknown = [n for n in names if n not in CHANNEL_NAMES]
    if unknown or len(set(names)) != len(names) or not set(BELLOWS_NAMES) <= set(names):
        raise ValueError(f"channels {names}: need each of {' '.join(BELLOWS_NAMES)} once "
                         f"(and optionally {' '.join(CHANNEL_NAMES[len(BELLOWS_NAMES):])})")
    by_name = dict(zip(names, values))
    return np.array([by_name[n] for n in BELLOWS_NAMES])
