"""The arm's URDF for RViz's RobotModel display and Foxglove's 3D panel (pure, no rclpy).

One link per frame of bha_ros.frames (base, the two section plates, the tip), so the viewer
places each one from /tf; the joints between them are `floating`, because their poses come
from the simulator's (or an estimator's) /tf, not from joint angles. The bellows bend and
stretch, which a URDF cannot describe: they stay markers. Visuals are drawn to the model's
rest geometry (section lengths from its rest shape) with the plate radius of the config.

With an end effector (the full model) the tip carries the rotation body on the revolute joint
`rotation` (about the tip's z, rad), the gripper's palm on a fixed joint, and the two fingers
on the prismatic joints `gripper_left_finger` / `gripper_right_finger` (each half the opening,
m): the names `joint_states` uses. Without one (the paper model) a gripper is drawn on the tip.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

from bha_ros.frames import FINGER_SIDES, ArmFrames, EndEffectorGeometry

# Joint names of the end effector, shared with joint_states.
ROTATION_JOINT = "rotation"


def finger_joint(side: str) -> str:
    """Prismatic joint of the `left` or `right` finger (position: half the opening, m)."""
    return f"gripper_{side}_finger"

# Drawing sizes only, m (the model has no gripper geometry): disc thicknesses and a
# two-finger gripper below the tip's 0.05 m end-body offset.
_PLATE_THICKNESS_M = 0.005
_BASE_THICKNESS_M = 0.02
_GRIPPER_PALM_M = (0.04, 0.06, 0.015)
_FINGER_M = (0.01, 0.012, 0.05)
_FINGER_GAP_M = 0.03

_ROTATION_BODY_RADIUS_M = 0.03

_COLOURS = {"base": (0.25, 0.25, 0.25, 1.0), "plate": (0.6, 0.6, 0.6, 0.9), "gripper": (0.15, 0.15, 0.15, 1.0),
            "rotation": (0.35, 0.55, 0.35, 1.0)}


@dataclass(frozen=True)
class EndEffectorDrawing:
    """The end effector's frames and joint limits: rotation angle range (rad), opening range (m)."""

    geometry: EndEffectorGeometry
    rotation_limits_rad: tuple[float, float]
    opening_limits_m: tuple[float, float]


@dataclass(frozen=True)
class ArmGeometry:
    """What the drawing needs: plate radius and each section's rest length, m."""

    plate_radius_m: float
    section_lengths_m: tuple[float, ...]


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _visual(link: ET.Element, material: str, geometry: tuple[str, dict], xyz=(0.0, 0.0, 0.0)) -> None:
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=_fmt(xyz), rpy="0 0 0")
    geom = ET.SubElement(visual, "geometry")
    ET.SubElement(geom, geometry[0], **geometry[1])
    ET.SubElement(visual, "material", name=material)


def _joint(robot: ET.Element, name: str, kind: str, parent: str, child: str, xyz=(0.0, 0.0, 0.0)) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_fmt(xyz), rpy="0 0 0")
    return joint


def _limit(joint: ET.Element, axis: tuple[float, float, float], lower: float, upper: float) -> None:
    ET.SubElement(joint, "axis", xyz=_fmt(axis))
    # effort and velocity are required by the URDF schema; nothing reads them here.
    ET.SubElement(joint, "limit", lower=f"{lower:.6g}", upper=f"{upper:.6g}", effort="0", velocity="0")


def _end_effector(robot: ET.Element, frames: ArmFrames, drawing: EndEffectorDrawing) -> None:
    """Rotation body, palm and fingers below the tip, joints named as in joint_states."""
    g = drawing.geometry
    centre = g.gripper_centre_m
    # The rotation body reaches from the plate to the palm, which sits behind the fingers.
    palm_z = centre[2] - g.finger_length_m / 2
    body_length = max(palm_z - _GRIPPER_PALM_M[2], _PLATE_THICKNESS_M)
    body = ET.SubElement(robot, "link", name=frames.rotation_body)
    _visual(body, "rotation", ("cylinder", {"radius": f"{_ROTATION_BODY_RADIUS_M:.6g}",
                                            "length": f"{body_length:.6g}"}), xyz=(0.0, 0.0, body_length / 2))
    joint = _joint(robot, ROTATION_JOINT, "revolute", frames.tip, frames.rotation_body)
    _limit(joint, (0.0, 0.0, 1.0), *drawing.rotation_limits_rad)
    gripper = ET.SubElement(robot, "link", name=frames.gripper)
    _visual(gripper, "gripper", ("box", {"size": _fmt(_GRIPPER_PALM_M)}),
            xyz=(0.0, 0.0, -g.finger_length_m / 2 - _GRIPPER_PALM_M[2] / 2))
    _joint(robot, f"{frames.gripper}_joint", "fixed", frames.rotation_body, frames.gripper, xyz=centre)
    finger_size = (_FINGER_M[0], _FINGER_M[1], g.finger_length_m)
    lower, upper = drawing.opening_limits_m
    for side, sign in FINGER_SIDES:
        finger = ET.SubElement(robot, "link", name=frames.finger(side))
        # the finger's inner face on its frame: the opening is between the inner faces
        _visual(finger, "gripper", ("box", {"size": _fmt(finger_size)}), xyz=(sign * _FINGER_M[0] / 2, 0.0, 0.0))
        joint = _joint(robot, finger_joint(side), "prismatic", frames.gripper, frames.finger(side))
        _limit(joint, (sign, 0.0, 0.0), lower / 2, upper / 2)


def urdf(frames: ArmFrames, geometry: ArmGeometry, robot_name: str = "bha",
         end_effector: EndEffectorDrawing | None = None) -> str:
    """The URDF (XML text) of the arm's rigid parts, link names = the frames' ids; the end
    effector's links and joints when `end_effector` is given, else a gripper drawn on the tip."""
    r = geometry.plate_radius_m
    robot = ET.Element("robot", name=robot_name)
    for name, rgba in _COLOURS.items():
        ET.SubElement(ET.SubElement(robot, "material", name=name), "color", rgba=_fmt(rgba))
    base = ET.SubElement(robot, "link", name=frames.base)
    _visual(base, "base", ("cylinder", {"radius": f"{r:.6g}", "length": f"{_BASE_THICKNESS_M:.6g}"}),
            xyz=(0.0, 0.0, -_BASE_THICKNESS_M / 2))
    for section in range(1, frames.sections + 1):
        plate = ET.SubElement(robot, "link", name=frames.plate(section))
        _visual(plate, "plate", ("cylinder", {"radius": f"{r:.6g}", "length": f"{_PLATE_THICKNESS_M:.6g}"}))
    tip = ET.SubElement(robot, "link", name=frames.tip)
    if end_effector is None:
        palm_z = _GRIPPER_PALM_M[2] / 2
        _visual(tip, "gripper", ("box", {"size": _fmt(_GRIPPER_PALM_M)}), xyz=(0.0, 0.0, palm_z))
        for side in (-1.0, 1.0):
            _visual(tip, "gripper", ("box", {"size": _fmt(_FINGER_M)}),
                    xyz=(side * _FINGER_GAP_M / 2, 0.0, _GRIPPER_PALM_M[2] + _FINGER_M[2] / 2))
    # Rest offsets along z, so a tool that ignores /tf still draws the straight arm.
    offsets = [*geometry.section_lengths_m, 0.0]
    chain = frames.chain
    for parent, child, dz in zip(chain[:-1], chain[1:], offsets):
        _joint(robot, f"{child}_joint", "floating", parent, child, xyz=(0.0, 0.0, dz))
    if end_effector is not None:
        _end_effector(robot, frames, end_effector)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def rest_geometry(plate_radius_m: float, rest_plate_poses) -> ArmGeometry:
    """Section lengths from the plates' rest poses (base frame, x y z first), m."""
    lengths: list[float] = []
    previous: tuple[float, ...] = (0.0, 0.0, 0.0)
    for pose in rest_plate_poses:
        lengths.append(sum((float(a) - b) ** 2 for a, b in zip(pose[:3], previous)) ** 0.5)
        previous = tuple(float(v) for v in pose[:3])
    return ArmGeometry(plate_radius_m, tuple(lengths))
