"""Model results to rclpy messages. No logic, only field mapping (ArmState and poses: the
shared mapping of bha_ros.snapshot_msgs)."""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Twist, Vector3
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from bha_msgs.msg import ArmState, BellowsPressures
from bha_ros import snapshot_msgs
from bha_ros.frames import FINGER_SIDES
from bha_ros.robot_model import ROTATION_JOINT, finger_joint
from bha_ros.snapshot import ArmSnapshot
from bha_ros.snapshot_msgs import NO_JOINTS, JointValues

# rclpy's classes of the types the snapshot mapping builds.
_TYPES = dict(zip(snapshot_msgs.ARM_STATE_TYPES, (ArmState, Point, Pose, Quaternion, Twist, Vector3)))

# One colour per section so the two are told apart in RViz / Foxglove.
_SECTION_COLOURS = (ColorRGBA(r=0.1, g=0.45, b=0.85, a=1.0), ColorRGBA(r=0.9, g=0.45, b=0.1, a=1.0))
_PLATE_COLOUR = ColorRGBA(r=0.6, g=0.6, b=0.6, a=0.8)
_OBJECT_COLOURS = {False: ColorRGBA(r=0.85, g=0.75, b=0.1, a=1.0), True: ColorRGBA(r=0.2, g=0.8, b=0.3, a=1.0)}


def pose_from_array(pose7: np.ndarray) -> Pose:
    """x, y, z, qx, qy, qz, qw -> geometry_msgs/Pose."""
    return snapshot_msgs.pose(_TYPES, pose7)


def pressures_msg(header: Header, names: tuple[str, ...], pressures_pa: np.ndarray) -> BellowsPressures:
    msg = BellowsPressures()
    msg.header = header
    msg.names = list(names)
    msg.pressures = [float(v) for v in pressures_pa]
    return msg


def arm_state_msg(header: Header, names: tuple[str, ...], snap: ArmSnapshot,
                  joints: JointValues = NO_JOINTS) -> ArmState:
    return snapshot_msgs.arm_state(_TYPES, header, names, snap, joints)


def tip_pose_msg(header: Header, snap: ArmSnapshot) -> PoseStamped:
    return PoseStamped(header=header, pose=pose_from_array(snap.plate_poses[-1]))


def joint_state_msg(header: Header, names: tuple[str, ...], snap: ArmSnapshot,
                    rotation_opening: tuple[float, float] | None = None) -> JointState:
    """Bellows lengths as prismatic joint positions (m), so generic tools can plot them; with an
    end effector, the URDF's `rotation` (rad) and each finger's joint (half the opening, m)."""
    names_out = [f"{n}_length" for n in names]
    positions = [float(v) for v in snap.bellows_lengths_m]
    if rotation_opening is not None:
        rotation, opening = rotation_opening
        names_out += [ROTATION_JOINT, *(finger_joint(side) for side, _ in FINGER_SIDES)]
        positions += [float(rotation), *(0.5 * float(opening) for _ in FINGER_SIDES)]
    return JointState(header=header, name=names_out, position=positions)


def object_marker(header: Header, pose7: np.ndarray, width_m: float, held: bool) -> Marker:
    """The scene object as a cube of its width (yellow; green while held)."""
    m = Marker(header=header, ns="object", id=0, type=Marker.CUBE, action=Marker.ADD)
    m.pose = pose_from_array(pose7)
    m.scale.x = m.scale.y = m.scale.z = float(width_m)
    m.color = _OBJECT_COLOURS[held]
    return m


def markers_msg(header: Header, names: tuple[str, ...], snap: ArmSnapshot,
                bellows_radius_m: float, plate_radius_m: float) -> MarkerArray:
    """Each bellows as a line strip through its FE nodes, each plate as a flat cylinder."""
    markers = []
    for i, (name, nodes) in enumerate(zip(names, snap.node_positions_m)):
        m = Marker(header=header, ns="bellows", id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.scale.x = 2.0 * bellows_radius_m
        m.color = _SECTION_COLOURS[0 if name.startswith("s1") else 1]
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in nodes]
        markers.append(m)
    for j, pose in enumerate(snap.plate_poses):
        m = Marker(header=header, ns="plates", id=j, type=Marker.CYLINDER, action=Marker.ADD)
        m.pose = pose_from_array(pose)
        m.scale.x = m.scale.y = 2.0 * plate_radius_m
        m.scale.z = 0.005
        m.color = _PLATE_COLOUR
        markers.append(m)
    return MarkerArray(markers=markers)


def stamp(seconds: float) -> Time:
    """Seconds (simulated time) as builtin_interfaces/Time, rounded to the nanosecond.

    Rounding the total first matters: 3.9999999999 s must give 4 s, not 3 s + 1e9 ns
    wrapped to 0 (a stamp that jumps back by a second).
    """
    sec, nanosec = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)
