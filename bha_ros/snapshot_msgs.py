"""The one mapping from a model snapshot to ROS message fields, for either message family.

The simulator publishes rclpy messages; offline model runs write rosbags messages to bags
(bha_ros.bag.messages). Both are built here from the same code, given the message classes
by ROS type name (rclpy's generated classes or a rosbags typestore's `types`): the field
mapping exists once. Both families take keyword arguments and numpy arrays for sequence
fields. No rclpy here.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bha_ros.snapshot import ArmSnapshot

# Message classes by "pkg/msg/Name".
MessageTypes = Mapping[str, Callable[..., Any]]

ARM_STATE = "bha_msgs/msg/ArmState"
POINT = "geometry_msgs/msg/Point"
POSE = "geometry_msgs/msg/Pose"
QUATERNION = "geometry_msgs/msg/Quaternion"
TWIST = "geometry_msgs/msg/Twist"
VECTOR3 = "geometry_msgs/msg/Vector3"
# The types `arm_state` needs, for a caller that collects its classes.
ARM_STATE_TYPES = (ARM_STATE, POINT, POSE, QUATERNION, TWIST, VECTOR3)


@dataclass(frozen=True)
class JointValues:
    """The end effector's joints for ArmState, in `names` order (["rotation", "gripper"]):
    channel pressures (Pa), positions (rad; gripper opening m) and velocities (rad/s; m/s)."""

    names: tuple[str, ...]
    pressures_pa: tuple[float, ...]
    positions: tuple[float, ...]
    velocities: tuple[float, ...]


NO_JOINTS = JointValues((), (), (), ())


def point(types: MessageTypes, xyz: Sequence[float] | np.ndarray) -> Any:
    """geometry_msgs/Point from x, y, z (m)."""
    return types[POINT](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def pose(types: MessageTypes, pose7: Sequence[float] | np.ndarray) -> Any:
    """geometry_msgs/Pose from x, y, z (m), qx, qy, qz, qw."""
    q = types[QUATERNION](x=float(pose7[3]), y=float(pose7[4]), z=float(pose7[5]), w=float(pose7[6]))
    return types[POSE](position=point(types, pose7[:3]), orientation=q)


def arm_state(types: MessageTypes, header: Any, names: Sequence[str], snap: ArmSnapshot,
              joints: JointValues = NO_JOINTS) -> Any:
    """bha_msgs/ArmState of one snapshot: the bellows' (`names`) pressures (Pa, the first
    len(names) of the snapshot's), bellows lengths (m), every FE node (bellows after bellows,
    `node_counts` per bellows), plate poses, tip pose and twist; the end effector's `joints`."""
    v = np.asarray(snap.tip_velocity, dtype=float)
    vector3 = types[VECTOR3]
    return types[ARM_STATE](
        header=header,
        bellows_names=list(names),
        pressures=np.asarray(snap.pressures_pa, dtype=np.float64)[:len(names)],
        bellows_lengths=np.asarray(snap.bellows_lengths_m, dtype=np.float64),
        node_counts=np.array([len(n) for n in snap.node_positions_m], dtype=np.uint32),
        node_positions=[point(types, p) for nodes in snap.node_positions_m for p in nodes],
        plate_poses=[pose(types, p) for p in snap.plate_poses],
        tip_pose=pose(types, snap.plate_poses[-1]),
        tip_velocity=types[TWIST](linear=vector3(x=v[0], y=v[1], z=v[2]), angular=vector3(x=v[3], y=v[4], z=v[5])),
        joint_names=list(joints.names),
        joint_pressures=np.asarray(joints.pressures_pa, dtype=np.float64),
        joint_positions=np.asarray(joints.positions, dtype=np.float64),
        joint_velocities=np.asarray(joints.velocities, dtype=np.float64),
    )
