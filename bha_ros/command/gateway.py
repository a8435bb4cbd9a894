"""The pressure_command gateway's behaviour as a state machine, with time passed in.

Time: the gateway's own clock (every ``now_s``: watchdog, slew limit, keep-alive) must be
one that cannot stop, the steady clock; only set-point stamps are judged against the
senders' clock (ROS time), passed separately.

What it decides, and nothing else (the node wires topics, services and the backend):
- which set-points are accepted (`SetpointValidator`, the stamp's age, enabled or not,
  active or not: inactive is the managed node's stopped state, vented at once; and whether
  their source owns the arm, `Ownership`: one owner at a time, lapsing after the watchdog
  time; disable and deactivate free the arm);
- the target: the last accepted set-point merged into the one before (a set-point giving only
  the six bellows, or only rotation/gripper, leaves the other channels' targets), or 0 Pa on
  every channel after `vent`, `enable(False)` or a watchdog trip with the vent action (with
  ``hold`` the last command stays);
- the command: the target, slew-limited (`SlewLimiter`);
- when the command is forwarded: whenever it changes, plus an unchanged resend at the
  keep-alive period (sim backend; the CAN link keeps its terminal's set-point itself).

Events worth a log line are queued as `Notice`s for the node to log (`take_notices`).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from bha_ros.command.ownership import ANONYMOUS, Ownership
from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S, SlewLimiter
from bha_ros.command.validate import (
    FUTURE_TOLERANCE_S,
    LimitError,
    Rejection,
    RejectReason,
    SetpointValidator,
    check_max_pressure,
    check_stamp,
)
from bha_ros.command.watchdog import DEFAULT_WATCHDOG_TIMEOUT_S, Watchdog, WatchdogAction
from bha_ros.errors import BhaError
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

DEFAULT_MAX_SETPOINT_AGE_S = 0.5


@dataclass(frozen=True)
class GatewayConfig:
    """The gateway's settings; times in s, pressures in Pa.

    Attributes:
        channel_names: the channels, full channel order.
        max_pressure_pa: highest accepted set-point on every channel (<= the hardware's 1.5 bar).
        channel_max_pressure_pa: a lower limit for some channels by name (e.g. rotation,
            gripper), Pa; a channel's limit is the smaller of this and max_pressure_pa.
        unwired: channels the backend cannot drive: set-points above 0 Pa on them are refused.
        slew_rate_pa_per_s: largest command change per channel.
        watchdog_timeout_s: no accepted set-point for this long trips the watchdog.
        watchdog_action: vent (0 Pa) or hold the last command on a trip.
        keepalive_period_s: resend an unchanged command this often; None = never.
        max_setpoint_age_s: older set-points are refused; 0 = no age check.
        future_tolerance_s: set-points stamped further ahead than this are refused.
    """

    channel_names: tuple[str, ...]
    max_pressure_pa: float = HARDWARE_MAX_PRESSURE_PA
    channel_max_pressure_pa: Mapping[str, float] = field(default_factory=dict)
    unwired: tuple[str, ...] = ()
    slew_rate_pa_per_s: float = DEFAULT_SLEW_RATE_PA_PER_S
    watchdog_timeout_s: float = DEFAULT_WATCHDOG_TIMEOUT_S
    watchdog_action: WatchdogAction = WatchdogAction.VENT
    keepalive_period_s: float | None = None
    max_setpoint_age_s: float = DEFAULT_MAX_SETPOINT_AGE_S
    future_tolerance_s: float = FUTURE_TOLERANCE_S

    def __post_init__(self) -> None:
        if self.keepalive_period_s is not None and not self.keepalive_period_s > 0:
            raise BhaError(f"keep-alive period = {self.keepalive_period_s} s: must be > 0 (or None)")
        if not self.max_setpoint_age_s >= 0:
            raise BhaError(f"max_setpoint_age = {self.max_setpoint_age_s} s: must be >= 0 (0 = off)")
        if not self.future_tolerance_s >= 0:
            raise BhaError(f"future tolerance = {self.future_tolerance_s} s: must be >= 0")
        unknown = [n for n in self.channel_max_pressure_pa if n not in self.channel_names]
        if unknown:
            raise BhaError(f"max_pressure of channel {unknown[0]!r}: not a channel; channels: "
                           f"{', '.join(self.channel_names)}")
        for name, limit in self.channel_max_pressure_pa.items():
            try:
                check_max_pressure(limit)
            except LimitError as exc:
                raise LimitError(f"{name}: {exc}") from None

    def limits_pa(self) -> dict[str, float]:
        """Each channel's highest accepted set-point, Pa (checked by the validator)."""
        return {name: min(self.max_pressure_pa, self.channel_max_pressure_pa.get(name, self.max_pressure_pa))
                for name in self.channel_names}


class NoticeLevel(StrEnum):
    INFO = "info"
    WARNING = "warning"


@dataclass(frozen=True)
class Notice:
    """A state change worth one log line; ``ownership``: a change of the arm's owner."""

    level: NoticeLevel
    text: str
    ownership: bool = False


@dataclass
class _Forwarded:
    command_pa: np.ndarray | None = None  # None: nothing forwarded yet (or must be resent)
    at_s: float = field(default=-np.inf)


class Gateway:
    """Set-points in, commands out; see the module docstring.

    Args:
        config: the settings.
        now_s: the gateway's clock at start, s (the command starts vented at 0 Pa).
        active: start active (else `activate` first).
    """

    def __init__(self, config: GatewayConfig, now_s: float, active: bool = True) -> None:
        self.config = config
        n = len(config.channel_names)
        self.validator = SetpointValidator(config.channel_names, config.limits_pa(), config.unwired)
        self.slew = SlewLimiter(config.slew_rate_pa_per_s, channels=n)
        self.slew.reset(np.zeros(n), now_s)
        self.watchdog = Watchdog(config.watchdog_timeout_s, config.watchdog_action)
        self.ownership = Ownership(config.watchdog_timeout_s)
        self.target_pa = np.zeros(n)
        self.enabled = True
        self.active = active
        self._forwarded = _Forwarded()
        self._notices: list[Notice] = []

    # --- inputs ------------------------------------------------------------------------
    def on_setpoint(self, names: Sequence[str], pressures_pa: Sequence[float], stamp_s: float,
                    now_s: float, stamp_clock_s: float | None = None, source: str = ANONYMOUS,
                    take_over: bool = False) -> np.ndarray | Rejection:
        """Take a set-point (names may be empty: bellows or full channel order; channels it
        does not give keep their target, `validate_setpoint`) stamped ``stamp_s``
        (0 = not stamped) from ``source`` (an `ownership.source_name`; ``take_over``: take
        the arm from its owner); return the new target (Pa, channel order) or why it is
        refused. A refused set-point leaves the last valid command in force.

        ``now_s`` is the gateway's own clock (the watchdog's, steady); the stamp is judged
        against ``stamp_clock_s``, the clock the senders stamp with (ROS time, simulated with
        use_sim_time), default ``now_s``."""
        if not self.active:
            return self.validator.count(Rejection(RejectReason.INACTIVE,
                                                  "gateway not active (lifecycle: configure, activate)"))
        if not self.enabled:
            return self.validator.count(Rejection(RejectReason.DISABLED,
                                                  "gateway disabled (call its ~/enable)"))
        late = check_stamp(stamp_s, now_s if stamp_clock_s is None else stamp_clock_s, self.config.max_setpoint_age_s,
                           self.config.future_tolerance_s)
        if late is not None:
            return self.validator.count(late)
        result = self.validator.check(names, pressures_pa, self.target_pa)
        if isinstance(result, Rejection):
            return result
        refused = self.ownership.claim(source, take_over, now_s)
        self._note_ownership()
        if refused is not None:
            return self.validator.count(refused)
        self.validator.accepted += 1
        if self.watchdog.feed(now_s):
            self._notice(NoticeLevel.INFO, "set-points again: watchdog cleared")
        self.target_pa = result
        return result.copy()

    def enable(self, enabled: bool) -> None:
        """Enable, or disable: vent and refuse set-points until enabled again."""
        self.enabled = bool(enabled)
        if not self.enabled:
            self.vent()
            self.ownership.release("gateway disabled")
            self._note_ownership()

    def vent(self) -> None:
        """Target 0 Pa on every channel (slew-limited); later set-points are accepted."""
        self.target_pa = np.zeros(len(self.config.channel_names))

    def activate(self, now_s: float) -> None:
        """Start forwarding: from 0 Pa (the backend was vented), ramping to set-points."""
        self.active = True
        self.restart_output(np.zeros(len(self.config.channel_names)), now_s)

    def deactivate(self, now_s: float) -> np.ndarray:
        """Stop forwarding and refuse set-points; target and command drop to 0 Pa at once
        (no ramp: the backend is being stopped). Returns the vent command to send now."""
        self.active = False
        self.vent()
        self.ownership.release("gateway inactive")
        self._note_ownership()
        zeros = np.zeros(len(self.config.channel_names))
        self.slew.reset(zeros, now_s)
        self._forwarded = _Forwarded(zeros, now_s)
        return zeros.copy()

    def set_watchdog_timeout(self, timeout_s: float) -> None:
        """Change the watchdog's time-out at run time, s (> 0); counts and state are kept."""
        timeout = float(timeout_s)
        if not (np.isfinite(timeout) and timeout > 0):
            raise BhaError(f"watchdog_timeout = {timeout_s} s: must be a finite value > 0")
        self.watchdog.timeout_s = timeout
        self.ownership.lapse_s = timeout

    def restart_output(self, output_pa: Sequence[float] | np.ndarray, now_s: float) -> None:
        """The backend's actuator restarted at ``output_pa`` (e.g. a terminal after a power
        cycle, vented): the command ramps from there to the target at the slew rate, and the
        next `tick` forwards it even if unchanged."""
        self.slew.reset(output_pa, now_s)
        self._forwarded = _Forwarded()

    # --- output ------------------------------------------------------------------------
    def tick(self, now_s: float) -> np.ndarray | None:
        """Advance to ``now_s``; return the command to forward (Pa), or None if nothing is due
        (always None while inactive)."""
        if not self.active:
            return None
        self.ownership.expire(now_s)
        self._note_ownership()
        if self.watchdog.check(now_s) and self.watchdog.action is WatchdogAction.VENT \
                and np.any(self.target_pa):
            self._notice(NoticeLevel.WARNING, f"no set-point for {self.watchdog.timeout_s:g} s: venting")
            self.vent()
        out = self.slew.update(self.target_pa, now_s)
        last = self._forwarded
        changed = last.command_pa is None or not np.array_equal(out, last.command_pa)
        period = self.config.keepalive_period_s
        keepalive = period is not None and now_s - last.at_s >= period
        if not (changed or keepalive):
            return None
        self._forwarded = _Forwarded(out, now_s)
        return out.copy()

    @property
    def command_pa(self) -> np.ndarray:
        """The current slew-limited command, Pa (a copy)."""
        return self.slew.output

    # --- reporting ---------------------------------------------------------------------
    def take_notices(self) -> list[Notice]:
        """The notices since the last call, oldest first."""
        notices, self._notices = self._notices, []
        return notices

    def _notice(self, level: NoticeLevel, text: str) -> None:
        self._notices.append(Notice(level, text))

    def _note_ownership(self) -> None:
        for change in self.ownership.take_changes():
            # A take-over interrupts a sender: worth a warning; the rest is routine.
            level = NoticeLevel.INFO if change.preempted is None else NoticeLevel.WARNING
            self._notices.append(Notice(level, change.text, ownership=True))

    @property
    def owner(self) -> str | None:
        """The source that owns the arm, or None."""
        return self.ownership.owner

    def counters(self, now_s: float) -> dict[str, int | str]:
        """Accepted/rejected counts by reason, watchdog state, age of the last set-point."""
        values: dict[str, int | str] = {**self.validator.counters(), **self.watchdog.counters()}
        age = self.watchdog.age_s(now_s)
        values["setpoint_age_s"] = "" if age is None else f"{age:.3f}"
        values["enabled"] = int(self.enabled)
        values["active"] = int(self.active)
        values["owner"] = self.ownership.owner or ""
        return values
