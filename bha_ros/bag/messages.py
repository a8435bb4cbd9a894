"""Model results as bag messages without rclpy: rosbags message objects for the bha topics
and their CDR bytes, so model runs made offline can be written to bags and plotted with the
same tools as recordings. ArmState comes from bha_ros.snapshot_msgs, as the simulator's does.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from bha_ros import snapshot_msgs
from bha_ros.bag.typestore import default_typestore
from bha_ros.snapshot import ArmSnapshot

ARM_STATE = snapshot_msgs.ARM_STATE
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
    return snapshot_msgs.point(_types(), xyz)


def pose(pose7: Sequence[float]) -> object:
    """geometry_msgs/Pose from x, y, z (m), qx, qy, qz, qw."""
    return snapshot_msgs.pose(_types(), pose7)


def arm_state(snap: ArmSnapshot, names: Sequence[str], stamp_ns: int, frame_id: str = "base") -> object:
    """bha_msgs/ArmState of one snapshot (the mapping of bha_ros.snapshot_msgs)."""
    return snapshot_msgs.arm_state(_types(), header(stamp_ns, frame_id), names, snap)


def pose_stamped(pose7: Sequence[float], stamp_ns: int, frame_id: str = "base") -> object:
    """geometry_msgs/PoseStamped (e.g. the tip pose)."""
    return _types()[POSE_STAMPED](header=header(stamp_ns, frame_id), pose=pose(pose7))


def point_stamped(xyz: Sequence[float], stamp_ns: int, frame_id: str = "base") -> object:
    """geometry_msgs/PointStamped (e.g. a tip target)."""
    return _types()[POINT_STAMPED](header=header(stamp_ns, frame_id), point=point(xyz))


def bellows_pressures(names: Sequence[str], pressures_pa: Sequence[float] | np.ndarray, stamp_ns: int) -> object:
    """bha_msgs/BellowsPressures, gauge Pa."""
    return _types()[BELLOWS_PRESSURES](
        header=header(stamp_ns, ""), names=list(names), pressures=np.asarray(pressures_pa, dtype=np.float64)
    )


def serialize(message: Any) -> bytes:
    """CDR bytes of a rosbags message object (what a ROS 2 publisher sends)."""
    return bytes(default_typestore().serialize_cdr(message, message.__msgtype__))
