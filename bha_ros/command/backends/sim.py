"""Backend `sim`: commands to the simulator on `sim/pressure_command`, resent while unchanged
(the simulator treats a silent gateway like a dead one and vents its model)."""
from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from bha_ros.command.backend import BackendWiring, GatewayBackend
from bha_ros.errors import BhaError


class SimBackend(GatewayBackend):
    """Publishes every forwarded command through the node's `publish_command`.

    Args:
        publish_command: sends a command (Pa, channel order) on `sim/pressure_command`.
        keepalive_rate_hz: resend rate of an unchanged command, Hz (> 0).
        channels: number of channels (the vent command's length).
    """

    name = "sim"
    parameters = ("keepalive_rate",)
    command_topic = "sim/pressure_command"

    def __init__(self, publish_command: Callable[[np.ndarray], None], keepalive_rate_hz: float,
                 channels: int) -> None:
        if not keepalive_rate_hz > 0:
            raise BhaError(f"keepalive_rate = {keepalive_rate_hz} Hz: must be > 0")
        self._publish = publish_command
        self._keepalive_rate_hz = float(keepalive_rate_hz)
        self._channels = channels

    @classmethod
    def from_parameters(cls, params: Mapping[str, Any], wiring: BackendWiring) -> SimBackend:
        if wiring.publish_command is None:
            raise BhaError("backend sim needs the node's publisher for sim/pressure_command")
        return cls(wiring.publish_command, params["keepalive_rate"], len(wiring.channel_names))

    @property
    def keepalive_period_s(self) -> float:
        return 1.0 / self._keepalive_rate_hz

    def describe(self) -> str:
        return "simulator (sim/pressure_command)"

    def activate(self) -> None:
        """The simulator needs no start-up: the gateway's first command (0 Pa) follows."""

    def forward(self, command_pa: np.ndarray) -> None:
        self._publish(command_pa)

    def deactivate(self) -> None:
        self._publish(np.zeros(self._channels))
