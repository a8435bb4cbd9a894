"""One object in the simulated scene that the gripper can pick up (pure code, no rclpy).

The rules (no contact mechanics, no gravity on the object):
- Capture: while the object's centre is within `capture_distance_m` of the gripper's tool
  centre and the fingers are open at least as wide as the object, it is between the fingers:
  the gripper stalls at the object's width (`stall_width_m`), so closing stops there. When the
  opening has come down to the width (within `WIDTH_TOLERANCE_M`), the object is held: its
  mass is the model's payload and it moves rigidly with the gripper from then on.
- Fingers already closed narrower than the object when it comes near: it is not between
  them, nothing happens.
- Release: a held object is released when the gripper opens past its width plus
  `WIDTH_TOLERANCE_M`; it stays where it was let go.
Poses are x, y, z (m), qx, qy, qz, qw in the arm's base frame.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.frames import compose_poses, relative_pose

# How close the opening must come to the object's width to hold it, and how far past the
# width it must open to let go, m (a stalled lag law approaches the width from above).
WIDTH_TOLERANCE_M = 0.5e-3


@dataclass(frozen=True)
class SceneObject:
    """The object: where it starts (base frame, m), its mass (kg), its width across the
    fingers (m), and how near the grasp centre its centre must be to be caught (m)."""

    position_m: tuple[float, float, float]
    mass_kg: float
    width_m: float
    capture_distance_m: float

    @classmethod
    def from_parameters(cls, position_m: Sequence[float], mass_kg: float, width_m: float,
                        capture_distance_m: float) -> SceneObject:
        """Checked construction; BhaError names the parameter, its value and what is allowed."""
        if len(position_m) != 3 or not all(math.isfinite(v) for v in position_m):
            raise BhaError(f"object.position = {list(position_m)}: give 3 finite numbers, m")
        for name, value in (("object.mass", mass_kg), ("object.width", width_m),
                            ("object.capture_distance", capture_distance_m)):
            if not (math.isfinite(value) and value > 0):
                raise BhaError(f"{name} = {value}: must be finite and > 0")
        return cls(tuple(float(v) for v in position_m), float(mass_kg), float(width_m),  # type: ignore[arg-type]
                   float(capture_distance_m))


@dataclass(frozen=True)
class GraspOutput:
    """What the model is to carry now: payload mass (kg, 0 when nothing is held) and the
    opening the gripper stalls at (m, None when nothing is between the fingers)."""

    held: bool
    payload_kg: float
    stall_width_m: float | None


class Grasp:
    """The object's state against the gripper, updated at every model step."""

    def __init__(self, obj: SceneObject) -> None:
        self.obj = obj
        self.reset()

    def reset(self) -> None:
        """The object back at its start, not held."""
        self.pose7 = np.array([*self.obj.position_m, 0.0, 0.0, 0.0, 1.0])
        self.held = False
        self._in_gripper: tuple[np.ndarray, np.ndarray] | None = None  # object in the grasp frame

    def update(self, grasp_pose7: np.ndarray, opening_m: float) -> GraspOutput:
        """The gripper's tool centre pose (base frame) and the fingers' opening (m) after a step."""
        width = self.obj.width_m
        if self.held:
            assert self._in_gripper is not None
            if opening_m > width + WIDTH_TOLERANCE_M:
                self.held = False
                self._in_gripper = None
            else:
                self.pose7 = compose_poses(grasp_pose7, *self._in_gripper)
                return GraspOutput(True, self.obj.mass_kg, width)
        near = float(np.linalg.norm(self.pose7[:3] - np.asarray(grasp_pose7[:3], float))) \
            <= self.obj.capture_distance_m
        # the stall width may not exceed the opening (the fingers must be around the object)
        between_fingers = near and opening_m >= width
        if between_fingers and opening_m <= width + WIDTH_TOLERANCE_M:
            self.held = True
            self._in_gripper = relative_pose(grasp_pose7, self.pose7)
            return GraspOutput(True, self.obj.mass_kg, width)
        return GraspOutput(False, 0.0, width if between_fingers else None)
