"""The one mapping from a model snapshot to ROS message fields, for either message family.

The simulator publishes rclpy messages; offline model runs write rosbags messages to bags
(bha_ros.bag.messages). Both are built here from the same code, given the message classes
by ROS type name (rclpy's generated classes or a rosbags typestore's `types`): the field
mapping exists once. Both families take keyword arguments and numpy arrays for sequence
fields. No rclpy here.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from bha_ros.names import END_EFFECTOR_NAMES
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


def point(types: MessageTypes, xyz: Sequence[float] | np.ndarray) -> Any:
    """geometry_msgs/Point from x, y, z (m)."""
    return types[POINT](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def pose(types: MessageTypes, pose7: Sequence[float] | np.ndarray) -> Any:
    """geometry_msgs/Pose from x, y, z (m), qx, qy, qz, qw."""
    q = types[QUATERNION](x=float(pose7[3]), y=float(pose7[4]), z=float(pose7[5]), w=float(pose7[6]))
    return types[POSE](position=point(types, pose7[:3]), orientation=q)


def arm_state(types: MessageTypes, header: Any, names: Sequence[str], snap: ArmSnapshot) -> Any:
    """bha_msgs/ArmState of one snapshot: pressures (Pa), bellows lengths (m), every FE node
    (bellows after bellows, `node_counts` per bellows), plate poses, tip pose and twist; with an
    end effector its joints ("rotation", "gripper"): channel pressures (Pa), positions (rad;
    opening m) and velocities (rad/s; m/s), else those arrays empty."""
    v = np.asarray(snap.tip_velocity, dtype=float)
    ee = np.asarray(snap.end_effector_state, dtype=np.float64)
    joints = END_EFFECTOR_NAMES if ee.size else ()
    vector3 = types[VECTOR3]
    return types[ARM_STATE](
        header=header,
        bellows_names=list(names),
        pressures=np.asarray(snap.pressures_pa, dtype=np.float64),
        bellows_lengths=np.asarray(snap.bellows_lengths_m, dtype=np.float64),
        node_counts=np.array([len(n) for n in snap.node_positions_m], dtype=np.uint32),
        node_positions=[point(types, p) for nodes in snap.node_positions_m for p in nodes],
        plate_poses=[pose(types, p) for p in snap.plate_poses],
        tip_pose=pose(types, snap.plate_poses[-1]),
        tip_velocity=types[TWIST](linear=vector3(x=v[0], y=v[1], z=v[2]), angular=vector3(x=v[3], y=v[4], z=v[5])),
        joint_names=list(joints),
        joint_pressures=np.asarray(snap.end_effector_pressures_pa, dtype=np.float64),
        joint_positions=ee[0::2].copy(),    # angle, opening
        joint_velocities=ee[1::2].copy(),   # their rates
    )
