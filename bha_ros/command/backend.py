"""What the gateway forwards its commands to: one interface, one module per backend.

The gateway node (bha_ros/nodes/pressure_command.py) only wires a backend to ROS; the
backend owns the actuator it drives. Its life follows the managed node's:

    configure   open what the backend needs (CAN: the bus); nothing is sent yet
    activate    the actuator ready and vented (CAN: closed loop on, vented, link running)
    forward     the slew-limited command, Pa, in the gateway's channel order
    deactivate  vent at once and stop (CAN: closed loop off)
    close       release everything (idempotent, after deactivate)

Backends never import rclpy: where one needs a topic (the simulator's command), the node
hands it a publishing function. Register a new backend in `bha_ros.command.backends`.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, ClassVar

import numpy as np


class HealthLevel(IntEnum):
    """Severity of a backend's state; the values are diagnostic_msgs/DiagnosticStatus's."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class BackendHealth:
    """A backend's state for /diagnostics: level, one line, and its counters."""

    level: HealthLevel = HealthLevel.OK
    message: str = "ok"
    values: dict[str, int | str] = field(default_factory=dict)


@dataclass(frozen=True)
class BackendWiring:
    """What the node hands a backend besides its parameters.

    Attributes:
        channel_names: the gateway's channels, full channel order.
        publish_command: sends a command (Pa, channel order) on the simulator's topic.
        settings: backend-specific settings that replace its configuration file (tests and
            embedding; the CAN backend takes a `CanSettings`); None = from the parameters.
    """

    channel_names: tuple[str, ...]
    publish_command: Callable[[np.ndarray], None] | None = None
    settings: Any = None


class GatewayBackend(ABC):
    """Where the gateway's commands go; see the module docstring for the life cycle."""

    name: ClassVar[str]
    # The node's parameters this backend reads (all are declared by the node, one table).
    parameters: ClassVar[tuple[str, ...]] = ()
    # Topic the node publishes `publish_command` on (relative), None: the backend needs none.
    command_topic: ClassVar[str | None] = None
    # Topic of the measured pressures (`take_readback_pa`), None: the backend measures none.
    readback_topic: ClassVar[str | None] = None
    # Default of the node's autostart: a simulation may start itself, hardware may not.
    autostart_default: ClassVar[bool] = True

    @classmethod
    @abstractmethod
    def from_parameters(cls, params: Mapping[str, Any], wiring: BackendWiring) -> GatewayBackend:
        """The backend from the node's parameter values (nothing opened yet)."""

    @property
    def keepalive_period_s(self) -> float | None:
        """Resend an unchanged command this often, s; None: the actuator holds it itself."""
        return None

    @property
    def readback_period_s(self) -> float:
        """How often the node takes the read-back (`readback_topic`), s."""
        return 0.05

    def describe(self) -> str:
        """One line for the log: what this backend drives."""
        return self.name

    def configure(self) -> None:  # noqa: B027 - optional hook: most backends open nothing
        """Open what the backend needs; raises BhaError with the reason."""

    @abstractmethod
    def activate(self) -> None:
        """Make the actuator ready and vented; raises BhaError with the reason."""

    @abstractmethod
    def forward(self, command_pa: np.ndarray) -> None:
        """Send the command (Pa, channel order); never blocks on I/O."""

    @abstractmethod
    def deactivate(self) -> None:
        """Vent at once and stop; errors are reported, not raised (this runs on every stop)."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release everything (idempotent)."""

    def take_restarted(self) -> bool:
        """True once after the actuator restarted vented (the command must ramp from 0 Pa)."""
        return False

    @property
    def unwired_channels(self) -> tuple[str, ...]:
        """The gateway's channels this backend cannot drive: the gateway refuses set-points
        above 0 Pa on them (a CAN terminal without a channel for the gripper, say)."""
        return ()

    @property
    def readback_names(self) -> tuple[str, ...]:
        """The channels `take_readback_pa` measures, in full channel order."""
        return ()

    def take_readback_pa(self) -> np.ndarray | None:
        """The newest measured pressures (Pa, `readback_names` order) since the last call, or None."""
        return None

    def rearm(self) -> None:  # noqa: B027 - optional hook: only a backend that can give up
        """A backend that gave up (e.g. a failed link) tries again."""

    def vent_blocked(self) -> str | None:
        """Called on a vent request, after the vent command was forwarded: None if it reaches
        the actuator, else why not now, one line (the vent stays the command and is applied
        when the actuator is reachable again; a backend that gave up tries again)."""
        return None

    def health(self) -> BackendHealth:
        """State and counters for /diagnostics."""
        return BackendHealth()

    def take_errors(self) -> list[str]:
        """Errors since the last call, for the log (e.g. a vent that could not be sent)."""
        return []
