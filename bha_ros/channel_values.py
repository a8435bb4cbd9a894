"""The values of some channels out of a message that may carry more of them.

Measured pressures (`pressure`, `pressure_readback`) and the gateway's commands name their
channels: the six bellows, alone or with rotation and gripper (bha_ros.names.CHANNEL_NAMES).
The consumers of the bellows alone (the estimator, identification, the demo) take theirs from
either kind with `channel_values`.
"""
from __future__ import annotations

from collections.abc import Sequence

from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES


def channel_values(names: Sequence[str], values: Sequence[float], what: str,
                   wanted: Sequence[str] = BELLOWS_NAMES) -> list[float]:
    """The values of the `wanted` channels, in that order, from a message of `names` and `values`.

    `names` lists each wanted channel once, and may list any other of CHANNEL_NAMES once;
    empty: a value for each wanted channel in its order, or for all of CHANNEL_NAMES in full
    channel order.

    Raises:
        BhaError: one line naming `what` (the topic), the names and the count.
    """
    if not names:
        if len(values) == len(wanted):
            return [float(v) for v in values]
        if len(values) == len(CHANNEL_NAMES) and set(wanted) <= set(CHANNEL_NAMES):
            names = CHANNEL_NAMES
        else:
            raise BhaError(f"{what}: {len(values)} values without names; expected {len(wanted)} "
                           f"({' '.join(wanted)}) or {len(CHANNEL_NAMES)} ({' '.join(CHANNEL_NAMES)})")
    if (len(set(names)) != len(names) or not set(wanted) <= set(names)
            or not set(names) <= set(wanted) | set(CHANNEL_NAMES) or len(names) != len(values)):
        raise BhaError(f"{what}: names {list(names)} with {len(values)} values; expected one value for each of "
                       f"{' '.join(wanted)} (and at most one for each other channel of {' '.join(CHANNEL_NAMES)})")
    by_name = dict(zip(names, values))
    return [float(by_name[n]) for n in wanted]
