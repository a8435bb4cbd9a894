"""Backend `can`: the Robotino XT's valve terminal over python-can.

Activation switches the terminal's closed loop on and vents it before any command is
forwarded; from then on all bus I/O runs in `bha_ros.can.link.TerminalLink`'s worker thread
(never in the node's callbacks), which also restarts a terminal whose closed loop went off.
Deactivation vents, waits for the vent, and switches the closed loop off.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from bha_ros.can.bus_options import bus_settings
from bha_ros.can.channel_map import KNOWN_NAMES, ChannelMap
from bha_ros.can.link import Backoff, LinkState, TerminalLink
from bha_ros.can.settings import CanSettings
from bha_ros.can.transport import TransportError, ValveTerminalClient
from bha_ros.command.backend import BackendHealth, BackendWiring, GatewayBackend, HealthLevel
from bha_ros.errors import BhaError

_LINK_LEVEL = {LinkState.RUNNING: HealthLevel.OK, LinkState.FAILED: HealthLevel.ERROR,
               LinkState.CLOSED: HealthLevel.ERROR}


def settings_from_parameters(params: Mapping[str, Any], base: CanSettings | None = None) -> CanSettings:
    """The gateway's CAN settings: `base`, or else can_config (default: the installed
    config/can.yaml), with every parameter that is set replacing its value. Unset are "" (text),
    bitrate 0, request_id -1 and reply_id -2; reply_id -1 accepts replies on any id."""
    return bus_settings(params["can_config"], params["interface"], params["channel"], base=base,
                        bitrate=params["bitrate"] or None,
                        request_id=None if params["request_id"] < 0 else params["request_id"],
                        reply_id=None if params["reply_id"] == -2 else params["reply_id"])


class CanBackend(GatewayBackend):
    """The valve terminal of `settings`, polled for its pressures every `poll_period_s`.

    Args:
        settings: bus, ids, link timing and the channel map.
        channel_names: the gateway's channels (known channel names). The map must hold every
            bellows (`ChannelMap`); a channel it leaves out (rotation, gripper) is unwired:
            the gateway refuses set-points above 0 Pa on it. Mapped terminal channels that
            the gateway does not drive stay vented.
        poll_period_s: read-back period, s.
        backoff: the link's recovery schedule (default: the link's own; tests shorten it).
    """

    name = "can"
    parameters = ("can_config", "interface", "channel", "bitrate", "request_id", "reply_id", "poll_rate")
    readback_topic = "pressure"
    autostart_default = False  # hardware: configured and activated by hand (bha lifecycle)

    def __init__(self, settings: CanSettings, channel_names: tuple[str, ...], poll_period_s: float,
                 backoff: Backoff | None = None) -> None:
        unknown = [n for n in channel_names if n not in KNOWN_NAMES]
        if unknown:
            raise BhaError(f"channel {unknown[0]!r}: no channel map entry can drive it; known: "
                           f"{', '.join(KNOWN_NAMES)}")
        self.settings = settings
        self.channel_map: ChannelMap = settings.channel_map
        self.channel_names = channel_names
        self.poll_period_s = float(poll_period_s)
        self._backoff = backoff
        self.terminal: ValveTerminalClient | None = None
        self.link: TerminalLink | None = None
        self._errors: list[str] = []
        self._last_mbar: list[int] | None = None  # the newest read-back, terminal order
        # Which entry of the gateway's command feeds each mapped terminal channel (None: vented).
        self._source = [channel_names.index(n) if n in channel_names else None for n in self.channel_map.names]

    @classmethod
    def from_parameters(cls, params: Mapping[str, Any], wiring: BackendWiring) -> CanBackend:
        settings = settings_from_parameters(params, base=wiring.settings)
        return cls(settings, wiring.channel_names, 1.0 / params["poll_rate"])

    @property
    def readback_period_s(self) -> float:
        return self.poll_period_s

    @property
    def unwired_channels(self) -> tuple[str, ...]:
        return tuple(n for n in self.channel_names if n not in self.channel_map.names)

    @property
    def readback_names(self) -> tuple[str, ...]:
        """The gateway's channels that the terminal measures: the mapped ones."""
        return tuple(n for n in self.channel_names if n in self.channel_map.names)

    def describe(self) -> str:
        s = self.settings
        return f"valve terminal on {s.interface}:{s.channel}, request id 0x{s.request_id:03X}"

    def configure(self) -> None:
        if self.terminal is not None:
            return
        try:
            self.terminal = ValveTerminalClient.from_settings(self.settings)
        except TransportError as exc:  # open_bus turns python-can's many error types into this
            raise BhaError(f"cannot open CAN bus {self.settings.interface}:{self.settings.channel}: "
                           f"{exc}") from None

    def _client(self) -> ValveTerminalClient:
        if self.terminal is None:
            raise BhaError("the CAN backend is not configured")
        return self.terminal

    def activate(self) -> None:
        """Closed loop on and vented, before any command is forwarded; then the link runs."""
        terminal = self._client()
        try:
            terminal.start_closed_loop()
            terminal.vent()
        except TransportError as exc:
            if terminal.closed_loop_started:  # started but not vented: leave it off
                try:
                    terminal.vent_and_stop()
                except TransportError:
                    pass  # the activation fails anyway, with the first error
            raise BhaError(f"{self.describe()} did not start its closed loop and vent: {exc}") from None
        self.link = TerminalLink(terminal, poll_period_s=self.poll_period_s, backoff=self._backoff).start()

    def forward(self, command_pa: np.ndarray) -> None:
        if self.link is None:
            return
        mapped = [0.0 if i is None else float(command_pa[i]) for i in self._source]
        self.link.submit(self.channel_map.to_terminal_mbar(mapped))

    def deactivate(self) -> None:
        if self.link is None:
            return
        self.link.stop()
        self.link = None
        try:
            self._client().vent_and_stop()
        except BhaError as exc:
            self._errors.append(f"venting the valve terminal failed: {exc}")

    def close(self) -> None:
        self.deactivate()
        if self.terminal is not None:
            try:
                self.terminal.close()
            except BhaError as exc:
                self._errors.append(f"shutdown of the valve terminal failed: {exc}")
            self.terminal = None

    def take_restarted(self) -> bool:
        return self.link is not None and self.link.take_restarted()

    def take_readback_pa(self) -> np.ndarray | None:
        mbar = self.link.take_readback() if self.link is not None else None
        if mbar is None:
            return None
        self._last_mbar = list(mbar)
        by_name = dict(zip(self.channel_map.names, self.channel_map.from_terminal_mbar(mbar)))
        return np.array([by_name[n] for n in self.readback_names], dtype=float)

    def rearm(self) -> None:
        if self.link is not None:
            self.link.rearm()

    def vent_blocked(self) -> str | None:
        """A vent is the one command worth reaching a failed link for: it re-arms the link (the
        vent is its desired set-point, sent once the terminal answers)."""
        if self.link is None:
            return None
        self.link.rearm()
        link = self.link.status()
        if link.state is LinkState.RUNNING:
            return None
        held = "unknown" if self._last_mbar is None else f"max {max(self._last_mbar)} mbar"
        return (f"CAN link {link.state.value} ({link.message}): vent queued, applied as soon as the terminal "
                f"answers; terminal last read at {held}")

    def health(self) -> BackendHealth:
        if self.link is None:
            return BackendHealth()
        link = self.link.status()
        values: dict[str, int | str] = {**self._client().counters.as_dict(), "link_state": link.state.value,
                                        "link_restarts": link.restarts, "link_attempt": link.attempt}
        level = _LINK_LEVEL.get(link.state, HealthLevel.WARN)
        message = "ok" if level is HealthLevel.OK else f"CAN link {link.state.value}: {link.message}"
        return BackendHealth(level, message, values)

    def take_errors(self) -> list[str]:
        errors, self._errors = self._errors, []
        return errors
