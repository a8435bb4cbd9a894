"""Model results as bag messages without rclpy: rosbags message objects for the bha topics
and their CDR bytes, so model runs made offline can be written to bags and plotted with the
same tools as recordings. Field mapping as in the simulator node (bha_ros.nodes.convert).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bha_ros.bag.typestore import default_typestore
from bha_ros.model.interface import ArmSnapshot

ARM_STATE = "bha_msgs/msg/ArmState"
BELLOWS_PRESSURES = "bha_msgs/msg/BellowsPressures"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"


def _types() -> dict:
    return default_typestore().types


def header(stamp_ns: int, frame_id: str = "base") -> object:
    """std_msgs/Header at `stamp_ns` (ns) in `frame_id`."""
    t = _types()
    time = t["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))
    return t["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)


def point(xyz: Sequence[float]) -> object:
    """geometry_msgs/Point from x, y, z (m)."""
    return _types()["geometry_msgs/msg/Point"](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def pose(pose7: Sequence[float]) -> object:
    """geometry_msgs/Pose from x, y, z (m), qx, qy, qz, qw."""
    t = _types()
    q = t["geometry_msgs/msg/Quaternion"](x=float(pose7[3]), y=float(pose7[4]), z=float(pose7[5]), w=float(pose7[6]))
    return t["geometry_msgs/msg/Pose"](position=point(pose7[:3]), orientation=q)


def arm_state(snap: ArmSnapshot, names: Sequence[str], stamp_ns: int, frame_id: str = "base") -> object:
    """bha_msgs/ArmState of one snapshot."""
    t = _types()
    v = np.asarray(snap.tip_velocity, dtype=float)
    vector3 = t["geometry_msgs/msg/Vector3"]
    twist = t["geometry_msgs/msg/Twist"](linear=vector3(x=v[0], y=v[1], z=v[2]),
                                         angular=vector3(x=v[3], y=v[4], z=v[5]))
    return t[ARM_STATE](
        header=header(stamp_ns, frame_id),
        bellows_names=list(names),
        pressures=np.asarray(snap.pressures_pa, dtype=np.float64),
        bellows_lengths=np.asarray(snap.bellows_lengths_m, dtype=np.float64),
        node_counts=np.array([len(n) for n in snap.node_positions_m], dtype=np.uint32),
        node_positions=[point(p) for nodes in snap.node_positions_m for p in nodes],
        plate_poses=[pose(p) for p in snap.plate_poses],
        tip_pose=pose(snap.plate_poses[-1]),
        tip_velocity=twist,
    )


def pose_stamped(pose7: Sequence[float], stamp_ns: int, frame_id: str = "base") -> object:
    """geometry_msgs/PoseStamped (e.g. the tip pose)."""
    return _types()[POSE_STAMPED](header=header(stamp_ns, frame_id), pose=pose(pose7))


def point_stamped(xyz: Sequence[float], stamp_ns: int, frame_id: str = "base") -> object:
    """geometry_msgs/PointStamped (e.g. a tip target)."""
    return _types()[POINT_STAMPED](header=header(stamp_ns, frame_id), point=point(xyz))


def bellows_pressures(names: Sequence[str], pressures_pa: Sequence[float], stamp_ns: int) -> object:
    """bha_msgs/BellowsPressures, gauge Pa."""
    return _types()[BELLOWS_PRESSURES](
        header=header(stamp_ns, ""), names=list(names), pressures=np.asarray(pressures_pa, dtype=np.float64)
    )


def serialize(message: object) -> bytes:
    """CDR bytes of a rosbags message object (what a ROS 2 publisher sends)."""
    return bytes(default_typestore().serialize_cdr(message, message.__msgtype__))
