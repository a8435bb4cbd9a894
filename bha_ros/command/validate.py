"""Checking an incoming set-point before it may reach the arm.

A set-point gives values for some of the gateway's channels (full channel order: the six
bellows, then rotation and gripper; bha_ros.names.CHANNEL_NAMES), in one of these forms:
- named: either all six bellows (with or without rotation and/or gripper), or only
  end-effector channels (rotation and/or gripper), any order, each name once;
- unnamed: six values in bellows order, or a value for every channel in full channel order.
Channels a set-point does not give keep their current set-point (so a controller that drives
the six bellows never zeroes the gripper). Naming some but not all bellows is refused: the
bellows bend the arm together, and merging a few of them with an older command would leave
the trunk in a shape nobody sent. Values are gauge pressures in Pa and must be finite and
within 0..the channel's maximum; a channel the backend cannot drive (not wired) takes only
0 Pa. A rejected set-point is returned as a `Rejection` saying why; the gateway then keeps the
last valid command in force.
"""
from __future__ import annotations

import math
from collections import Counter
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES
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
    UNWIRED = "unwired"  # a channel the backend cannot drive, commanded above 0 Pa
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


def channel_limits(channel_names: Sequence[str], max_pressure_pa: float | Mapping[str, float]) -> np.ndarray:
    """Each channel's upper limit, Pa (``channel_names`` order), each checked with
    `check_max_pressure`: one limit for all channels, or a limit per channel name (every
    channel given).

    Raises:
        LimitError: a limit that `check_max_pressure` refuses, or a channel without a limit.
    """
    if not isinstance(max_pressure_pa, Mapping):
        return np.full(len(channel_names), check_max_pressure(max_pressure_pa))
    missing = [n for n in channel_names if n not in max_pressure_pa]
    if missing:
        raise LimitError(f"max_pressure: no limit for channel(s) {', '.join(missing)}")
    limits = []
    for name in channel_names:
        try:
            limits.append(check_max_pressure(max_pressure_pa[name]))
        except LimitError as exc:
            raise LimitError(f"{name}: {exc}") from None
    return np.array(limits)


def validate_setpoint(names: Sequence[str], pressures: Sequence[float], channel_names: Sequence[str],
                      max_pressure_pa: float | Mapping[str, float],
                      current_pa: Sequence[float] | np.ndarray | None = None,
                      unwired: Collection[str] = ()) -> np.ndarray | Rejection:
    """The new set-point of every channel as an array in ``channel_names`` order (Pa), or why
    it is refused (the forms are in the module docstring).

    Args:
        names: channel name of each value, or empty (bellows order or full channel order).
        pressures: gauge pressures, Pa.
        channel_names: the gateway's channels, in full channel order.
        max_pressure_pa: upper limit, Pa, for all channels or per channel name (`channel_limits`).
        current_pa: the set-point in force (``channel_names`` order, Pa), kept on the channels
            the set-point does not give; None: 0 Pa.
        unwired: channels the backend cannot drive: any value but 0 Pa is refused.
    """
    limits = channel_limits(channel_names, max_pressure_pa)
    n = len(channel_names)
    kept = np.zeros(n) if current_pa is None else np.asarray(current_pa, dtype=float).reshape(-1)
    if kept.shape != (n,):
        raise BhaError(f"current set-point: {kept.size} values for {n} channels")
    given = _resolve(names, np.asarray(pressures, dtype=float).reshape(-1), channel_names)
    if isinstance(given, Rejection):
        return given
    ordered = kept.copy()
    for name, value in given.items():
        ordered[channel_names.index(name)] = value
    for name, value, limit in zip(channel_names, ordered, limits):
        if name not in given:
            continue  # kept from the set-point in force: checked when it arrived
        if not math.isfinite(value):
            return Rejection(RejectReason.NOT_FINITE, f"{name} = {value}: pressure must be finite")
        if value < 0:
            return Rejection(RejectReason.NEGATIVE, f"{name} = {value:.10g} Pa: must be >= 0 (gauge; "
                                                    f"a channel cannot be evacuated)")
        if value > limit:
            return Rejection(RejectReason.ABOVE_MAX, f"{name} = {value:.10g} Pa: above max_pressure "
                                                     f"{limit:g} Pa")
        if value != 0 and name in unwired:
            return Rejection(RejectReason.UNWIRED, f"{name} = {value:.10g} Pa: channel {name!r} is not "
                                                   f"wired to the arm (not in the backend's channel map); "
                                                   f"allowed: 0 Pa only")
    return ordered


def _resolve(names: Sequence[str], values: np.ndarray, channel_names: Sequence[str]) -> dict[str, float] | Rejection:
    """The value of each channel the set-point gives, by name, or why its form is refused."""
    bellows = [name for name in channel_names if name in BELLOWS_NAMES]
    n_all = len(channel_names)
    if len(names) == 0:
        if values.size == n_all:
            return dict(zip(channel_names, values))
        if values.size == len(bellows):
            return dict(zip(bellows, values))
        forms = f"full channel order needs {n_all} ({', '.join(channel_names)})"
        if len(bellows) != n_all:
            forms = f"bellows order needs {len(bellows)} ({', '.join(bellows)}), " + forms
        return Rejection(RejectReason.COUNT, f"{values.size} pressures without names; {forms}")
    if len(names) != values.size:
        return Rejection(RejectReason.COUNT, f"{len(names)} names but {values.size} pressures; "
                                             f"each name needs one value")
    unknown = [name for name in names if name not in channel_names]
    if unknown:
        return Rejection(RejectReason.UNKNOWN_NAME, f"unknown channel {unknown[0]!r}; "
                                                    f"known: {', '.join(channel_names)}")
    duplicates = [name for name, c in Counter(names).items() if c > 1]
    if duplicates:
        return Rejection(RejectReason.DUPLICATE_NAME, f"channel {duplicates[0]!r} given "
                                                      f"more than once")
    named = set(names)
    missing = [name for name in bellows if name not in named]
    if named & set(bellows) and missing:
        others = [name for name in channel_names if name not in bellows]
        alone = f" or only {'/'.join(others)}" if others else ""
        return Rejection(RejectReason.MISSING_NAME, f"channel(s) {', '.join(missing)} missing; a named "
                                                    f"set-point gives all {len(bellows)} bellows{alone}")
    return dict(zip(names, values))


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
    """`validate_setpoint` with fixed channels, limits and unwired channels, counting outcomes
    for diagnostics.

    Args:
        channel_names: the gateway's channels, full channel order.
        max_pressure_pa: upper limit, Pa, for all channels or per channel name; refused here
            if above the hardware's 1.5 bar.
        unwired: channels the backend cannot drive (only 0 Pa accepted).
    """

    def __init__(self, channel_names: Sequence[str], max_pressure_pa: float | Mapping[str, float],
                 unwired: Collection[str] = ()) -> None:
        if not channel_names or len(set(channel_names)) != len(channel_names):
            raise LimitError(f"channel names {list(channel_names)}: must be non-empty and distinct")
        unknown = [n for n in unwired if n not in channel_names]
        if unknown:
            raise LimitError(f"unwired channel(s) {', '.join(unknown)}: not among {', '.join(channel_names)}")
        self.channel_names = tuple(channel_names)
        self.limits_pa = channel_limits(self.channel_names, max_pressure_pa)
        self.unwired = frozenset(unwired)
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.last_rejection: Rejection | None = None

    def __call__(self, names: Sequence[str], pressures: Sequence[float],
                 current_pa: Sequence[float] | np.ndarray | None = None) -> np.ndarray | Rejection:
        """Check and count: a valid set-point counts as accepted."""
        result = self.check(names, pressures, current_pa)
        if not isinstance(result, Rejection):
            self.accepted += 1
        return result

    def check(self, names: Sequence[str], pressures: Sequence[float],
              current_pa: Sequence[float] | np.ndarray | None = None) -> np.ndarray | Rejection:
        """Check, counting only a rejection (the caller may still refuse, e.g. not the owner);
        ``current_pa``: the set-point in force, kept on channels not given (None: 0 Pa)."""
        limits = dict(zip(self.channel_names, self.limits_pa))
        result = validate_setpoint(names, pressures, self.channel_names, limits, current_pa, self.unwired)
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
