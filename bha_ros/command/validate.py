"""Checking an incoming set-point before it may reach the arm.

A set-point names its channels (any order, every channel exactly once) or lists a value for
every channel in the gateway's full channel order. Values are gauge pressures in Pa and must
be finite and within 0..max_pressure_pa. A rejected set-point is returned as a `Rejection`
saying why; the gateway then keeps the last valid command in force.

Partial set-points (a subset of the channels) are rejected on purpose: the gateway is the only
gate to the arm, and merging a subset with an older command would leave channels at values
nobody sent together.
"""
from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

# A stamp this far ahead of the gateway's clock still counts as "now" (clock skew between
# hosts synchronised by NTP/PTP), s.
FUTURE_TOLERANCE_S = 0.1


class LimitError(BhaError):
    """A gateway limit configured outside what the hardware allows."""


class RejectReason(StrEnum):
    """Why a set-point was rejected (the value is the diagnostics counter key)."""

    COUNT = "count"
    UNKNOWN_NAME = "unknown_name"
    DUPLICATE_NAME = "duplicate_name"
    MISSING_NAME = "missing_name"
    NOT_FINITE = "not_finite"
    NEGATIVE = "negative"
    ABOVE_MAX = "above_max"
    DISABLED = "disabled"
    INACTIVE = "inactive"
    STALE = "stale"
    FROM_FUTURE = "from_future"
    NOT_OWNER = "not_owner"  # another source owns the arm (bha_ros.command.ownership)


@dataclass(frozen=True)
class Rejection:
    """A refused set-point: the category and a one-line explanation for the log."""

    reason: RejectReason
    message: str

    def __str__(self) -> str:
        return self.message


def check_max_pressure(max_pressure_pa: float) -> float:
    """Return ``max_pressure_pa`` if it is a usable limit, Pa.

    Raises:
        LimitError: not finite, not > 0, or above the hardware's 150 000 Pa (1.5 bar).
    """
    value = float(max_pressure_pa)
    if not math.isfinite(value) or value <= 0:
        raise LimitError(f"max_pressure = {max_pressure_pa} Pa: must be a finite value > 0")
    if value > HARDWARE_MAX_PRESSURE_PA:
        raise LimitError(f"max_pressure = {value:g} Pa exceeds the hardware limit of "
                         f"{HARDWARE_MAX_PRESSURE_PA:g} Pa (1.5 bar); allowed: 0 < max_pressure "
                         f"<= {HARDWARE_MAX_PRESSURE_PA:g}")
    return value


def validate_setpoint(names: Sequence[str], pressures: Sequence[float],
                      channel_names: Sequence[str], max_pressure_pa: float) -> np.ndarray | Rejection:
    """The set-point as an array in ``channel_names`` order (Pa), or why it is refused.

    Args:
        names: channel name of each value, or empty for full channel order.
        pressures: gauge pressures, Pa.
        channel_names: the gateway's channels, in full channel order.
        max_pressure_pa: upper limit, Pa (checked with `check_max_pressure`).
    """
    limit = check_max_pressure(max_pressure_pa)
    values = np.asarray(pressures, dtype=float).reshape(-1)
    n = len(channel_names)
    if len(names) == 0:
        if values.size != n:
            return Rejection(RejectReason.COUNT, f"{values.size} pressures without names; "
                                                 f"full channel order needs {n} ({', '.join(channel_names)})")
        ordered = values
    else:
        if len(names) != values.size:
            return Rejection(RejectReason.COUNT, f"{len(names)} names but {values.size} pressures; "
                                                 f"each name needs one value")
        index = {name: i for i, name in enumerate(channel_names)}
        unknown = [name for name in names if name not in index]
        if unknown:
            return Rejection(RejectReason.UNKNOWN_NAME, f"unknown channel {unknown[0]!r}; "
                                                        f"known: {', '.join(channel_names)}")
        duplicates = [name for name, c in Counter(names).items() if c > 1]
        if duplicates:
            return Rejection(RejectReason.DUPLICATE_NAME, f"channel {duplicates[0]!r} given "
                                                          f"more than once")
        given = set(names)
        missing = [name for name in channel_names if name not in given]
        if missing:
            return Rejection(RejectReason.MISSING_NAME, f"channel(s) {', '.join(missing)} missing; "
                                                        f"a named set-point must give every channel")
        ordered = np.empty(n)
        for name, value in zip(names, values):
            ordered[index[name]] = value
    for name, value in zip(channel_names, ordered):
        if not math.isfinite(value):
            return Rejection(RejectReason.NOT_FINITE, f"{name} = {value}: pressure must be finite")
        if value < 0:
            return Rejection(RejectReason.NEGATIVE, f"{name} = {value:.10g} Pa: must be >= 0 (gauge; "
                                                    f"the bellows cannot be evacuated)")
        if value > limit:
            return Rejection(RejectReason.ABOVE_MAX, f"{name} = {value:.10g} Pa: above max_pressure "
                                                     f"{limit:g} Pa")
    return ordered


def check_stamp(stamp_s: float, now_s: float, max_age_s: float,
                future_tolerance_s: float = FUTURE_TOLERANCE_S) -> Rejection | None:
    """Why a set-point stamped ``stamp_s`` is too old or too far ahead at ``now_s``, or None.

    All times in s on the gateway's clock (ROS time: wall, or simulated with use_sim_time).
    A stamp of 0 means "not stamped" and counts as now; so does a clock still at 0 (simulated
    time before the first /clock message), which cannot judge any age. ``max_age_s`` <= 0
    switches the check off.
    """
    if max_age_s <= 0 or stamp_s == 0 or now_s == 0:
        return None
    age = now_s - stamp_s
    if age > max_age_s:
        return Rejection(RejectReason.STALE, f"stamped {age:.3f} s ago; max_setpoint_age is "
                                             f"{max_age_s:g} s (stamp 0 = now)")
    if -age > future_tolerance_s:
        return Rejection(RejectReason.FROM_FUTURE, f"stamped {-age:.3f} s in the future; allowed "
                                                   f"{future_tolerance_s:g} s (is the sender on "
                                                   f"the same clock, use_sim_time alike?)")
    return None


class SetpointValidator:
    """`validate_setpoint` with fixed channels and limit, counting outcomes for diagnostics.

    Args:
        channel_names: the gateway's channels, full channel order.
        max_pressure_pa: upper limit, Pa; refused here if above the hardware's 1.5 bar.
    """

    def __init__(self, channel_names: Sequence[str], max_pressure_pa: float) -> None:
        if not channel_names or len(set(channel_names)) != len(channel_names):
            raise LimitError(f"channel names {list(channel_names)}: must be non-empty and distinct")
        self.channel_names = tuple(channel_names)
        self.max_pressure_pa = check_max_pressure(max_pressure_pa)
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.last_rejection: Rejection | None = None

    def __call__(self, names: Sequence[str], pressures: Sequence[float]) -> np.ndarray | Rejection:
        """Check and count: a valid set-point counts as accepted."""
        result = self.check(names, pressures)
        if not isinstance(result, Rejection):
            self.accepted += 1
        return result

    def check(self, names: Sequence[str], pressures: Sequence[float]) -> np.ndarray | Rejection:
        """Check, counting only a rejection (the caller may still refuse, e.g. not the owner)."""
        result = validate_setpoint(names, pressures, self.channel_names, self.max_pressure_pa)
        return self.count(result) if isinstance(result, Rejection) else result

    def count(self, rejection: Rejection) -> Rejection:
        """Count a rejection decided elsewhere (disabled, stale); return it."""
        self.rejected[rejection.reason.value] += 1
        self.last_rejection = rejection
        return rejection

    def counters(self) -> dict[str, int]:
        """``accepted``, ``rejected`` (total) and ``rejected_<reason>`` for every reason."""
        out = {"accepted": self.accepted, "rejected": sum(self.rejected.values())}
        out.update({f"rejected_{r.value}": self.rejected[r.value] for r in RejectReason})
        return out
