"""The life of one end-effector goal (pure): the gripper's GripperCommand and the rotation's target.

A goal names a channel (`gripper`: opening between the fingertips, m; `rotation`: joint
angle, rad) and a target; `gripper_goal` / `rotation_goal` check it against the model's laws
(bha_ros.model.end_effector) and give the channel pressure whose steady value it is. The
node then holds that pressure (end-effector-only set-points) and feeds `JointProgress.step`
with the measured position and the channel's measured pressure every period. The goal ends:
- reached: the measured position has stayed within the tolerance for `settle_s`;
- stalled (gripper only): the channel's pressure has reached the command (the fingers push
  as hard as the command makes them) and the opening has moved less than `stall_band` over at
  least `stall_s` and at least `stall_samples` new readings of the opening, while still at
  least `stall_margin` short of the target: the fingers rest on an object (a goal less than
  the margin beyond an object's width ends not reached: too close to tell the gripper's last
  slow millimetres from a stall). Readings as well as seconds: on a
  loaded machine the simulation may run slower than the controller's clock, and a slow
  approach must not look like a stall. As control_msgs' GripperCommand has it, a stall ends
  the goal too (succeeded, reached_goal false, stalled true);
- neither within `timeout_s`: aborted, saying how far off it is.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from bha_ros.errors import BhaError
from bha_ros.model.end_effector import EndEffectorParams, EndEffectorRangeError

GRIPPER = "gripper"
ROTATION = "rotation"
SUCCEEDED = "succeeded"
ABORTED = "aborted"
CANCELED = "canceled"

# Defaults of the goal's settling and stall detection (parameters of the controller).
DEFAULT_GRIPPER_TOLERANCE_M = 1e-3
DEFAULT_ROTATION_TOLERANCE_RAD = math.radians(1.0)
DEFAULT_SETTLE_S = 0.2
# The fingers are taken to rest on an object when, at least STALL_MARGIN short of the target
# with the pressure at its command, the opening moves less than STALL_BAND over STALL_S and
# STALL_SAMPLES readings. The foil pot's count is 0.2 mm and its noise half a count: the band
# is one and a half counts, which a resting gripper's noise seldom crosses. A free gripper
# closing with its 1.33 s lag 3 mm short of its target moves 3 mm x 0.3 s / 1.33 s = 0.68 mm
# (3.5 counts) in 0.3 s, well past the band. 6 readings are 0.3 s of the board's 20 Hz.
DEFAULT_STALL_MARGIN_M = 3e-3
DEFAULT_STALL_BAND_M = 3e-4
DEFAULT_STALL_S = 0.3
DEFAULT_STALL_SAMPLES = 6
# Measured pressure within this of the command counts as "at the command", Pa (the read-back
# is in whole mbar, 100 Pa, and noisy by about as much).
DEFAULT_PRESSURE_TOLERANCE_PA = 1000.0


@dataclass(frozen=True)
class JointGoal:
    """A checked goal: channel, target (m or rad), the pressure that holds it (Pa), tolerance."""

    channel: str
    target: float
    pressure_pa: float
    tolerance: float

    @property
    def unit(self) -> str:
        return "m" if self.channel == GRIPPER else "rad"


@dataclass(frozen=True)
class JointOutcome:
    """How a goal ended: status, the last measured position (m or rad; NaN if none came),
    whether it was reached or stalled, the time it took (s) and why."""

    status: str
    position: float
    reached_goal: bool
    stalled: bool
    elapsed_s: float
    message: str


# The gateway's reasons for refusing a channel's value (bha_ros.command.validate): its
# message then begins with "<channel> = ".
_VALUE_REASONS = ("not_finite", "negative", "above_max", "unwired")


def refused_channel(reason: str, message: str) -> str | None:
    """The end-effector channel a gateway verdict (reason, message) refuses a value of, or None."""
    if reason not in _VALUE_REASONS:
        return None
    return next((c for c in (GRIPPER, ROTATION) if message.startswith(f"{c} = ")), None)


def _check_tolerance(field: str, value: float, unit: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise BhaError(f"{field}: {value} not allowed: must be a finite tolerance > 0 {unit}")
    return float(value)


def gripper_goal(params: EndEffectorParams, position_m: float, max_effort_n: float,
                 tolerance_m: float = DEFAULT_GRIPPER_TOLERANCE_M) -> JointGoal:
    """A GripperCommand's `command.position` (m) and `command.max_effort` (N) as a goal.

    Raises:
        BhaError: the position outside the gripper's opening range (the message gives the
            range), or max_effort not a finite value >= 0 (0: no limit, the ROS convention).
    """
    if not (math.isfinite(max_effort_n) and max_effort_n >= 0):
        raise BhaError(f"command.max_effort: {max_effort_n} N not allowed: must be a finite force >= 0 N "
                       "(0 = no limit)")
    try:
        pressure = params.gripper_pressure_pa(position_m)
    except EndEffectorRangeError as exc:
        raise BhaError(f"command.position: {exc}") from None
    return JointGoal(GRIPPER, float(position_m), pressure, _check_tolerance("tolerance", tolerance_m, "m"))


def rotation_goal(params: EndEffectorParams, angle_rad: float,
                  tolerance_rad: float = DEFAULT_ROTATION_TOLERANCE_RAD) -> JointGoal:
    """A rotation target (rad) as a goal.

    Raises:
        BhaError: the angle outside the joint's range (the message gives the range), or the
            tolerance not > 0.
    """
    try:
        pressure = params.rotation_pressure_pa(angle_rad)
    except EndEffectorRangeError as exc:
        raise BhaError(f"angle: {exc}") from None
    return JointGoal(ROTATION, float(angle_rad), pressure, _check_tolerance("tolerance", tolerance_rad, "rad"))


@dataclass(frozen=True)
class Settling:
    """When a goal counts as reached, stalled or failed (s, readings, m, Pa)."""

    settle_s: float = DEFAULT_SETTLE_S
    stall_s: float = DEFAULT_STALL_S
    stall_samples: int = DEFAULT_STALL_SAMPLES
    stall_margin_m: float = DEFAULT_STALL_MARGIN_M
    stall_band_m: float = DEFAULT_STALL_BAND_M
    pressure_tolerance_pa: float = DEFAULT_PRESSURE_TOLERANCE_PA
    timeout_s: float = 10.0


class JointProgress:
    """One running goal; `step` once per period with the measurements (NaN: none yet)."""

    def __init__(self, goal: JointGoal, settling: Settling) -> None:
        self.goal = goal
        self.settling = settling
        self.elapsed_s = 0.0
        self.position = math.nan
        self._within_s = 0.0
        self._still_readings: int | None = None  # new readings since the stall window began (pressure at command)
        self._still_since_s = 0.0  # when it began
        self._still_at = math.nan  # the position it began at
        self._reading = -1  # the index of the last reading seen

    @property
    def error(self) -> float:
        """Measured minus target (m or rad; NaN before the first measurement)."""
        return self.position - self.goal.target

    def step(self, dt_s: float, position: float, pressure_pa: float, reading: int) -> JointOutcome | None:
        """Advance by dt_s with the measured position (m or rad), the channel pressure (Pa) and
        the position's reading index (it grows by one with every new reading)."""
        self.elapsed_s += dt_s
        fresh = reading != self._reading
        self._reading = reading
        if math.isfinite(position):
            self.position = float(position)
            within = abs(self.error) <= self.goal.tolerance
            self._within_s = self._within_s + dt_s if within else 0.0
            if self._within_s >= self.settling.settle_s - 1e-9:
                return self.end(SUCCEEDED, True, False, "reached")
            if self.goal.channel == GRIPPER and fresh and self._stalled(position, pressure_pa):
                return self.end(SUCCEEDED, False, True, f"stalled at {self.position * 1e3:.1f} mm (an object "
                                                        f"between the fingers; target {self.goal.target * 1e3:.1f} mm)")
        if self.elapsed_s >= self.settling.timeout_s - 1e-9:
            if not math.isfinite(self.position):
                return self.end(ABORTED, False, False, f"no {self.goal.channel} measurement within "
                                                       f"{self.settling.timeout_s:g} s")
            return self.end(ABORTED, False, False, f"not reached within {self.settling.timeout_s:g} s: "
                                                   f"{self.goal.channel} {self._text(self.position)}, target "
                                                   f"{self._text(self.goal.target)}, tolerance "
                                                   f"{self._text(self.goal.tolerance)}")
        return None

    def _stalled(self, position: float, pressure_pa: float) -> bool:
        at_command = math.isfinite(pressure_pa) and \
            abs(pressure_pa - self.goal.pressure_pa) <= self.settling.pressure_tolerance_pa
        if not at_command or abs(self.error) < self.settling.stall_margin_m:
            self._still_readings = None
            return False
        if self._still_readings is None or abs(position - self._still_at) > self.settling.stall_band_m:
            self._still_readings, self._still_since_s, self._still_at = 0, self.elapsed_s, position
            return False
        self._still_readings += 1
        return (self._still_readings >= self.settling.stall_samples
                and self.elapsed_s - self._still_since_s >= self.settling.stall_s - 1e-9)

    def _text(self, value: float) -> str:
        return f"{value * 1e3:.1f} mm" if self.goal.channel == GRIPPER else f"{math.degrees(value):.1f} deg"

    def end(self, status: str, reached: bool, stalled: bool, message: str) -> JointOutcome:
        return JointOutcome(status, self.position, reached, stalled, self.elapsed_s, message)
