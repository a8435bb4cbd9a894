"""What a command on the simulator's input (`sim/pressure_command`) sets (pure code, no rclpy).

A command names the six bellows or all eight channels (bha_ros.names.CHANNEL_NAMES), any
order, or lists 6 or 8 values in full channel order; each value is checked as the gateway
checks it (bha_ros.command.validate). A six-bellows command leaves the rotation and gripper
channels at their last command. A model without an end effector (the paper model) takes the
bellows only: rotation or gripper commanded above 0 Pa are reported in `ignored`.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bha_ros.command.validate import Rejection, validate_setpoint
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES


@dataclass(frozen=True)
class SimCommand:
    """The new command (Pa, in the model's channel order) and the channels commanded above
    0 Pa that the model does not have."""

    pressures_pa: np.ndarray
    ignored: tuple[str, ...]


def apply_command(names: Sequence[str], pressures: Sequence[float], current_pa: np.ndarray,
                  model_channels: Sequence[str], max_pressure_pa: float) -> SimCommand | Rejection:
    """`current_pa` (model_channels order) updated by the command, or why it is refused."""
    addressed = CHANNEL_NAMES if len(names or pressures) == len(CHANNEL_NAMES) else BELLOWS_NAMES
    values = validate_setpoint(list(names), list(pressures), addressed, max_pressure_pa)
    if isinstance(values, Rejection):
        return values
    out = np.array(current_pa, dtype=float)
    ignored = []
    index = {name: i for i, name in enumerate(model_channels)}
    for name, value in zip(addressed, values):
        if name in index:
            out[index[name]] = value
        elif value > 0:
            ignored.append(name)
    return SimCommand(out, tuple(ignored))
