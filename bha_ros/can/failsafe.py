"""Last-resort vent of the valve terminal by a short-lived client of its own.

When the pressure_command gateway dies without its clean stop (crash, SIGKILL), the terminal
keeps its last set-points with its closed loop on. A supervisor (`bha bringup`, the launch
file via `bha can failsafe-vent`) then opens the bus itself and, with the gateway's own
client and codec: commands 0 mbar on every channel, waits until the read-back pressures
have fallen (the terminal holds its pressures once its loop is off), and stops the closed
loop. Nothing here is slew-limited: the terminal's own loop sets how fast it vents.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from bha_ros.can.settings import CanSettings
from bha_ros.can.transport import (
    DEFAULT_VENT_TIMEOUT_S,
    DEFAULT_VENTED_BELOW_MBAR,
    NotVented,
    TransportError,
    ValveTerminalClient,
)


@dataclass
class FailsafeReport:
    """What the failsafe vent achieved; `ok` only if every step succeeded."""

    vent_sent: bool = False
    vented: bool = False  # read-back at or below the threshold before the loop was stopped
    closed_loop_stopped: bool = False
    pressures_mbar: list[int] | None = None  # last read-back, terminal channels 1..8
    errors: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.vent_sent and self.vented and self.closed_loop_stopped

    def describe(self) -> str:
        parts = [f"vent {'sent' if self.vent_sent else 'NOT sent'}",
                 "pressures fell" if self.vented else "pressures NOT confirmed down",
                 f"closed loop {'stopped' if self.closed_loop_stopped else 'NOT stopped'}"]
        if self.pressures_mbar is not None:
            parts.append("read-back " + " ".join(str(v) for v in self.pressures_mbar) + " mbar")
        return ", ".join(parts) + ("; " + "; ".join(self.errors) if self.errors else "")


def failsafe_vent(settings: CanSettings, *, settle_timeout_s: float = DEFAULT_VENT_TIMEOUT_S,
                  vented_below_mbar: int = DEFAULT_VENTED_BELOW_MBAR) -> FailsafeReport:
    """Vent the terminal of `settings`, wait for its pressures to fall, stop its closed loop.

    Every step is attempted even if an earlier one failed; failures are in the report, never
    raised (the caller is already handling a fault).
    """
    report = FailsafeReport()
    try:
        client = ValveTerminalClient.from_settings(settings)
    except TransportError as exc:
        report.errors.append(str(exc))
        return report
    try:
        try:
            client.vent()
            report.vent_sent = True
        except TransportError as exc:
            report.errors.append(f"vent: {exc}")
        try:
            report.pressures_mbar = client.wait_vented(timeout_s=settle_timeout_s, below_mbar=vented_below_mbar)
            report.vented = True
        except NotVented as exc:
            report.pressures_mbar = exc.values_mbar
            report.errors.append(str(exc))
        except TransportError as exc:
            report.errors.append(f"read-back: {exc}")
        try:
            client.stop_closed_loop()
            report.closed_loop_stopped = True
        except TransportError as exc:
            report.errors.append(f"stop closed loop: {exc}")
    finally:
        client.close()  # this client never started the loop: close only shuts the bus
    return report
