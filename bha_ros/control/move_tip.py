"""The life of one MoveTip goal (pure): checks, phases, settling, cancel and preemption.

A goal moves through two phases: "moving" while the controller blends the pressures
towards the target (its duration), then "settling" until the measured tip has stayed within
the tolerance for `settle_time_s` without a break. It succeeds then, and is aborted if that has not
happened `settle_timeout_s` after the move. A cancel ends it at once (the node holds the
shape); a newer goal, or a streamed target on tip_target, preempts it (aborted, "preempted").
The node feeds `step` with the controller's period and the measured tip error.

`GoalAdmission` bounds the work goals can make: one goal pending (accepted, its inverse
statics not yet solved and started) besides the one running; a goal that arrives while one
is pending is rejected. Every accepted goal ends with an outcome: succeeded, aborted
(refused, preempted, not settled) or canceled.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S
from bha_ros.errors import BhaError
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

PHASE_MOVING = "moving"
PHASE_SETTLING = "settling"

SUCCEEDED = "succeeded"
ABORTED = "aborted"
CANCELED = "canceled"

# Longest move a goal may ask for, s: beyond it a typo (ms for s) is more likely than intent.
MAX_DURATION_S = 600.0
# A minimum-jerk blend over T changes a pressure by dp at a peak rate of 1.875 dp / T.
_MIN_JERK_PEAK_SLOPE = 1.875
# Shortest move a goal may ask for, s: the blend of the largest pressure change (the 1.5 bar
# hardware limit) must stay within the gateway's default slew limit (10 bar/s), or the gateway
# cuts it into a ramp with a kink at each end: a pressure step for the trunk, which swings
# by many centimetres (a 1e-9 s goal overshot by 68 mm where a normal move overshoots 14 mm).
# 1.875 * 1.5 bar / 10 bar/s = 0.28 s, rounded up to 0.3 s (15 periods of a 50 Hz controller).
MIN_DURATION_S = math.ceil(10 * _MIN_JERK_PEAK_SLOPE * HARDWARE_MAX_PRESSURE_PA / DEFAULT_SLEW_RATE_PA_PER_S) / 10
# Slack on sums of control periods, s (fifty 0.02 s periods add up to 0.9999999999999999).
_TIME_EPS_S = 1e-9


@dataclass(frozen=True)
class MoveTipGoal:
    """A checked goal in the arm's base frame: target m, tolerance m, duration s (> 0)."""

    target_m: np.ndarray
    tolerance_m: float
    duration_s: float


@dataclass(frozen=True)
class Outcome:
    """How a goal ended: status (SUCCEEDED / ABORTED / CANCELED), error m, elapsed s, why."""

    status: str
    error_m: float
    elapsed_s: float
    message: str


def check_goal(target_m: np.ndarray | Sequence[float], tolerance_m: float, duration_s: float,
               default_duration_s: float) -> MoveTipGoal:
    """A MoveTipGoal, with duration 0 replaced by `default_duration_s` (the `transition`).

    Raises:
        BhaError: a field is not finite or out of range, or the move would be shorter than
            MIN_DURATION_S; the message names the field (or the default) and the limit.
    """
    target = np.asarray(target_m, float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise BhaError(f"target: {np.asarray(target_m).tolist()} not allowed: give 3 finite coordinates, m")
    if not math.isfinite(tolerance_m) or tolerance_m <= 0:
        raise BhaError(f"tolerance: {tolerance_m} not allowed: must be a finite distance > 0 m")
    allowed = (f"must be 0 (the controller's transition time) or within {MIN_DURATION_S:g}..{MAX_DURATION_S:g} s "
               f"(a shorter move steps the pressures)")
    if not math.isfinite(duration_s) or not (duration_s == 0 or MIN_DURATION_S <= duration_s <= MAX_DURATION_S):
        raise BhaError(f"duration: {duration_s} not allowed: {allowed}")
    duration = duration_s if duration_s > 0 else default_duration_s
    if duration < MIN_DURATION_S:
        raise BhaError(f"duration: 0 takes the controller's transition time, {duration:g} s, which is below "
                       f"the shortest move, {MIN_DURATION_S:g} s (set a duration or the transition parameter)")
    return MoveTipGoal(target.copy(), float(tolerance_m), float(duration))


class MoveTipProgress:
    """Phase and settling of one running goal; `step` once per control period."""

    def __init__(self, goal: MoveTipGoal, settle_time_s: float, settle_timeout_s: float) -> None:
        self.goal = goal
        self.settle_time_s = settle_time_s
        self.settle_timeout_s = settle_timeout_s
        self.elapsed_s = 0.0
        self.error_m = math.nan
        self._within_s = 0.0

    @property
    def phase(self) -> str:
        return PHASE_MOVING if self.elapsed_s < self.goal.duration_s - _TIME_EPS_S else PHASE_SETTLING

    def step(self, dt_s: float, error_m: float) -> Outcome | None:
        """Advance by `dt_s` with the tip `error_m` from the target; an Outcome once it ends."""
        self.elapsed_s += dt_s
        self.error_m = float(error_m)
        if self.phase == PHASE_MOVING:
            return None
        self._within_s = self._within_s + dt_s if error_m <= self.goal.tolerance_m else 0.0
        if self._within_s >= self.settle_time_s - _TIME_EPS_S:
            return self.end(SUCCEEDED, "settled")
        if self.elapsed_s >= self.goal.duration_s + self.settle_timeout_s - _TIME_EPS_S:
            return self.end(ABORTED, f"not settled within {self.settle_timeout_s:g} s after the move: "
                                     f"error {self.error_m * 1e3:.2f} mm, tolerance "
                                     f"{self.goal.tolerance_m * 1e3:.2f} mm")
        return None

    def end(self, status: str, message: str) -> Outcome:
        return Outcome(status, self.error_m, self.elapsed_s, message)


class MoveTipSlot:
    """The one goal the controller runs: starting a goal preempts the one before."""

    def __init__(self) -> None:
        self.current: MoveTipProgress | None = None

    def start(self, progress: MoveTipProgress) -> Outcome | None:
        """Run `progress`; returns the preempted goal's outcome, if one was running."""
        previous = self.preempt("preempted by a newer goal")
        self.current = progress
        return previous

    def preempt(self, why: str) -> Outcome | None:
        return self._finish(ABORTED, why)

    def cancel(self) -> Outcome | None:
        return self._finish(CANCELED, "cancelled: holding the current shape")

    def step(self, dt_s: float, error_m: float) -> Outcome | None:
        if self.current is None:
            return None
        outcome = self.current.step(dt_s, error_m)
        if outcome is not None:
            self.current = None
        return outcome

    def _finish(self, status: str, why: str) -> Outcome | None:
        if self.current is None:
            return None
        outcome = self.current.end(status, why)
        self.current = None
        return outcome


class GoalAdmission:
    """Which goals are taken: at most `max_pending` accepted goals not yet running.

    A goal is pending from its acceptance until it runs or ends (refused, cancelled before
    it started); the caller reports that with `release`. Not thread-safe: the caller locks.
    """

    def __init__(self, max_pending: int = 1) -> None:
        if max_pending < 1:
            raise BhaError(f"max_pending: {max_pending} not allowed: must be >= 1")
        self.max_pending = max_pending
        self.pending = 0
        self.accepted = 0
        self.rejected = 0

    def admit(self) -> bool:
        """True (and counted pending) if a new goal may be accepted now."""
        if self.pending >= self.max_pending:
            self.rejected += 1
            return False
        self.pending += 1
        self.accepted += 1
        return True

    def release(self) -> None:
        """A pending goal has started running or has ended."""
        if self.pending <= 0:
            raise RuntimeError("GoalAdmission.release without a pending goal")
        self.pending -= 1
