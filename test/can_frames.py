"""Frame checks shared by the CAN tests: the safe stop's sequence on the bus."""
from __future__ import annotations

from bha_ros.can.codec import encode_get_pressures

VENT = [bytes.fromhex("3D000000000000C2"), bytes.fromhex("3E000000000000C1")]  # 0 mbar, groups 1-4, 5-8
STOP = bytes([0x2F, 0xD0])  # stop closed loop, all channels


def assert_ends_with_vent_wait_stop(frames: list[bytes]) -> None:
    """The requests end with: vent (both groups), read-back polls (both groups each), stop."""
    assert frames[-1] == STOP, frames[-3:]
    last_vent = max(i for i in range(len(frames) - 1) if frames[i:i + 2] == VENT)
    polls = frames[last_vent + 2:-1]
    assert polls and len(polls) % 2 == 0 and set(polls) == set(encode_get_pressures()), polls
