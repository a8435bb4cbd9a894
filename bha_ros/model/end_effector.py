"""The end effector of the `full` model: the rotation section and the gripper on the last plate.

Bodies (docs/model.md, "The end effector"): the rotation section is a revolute joint about
the last plate's normal (its z axis) through the plate's centre, driven by channel
`rotation` through its two arc tubes; everything beyond the joint (the rotating part of the
section, the gripper, a held payload) turns with it as one rigid body. The gripper's two
fingers open and close with channel `gripper` (the same principle in another plane); their
motion does not move the end effector's centre of mass (the fingers are light against the
gripper's body, docs/model.md).

Frames: the joint frame is the last plate's frame turned by the rotation angle about the
plate's z axis; every offset below is given in it (at angle 0 it is the plate frame). The
gripper frame (tool centre) sits at `gripper_centre_m` in the joint frame, with its axes.

Laws (all linear over the channel's pressure range 0 .. max_pressure_pa, as the bellows'
elongation law; estimated, see config/arm.yaml):
    rotation:  angle = angle_at_zero + (angle_at_max - angle_at_zero) p / p_max  (rad)
    gripper:   opening = opening_at_zero + (opening_at_max - opening_at_zero) p / p_max  (m)
with the config's values pressure CLOSES the gripper (open when vented, the fingertips touch
at full pressure). Each follows its law with a first-order lag (exact discretisation,
x <- x_target + (x - x_target) exp(-dt / tau)); the gripper closes with one time constant
and opens with another. A gripper closing on an object stalls at its width
(`stall_width_m`): the opening never goes below it while it is set.

No rclpy; the simulator, the controller and the CLI use the same module.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bha_ros.config_file import Section
from bha_ros.errors import BhaError

# Rounding tolerance of the inverse laws' range checks (relative to the law's span): a value
# computed from a pressure at a range end may be a few ulp outside the range.
_RANGE_ROUNDING = 1e-9


class EndEffectorRangeError(BhaError, ValueError):
    """A pressure, angle or opening outside what a law allows; the one-line message names the
    quantity, its value and the allowed range."""


@dataclass(frozen=True)
class RigidBody:
    """A rigid body carried by the rotation joint.

    Attributes:
        mass_kg: its mass.
        com_m: (3,) its centre of mass in the joint frame, m.
        gyration_radius_m: its inertia about its centre of mass is mass k^2 (isotropic).
    """

    mass_kg: float
    com_m: tuple[float, float, float]
    gyration_radius_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_kg) and self.mass_kg >= 0.0):
            raise BhaError(f"body mass {self.mass_kg!r} kg not allowed: must be >= 0")
        if not (math.isfinite(self.gyration_radius_m) and self.gyration_radius_m >= 0.0):
            raise BhaError(f"gyration radius {self.gyration_radius_m!r} m not allowed: must be >= 0")
        if len(self.com_m) != 3 or not all(math.isfinite(v) for v in self.com_m):
            raise BhaError(f"centre of mass {self.com_m!r} not allowed: must be 3 finite numbers (m)")


@dataclass(frozen=True)
class LinearLaw:
    """output = at_zero + (at_max - at_zero) p / max_pressure_pa over 0 <= p <= max_pressure_pa.

    name and unit are for messages ("rotation angle", "rad")."""

    name: str
    unit: str
    at_zero: float
    at_max: float
    max_pressure_pa: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_pressure_pa) and self.max_pressure_pa > 0.0):
            raise BhaError(f"{self.name}: max pressure {self.max_pressure_pa!r} Pa not allowed: must be > 0")
        if not (math.isfinite(self.at_zero) and math.isfinite(self.at_max)) or self.at_zero == self.at_max:
            raise BhaError(f"{self.name}: values at 0 Pa and at full pressure ({self.at_zero!r}, {self.at_max!r} "
                           f"{self.unit}) must be finite and differ (else the law has no inverse)")

    @property
    def limits(self) -> tuple[float, float]:
        """(lowest, highest) output of the law."""
        return (min(self.at_zero, self.at_max), max(self.at_zero, self.at_max))

    def output(self, pressure_pa: float) -> float:
        """The law's output at this gauge pressure (Pa)."""
        p = float(pressure_pa)
        if not (math.isfinite(p) and 0.0 <= p <= self.max_pressure_pa):
            raise EndEffectorRangeError(f"{self.name} pressure {p:g} Pa not allowed: must be 0 to "
                                        f"{self.max_pressure_pa:g} Pa gauge")
        s = p / self.max_pressure_pa
        return self.at_zero * (1.0 - s) + self.at_max * s  # exact at both ends

    def pressure(self, value: float) -> float:
        """The gauge pressure (Pa) at which the law gives `value`."""
        v = float(value)
        lo, hi = self.limits
        slack = _RANGE_ROUNDING * (hi - lo)
        if not (math.isfinite(v) and lo - slack <= v <= hi + slack):
            raise EndEffectorRangeError(f"{self.name} {v:g} {self.unit} not allowed: must be {lo:g} to {hi:g} "
                                        f"{self.unit} (0 to {self.max_pressure_pa:g} Pa)")
        s = (v - self.at_zero) / (self.at_max - self.at_zero)
        return min(max(s, 0.0), 1.0) * self.max_pressure_pa  # only the rounding slack is clipped


@dataclass(frozen=True)
class EndEffectorParams:
    """The rotation section and the gripper (see the module docstring; config/arm.yaml's
    `end_effector:` block, loaded by `end_effector_from_config`).

    Attributes:
        rotation: the joint's angle law (rad); its output range is the joint's limits.
        rotation_time_constant_s: its first-order lag.
        rotation_body: the rotating part of the rotation section (joint frame).
        gripper: the finger opening law (width between the fingertips, m).
        gripper_close_time_constant_s, gripper_open_time_constant_s: its lag while the
            opening shrinks / grows.
        gripper_body: the gripper without payload (joint frame).
        gripper_centre_m: (3,) the tool centre between the fingertips, where a payload's
            centre of mass sits, joint frame, m.
    """

    rotation: LinearLaw
    rotation_time_constant_s: float
    rotation_body: RigidBody
    gripper: LinearLaw
    gripper_close_time_constant_s: float
    gripper_open_time_constant_s: float
    gripper_body: RigidBody
    gripper_centre_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("rotation_time_constant_s", "gripper_close_time_constant_s", "gripper_open_time_constant_s"):
            tau = getattr(self, name)
            if not (math.isfinite(tau) and tau > 0.0):
                raise BhaError(f"end effector {name} = {tau!r} not allowed: must be > 0 s")
        if self.gripper.limits[0] < 0.0:
            raise BhaError(f"gripper opening {self.gripper.limits[0]:g} m not allowed: must be >= 0")
        if len(self.gripper_centre_m) != 3 or not all(math.isfinite(v) for v in self.gripper_centre_m):
            raise BhaError(f"gripper centre {self.gripper_centre_m!r} not allowed: must be 3 finite numbers (m)")

    # ---- the laws ------------------------------------------------------------------
    @property
    def rotation_limits_rad(self) -> tuple[float, float]:
        """(lowest, highest) joint angle, rad."""
        return self.rotation.limits

    @property
    def gripper_limits_m(self) -> tuple[float, float]:
        """(closed, open) finger opening, m."""
        return self.gripper.limits

    @property
    def max_pressure_pa(self) -> float:
        """The channels' highest gauge pressure, Pa (the valve terminal's)."""
        return self.rotation.max_pressure_pa

    def rotation_angle_rad(self, pressure_pa: float) -> float:
        """Steady joint angle (rad) at this rotation channel pressure (Pa gauge).

        Raises:
            EndEffectorRangeError (a ValueError): the pressure is outside 0 .. max_pressure_pa.
        """
        return self.rotation.output(pressure_pa)

    def rotation_pressure_pa(self, angle_rad: float) -> float:
        """The rotation channel pressure (Pa) whose steady angle is `angle_rad`.

        Raises:
            EndEffectorRangeError (a ValueError): the angle is outside rotation_limits_rad.
        """
        return self.rotation.pressure(angle_rad)

    def gripper_position_m(self, pressure_pa: float) -> float:
        """Steady opening between the fingertips (m) at this gripper channel pressure (Pa).

        Raises:
            EndEffectorRangeError (a ValueError): the pressure is outside 0 .. max_pressure_pa.
        """
        return self.gripper.output(pressure_pa)

    def gripper_pressure_pa(self, position_m: float) -> float:
        """The gripper channel pressure (Pa) whose steady opening is `position_m`.

        Raises:
            EndEffectorRangeError (a ValueError): the opening is outside gripper_limits_m.
        """
        return self.gripper.pressure(position_m)

    # ---- variants ------------------------------------------------------------------
    def scaled_mass(self, factor: float) -> EndEffectorParams:
        """A copy with both bodies' masses multiplied by factor (> 0)."""
        if not (math.isfinite(factor) and factor > 0.0):
            raise BhaError(f"end effector mass factor {factor!r} not allowed: must be > 0")
        return replace(self, rotation_body=replace(self.rotation_body, mass_kg=self.rotation_body.mass_kg * factor),
                       gripper_body=replace(self.gripper_body, mass_kg=self.gripper_body.mass_kg * factor))

    @property
    def mass_kg(self) -> float:
        """Both bodies together, without payload, kg."""
        return self.rotation_body.mass_kg + self.gripper_body.mass_kg


@dataclass(frozen=True)
class EndEffectorState:
    """The end effector's motion at one instant.

    Attributes:
        angle_rad: the rotation joint's angle.
        rate_rad_s: its rate.
        gripper_position_m: the opening between the fingertips.
        gripper_rate_m_s: its rate (< 0 while closing).
    """

    angle_rad: float
    rate_rad_s: float
    gripper_position_m: float
    gripper_rate_m_s: float

    def as_array(self) -> np.ndarray:
        """(4,) angle rad, rate rad/s, opening m, opening rate m/s (ArmSnapshot.end_effector_state)."""
        return np.array([self.angle_rad, self.rate_rad_s, self.gripper_position_m, self.gripper_rate_m_s])


def at_rest(params: EndEffectorParams, rotation_pa: float = 0.0, gripper_pa: float = 0.0,
            stall_width_m: float | None = None) -> EndEffectorState:
    """The settled state at these channel pressures (Pa): both laws' outputs, no motion; the
    opening no smaller than stall_width_m if one is given (an object between the fingers)."""
    opening = params.gripper_position_m(gripper_pa)
    if stall_width_m is not None:
        opening = max(opening, check_stall_width(params, stall_width_m))
    return EndEffectorState(params.rotation_angle_rad(rotation_pa), 0.0, opening, 0.0)


def step(params: EndEffectorParams, state: EndEffectorState, rotation_pa: float, gripper_pa: float,
         dt_s: float, stall_width_m: float | None = None) -> EndEffectorState:
    """The state dt_s later with these channel pressures (Pa) held over the step: each law's
    first-order lag, exactly discretised; the gripper stops at stall_width_m while it closes
    onto an object that wide (m; None: nothing between the fingers). Rates are the lag's
    derivative at the new state (0 while stalled).

    Raises:
        EndEffectorRangeError: a pressure outside 0 .. max_pressure_pa, or a stall width
            outside the gripper's range. BhaError: dt_s not > 0.
    """
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise BhaError(f"end effector time step {dt_s!r} s not allowed: must be > 0")
    angle_target = params.rotation_angle_rad(rotation_pa)
    angle, rate = _lag(state.angle_rad, angle_target, params.rotation_time_constant_s, dt_s)
    opening_target = params.gripper_position_m(gripper_pa)
    tau = (params.gripper_close_time_constant_s if opening_target < state.gripper_position_m
           else params.gripper_open_time_constant_s)
    opening, opening_rate = _lag(state.gripper_position_m, opening_target, tau, dt_s)
    if stall_width_m is not None:
        width = check_stall_width(params, stall_width_m)
        if opening < width <= state.gripper_position_m:
            opening, opening_rate = width, 0.0  # the fingers rest on the object
    return EndEffectorState(angle, rate, opening, opening_rate)


def _lag(value: float, target: float, tau_s: float, dt_s: float) -> tuple[float, float]:
    """First-order lag over dt_s towards a held target: the new value and its rate."""
    new = target + (value - target) * math.exp(-dt_s / tau_s)
    return new, (target - new) / tau_s


def check_stall_width(params: EndEffectorParams, stall_width_m: float) -> float:
    """stall_width_m as a float if it is within the gripper's opening range (m).

    Raises:
        EndEffectorRangeError: not finite or outside gripper_limits_m.
    """
    w = float(stall_width_m)
    lo, hi = params.gripper_limits_m
    if not (math.isfinite(w) and lo <= w <= hi):
        raise EndEffectorRangeError(f"stall width {w:g} m not allowed: must be {lo:g} to {hi:g} m "
                                    "(the gripper's opening range)")
    return w


# ---- mass distribution and frames ----------------------------------------------------
def _rot_z(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class TipLoad:
    """What the end effector (with its payload) adds to the last plate, plate frame.

    Attributes:
        mass_kg: total mass.
        first_moment_kg_m: (3,) sum of m c (c from the plate centre), kg m; the static
            moment about the plate centre is first_moment x g.
        inertia_kg_m2: (3, 3) inertia about the plate centre, kg m^2.
    """

    mass_kg: float
    first_moment_kg_m: np.ndarray
    inertia_kg_m2: np.ndarray

    @property
    def com_m(self) -> np.ndarray:
        """(3,) centre of mass from the plate centre, m (zero if massless)."""
        return self.first_moment_kg_m / self.mass_kg if self.mass_kg > 0 else np.zeros(3)


def tip_load(params: EndEffectorParams, angle_rad: float, payload_kg: float = 0.0) -> TipLoad:
    """The bodies and a payload (a point mass, kg, at the gripper centre) at this joint angle
    (rad), as mass, first moment and inertia about the last plate's centre in its frame."""
    if not (math.isfinite(payload_kg) and payload_kg >= 0.0):
        raise BhaError(f"payload mass {payload_kg!r} kg not allowed: must be >= 0")
    r = _rot_z(angle_rad)
    bodies = [(params.rotation_body.mass_kg, params.rotation_body.com_m, params.rotation_body.gyration_radius_m),
              (params.gripper_body.mass_kg, params.gripper_body.com_m, params.gripper_body.gyration_radius_m),
              (float(payload_kg), params.gripper_centre_m, 0.0)]
    mass, first, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    for m, com, k in bodies:
        c = r @ np.asarray(com, dtype=float)
        mass += m
        first += m * c
        inertia += m * ((k * k + c @ c) * np.eye(3) - np.outer(c, c))  # parallel axis
    return TipLoad(mass, first, inertia)


def gripper_frame(params: EndEffectorParams, angle_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """The gripper frame (tool centre) in the last plate's frame at this joint angle: its
    position (3,), m, and rotation matrix (3, 3) (the joint frame's axes)."""
    r = _rot_z(angle_rad)
    return r @ np.asarray(params.gripper_centre_m, dtype=float), r


# ---- config --------------------------------------------------------------------------
def end_effector_from_config(root: Section, max_pressure_pa: float) -> EndEffectorParams:
    """Read the `end_effector:` block of an arm config (config/arm.yaml); the channels take
    0 .. max_pressure_pa (the config's pressure_max).

    Raises:
        ConfigError: a key is missing, unknown, of the wrong unit or out of range.
    """
    block = root.section("end_effector")
    rot = block.section("rotation")
    angles = (rot.quantity("angle_at_zero_pressure", "rad"), rot.quantity("angle_at_max_pressure", "rad"))
    if angles[0] == angles[1]:
        raise rot.error("angle_at_max_pressure", f"{angles[1]:g} rad not allowed: must differ from "
                        "angle_at_zero_pressure (else the law has no inverse)")
    rotation = LinearLaw("rotation angle", "rad", *angles, max_pressure_pa)
    rot_tau = rot.quantity("time_constant", "s", minimum=0.0, exclusive_minimum=True)
    rot_body = _body(rot)
    rot.finish()
    grip = block.section("gripper")
    openings = (grip.quantity("opening_at_zero_pressure", "m", minimum=0.0),
                grip.quantity("opening_at_max_pressure", "m", minimum=0.0))
    if openings[0] == openings[1]:
        raise grip.error("opening_at_max_pressure", f"{openings[1]:g} m not allowed: must differ from "
                         "opening_at_zero_pressure (else the law has no inverse)")
    gripper = LinearLaw("gripper opening", "m", *openings, max_pressure_pa)
    close_tau = grip.quantity("close_time_constant", "s", minimum=0.0, exclusive_minimum=True)
    open_tau = grip.quantity("open_time_constant", "s", minimum=0.0, exclusive_minimum=True)
    centre = grip.quantity("centre", "m", length=3)
    grip_body = _body(grip)
    grip.finish()
    block.finish()
    return EndEffectorParams(
        rotation=rotation, rotation_time_constant_s=rot_tau, rotation_body=rot_body,
        gripper=gripper, gripper_close_time_constant_s=close_tau, gripper_open_time_constant_s=open_tau,
        gripper_body=grip_body, gripper_centre_m=(float(centre[0]), float(centre[1]), float(centre[2])))


def _body(sec: Section) -> RigidBody:
    com = sec.quantity("com", "m", length=3)
    return RigidBody(sec.quantity("mass", "kg", minimum=0.0), (float(com[0]), float(com[1]), float(com[2])),
                     sec.quantity("gyration_radius", "m", minimum=0.0))


def load_end_effector(config_path: str | Path) -> EndEffectorParams:
    """The end effector of an arm config file (its `end_effector:` block and pressure_max).

    Raises:
        ConfigError: the file or the block is not valid.
    """
    root = Section.from_file(config_path)
    p_max = root.quantity("pressure_max", "Pa", minimum=0.0, exclusive_minimum=True)
    return end_effector_from_config(root, p_max)
