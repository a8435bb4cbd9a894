"""The arm's coordinate frames and the transforms between them (pure numpy, no rclpy).

Frame names follow ROS's REP 103/105 habits (lower case, underscores, no leading slash)
under one prefix, so two arms on one /tf stay apart:

    <prefix>base            the arm's base (the model's base frame; every ArmState pose is in it)
    <prefix>section1_plate  end plate of section 1
    <prefix>section2_plate  end plate of section 2
    <prefix>tip             the tip (centre of the last plate, as ArmState.tip_pose)
    <prefix>rotation_body   the rotation section, turned about the tip's z by the rotation angle
    <prefix>gripper         the gripper's tool centre (between the fingertips), fixed on the rotation body
    <prefix>gripper_left_finger, <prefix>gripper_right_finger
                            the fingers, each half the opening off the tool centre along +-x
    <prefix>object          the scene object the gripper can pick up (only when one is set)

The chain is base -> section1_plate -> section2_plate -> tip: each transform is the child's
pose in its parent, computed from the poses in the base frame that the model reports. The
end effector hangs from the tip: tip -> rotation_body (revolute about z) -> gripper (fixed)
-> each finger (prismatic along x), from the rotation angle and the gripper opening.
The base itself hangs from a mount frame (e.g. `world`, or the Robotino's `base_link`)
through a fixed transform.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.model.full.rotations import matrix_to_quaternion, quaternion_to_matrix

# tf2 refuses frame ids with a leading slash; keep to the characters ROS names allow.
_FRAME_CHARS = re.compile(r"^[A-Za-z_][A-Za-z0-9_/]*$")


@dataclass(frozen=True)
class Transform:
    """Pose of `child` in `parent`: translation (m) and unit quaternion qx, qy, qz, qw."""

    parent: str
    child: str
    translation_m: np.ndarray
    quaternion: np.ndarray


def check_frame_name(what: str, name: str) -> str:
    """Return `name` if it is a valid tf frame id, else raise BhaError naming `what`."""
    if not _FRAME_CHARS.match(name) or "//" in name or name.endswith("/"):
        raise BhaError(f"{what}: {name!r} is not a valid frame id: letters, digits, '_' and inner '/', "
                       f"starting with a letter or '_' (no leading '/')")
    return name


@dataclass(frozen=True)
class ArmFrames:
    """Frame ids of one arm, from its prefix (e.g. "bha_")."""

    prefix: str = "bha_"
    sections: int = 2

    def __post_init__(self) -> None:
        if self.prefix:
            check_frame_name("frame_prefix", self.prefix + "base")

    @property
    def base(self) -> str:
        return f"{self.prefix}base"

    def plate(self, section: int) -> str:
        """Frame of section `section`'s end plate (1-based, 1 at the base)."""
        return f"{self.prefix}section{section}_plate"

    @property
    def tip(self) -> str:
        return f"{self.prefix}tip"

    @property
    def chain(self) -> tuple[str, ...]:
        """Every frame from the base to the tip, parents first."""
        return (self.base, *(self.plate(i + 1) for i in range(self.sections)), self.tip)

    @property
    def rotation_body(self) -> str:
        return f"{self.prefix}rotation_body"

    @property
    def gripper(self) -> str:
        return f"{self.prefix}gripper"

    def finger(self, side: str) -> str:
        """Frame of the `left` (+x) or `right` (-x) finger."""
        return f"{self.prefix}gripper_{side}_finger"

    @property
    def scene_object(self) -> str:
        return f"{self.prefix}object"


# The fingers: name, and which way along the gripper's x each moves as the gripper opens.
FINGER_SIDES: tuple[tuple[str, float], ...] = (("left", 1.0), ("right", -1.0))


@dataclass(frozen=True)
class EndEffectorGeometry:
    """Where the end effector's frames sit (the full model's, bha_ros.model.end_effector).

    Attributes:
        gripper_centre_m: (3,) the gripper frame (the tool centre between the fingertips,
            where a held object sits) in the rotation body's frame, m.
        finger_length_m: drawn finger length, centred on the tool centre along z, m.
    """

    gripper_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.08)
    finger_length_m: float = 0.04


def _turn_z(angle_rad: float) -> np.ndarray:
    """Quaternion (qx, qy, qz, qw) of a turn by angle_rad about z."""
    return np.array([0.0, 0.0, np.sin(0.5 * angle_rad), np.cos(0.5 * angle_rad)])


def end_effector_transforms(frames: ArmFrames, geometry: EndEffectorGeometry, rotation_rad: float,
                            opening_m: float) -> list[Transform]:
    """tip -> rotation_body -> gripper -> each finger, at this rotation angle (rad, about the
    tip's z) and gripper opening (m, between the fingertips; each finger moves half of it)."""
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    out = [Transform(frames.tip, frames.rotation_body, np.zeros(3), _turn_z(rotation_rad)),
           Transform(frames.rotation_body, frames.gripper, np.asarray(geometry.gripper_centre_m, float), identity)]
    for side, sign in FINGER_SIDES:
        out.append(Transform(frames.gripper, frames.finger(side), np.array([sign * opening_m / 2, 0.0, 0.0]),
                             identity))
    return out


def relative_pose(parent_pose7: np.ndarray, child_pose7: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the child in the parent, both given in one common frame as x, y, z, qx, qy, qz, qw.

    Returns (translation m, quaternion qx, qy, qz, qw)."""
    parent = np.asarray(parent_pose7, float)
    child = np.asarray(child_pose7, float)
    r_parent = quaternion_to_matrix(parent[3:])
    r_child = quaternion_to_matrix(child[3:])
    translation = r_parent.T @ (child[:3] - parent[:3])
    return translation, matrix_to_quaternion(r_parent.T @ r_child)


def compose_poses(parent_pose7: np.ndarray, translation_m: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """The pose (x, y, z, qx, qy, qz, qw) of a child given in its parent (translation m,
    quaternion), expressed in the frame the parent's pose is given in: `relative_pose` undone."""
    parent = np.asarray(parent_pose7, float)
    r_parent = quaternion_to_matrix(parent[3:])
    position = parent[:3] + r_parent @ np.asarray(translation_m, float)
    return np.concatenate([position, matrix_to_quaternion(r_parent @ quaternion_to_matrix(quaternion))])


def chain_transforms(frames: ArmFrames, plate_poses: np.ndarray, tip_pose7: np.ndarray) -> list[Transform]:
    """Transforms base -> plate 1 -> ... -> tip from poses in the base frame.

    Args:
        plate_poses: (sections, 7) pose of each section's end plate in the base frame.
        tip_pose7: (7,) pose of the tip in the base frame.
    """
    plates = np.asarray(plate_poses, float)
    if plates.shape != (frames.sections, 7):
        raise BhaError(f"plate poses: shape {plates.shape}, expected ({frames.sections}, 7)")
    identity = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    poses = [identity, *plates, np.asarray(tip_pose7, float)]
    names = frames.chain
    out = []
    for i in range(1, len(poses)):
        translation, quaternion = relative_pose(poses[i - 1], poses[i])
        out.append(Transform(names[i - 1], names[i], translation, quaternion))
    return out


def compose(transforms: list[Transform]) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the last child in the first parent: the chain multiplied out (m, quaternion)."""
    rot = np.eye(3)
    pos = np.zeros(3)
    for t in transforms:
        pos = pos + rot @ t.translation_m
        rot = rot @ quaternion_to_matrix(t.quaternion)
    return pos, matrix_to_quaternion(rot)


def transform_point(translation_m: np.ndarray, quaternion: np.ndarray, point_m: np.ndarray) -> np.ndarray:
    """A point given in a child frame, expressed in the parent (the transform's pose of the child)."""
    return np.asarray(translation_m, float) + quaternion_to_matrix(quaternion) @ np.asarray(point_m, float)


def mount_transform(frames: ArmFrames, mount_frame: str, xyz_m: list[float], rpy_rad: list[float]) -> Transform:
    """Fixed pose of the arm's base in the mount frame, from x, y, z and roll, pitch, yaw (REP 103)."""
    check_frame_name("mount_frame", mount_frame)
    if mount_frame == frames.base:
        raise BhaError(f"mount_frame: {mount_frame!r} is the arm's base frame itself; name its parent")
    for what, values in (("mount_xyz", xyz_m), ("mount_rpy", rpy_rad)):
        if len(values) != 3 or not np.all(np.isfinite(values)):
            raise BhaError(f"{what}: {list(values)} not allowed: give 3 finite numbers")
    roll, pitch, yaw = (float(v) for v in rpy_rad)
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rot = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                    [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                    [-sp, cp * sr, cp * cr]])
    return Transform(mount_frame, frames.base, np.asarray(xyz_m, float), matrix_to_quaternion(rot))
