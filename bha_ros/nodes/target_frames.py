"""Targets in other frames: into the arm's base frame through tf2_ros, where it is installed.

tf2_ros comes with a ROS install but not with the PyPI set-up; without it only targets in
the base frame are taken, and any other frame is refused with that reason.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.time import Time

from bha_ros.errors import BhaError
from bha_ros.frames import transform_point

# QoS for publishing tip_target: latched, so the controller gets the last target even when it
# (re)starts or is discovered after the publish (as ros2 topic pub's default).
TIP_TARGET_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class TargetFrames:
    """Points from their header.frame_id into `base_frame` ("" counts as the base frame)."""

    def __init__(self, node: Node, base_frame: str) -> None:
        self.base_frame = base_frame
        try:
            import tf2_ros
        except ImportError:
            self.buffer = None
            return
        self.buffer = tf2_ros.Buffer()
        self._listener = tf2_ros.TransformListener(self.buffer, node)

    def to_base(self, msg: PointStamped) -> np.ndarray:
        """The point in the base frame, m.

        Raises:
            BhaError: the frame cannot be transformed (no tf2_ros, or no transform known).
        """
        point = np.array([msg.point.x, msg.point.y, msg.point.z], float)
        frame = msg.header.frame_id
        if frame in ("", self.base_frame):
            return point
        if self.buffer is None:
            raise BhaError(f"frame_id {frame!r} cannot be transformed: tf2_ros is not installed here (it comes "
                           f"with a ROS install); give the point in {self.base_frame!r}")
        try:
            # Latest transform, no waiting: the listener is served by this node's own
            # executor, which a blocking lookup would stall.
            tf = self.buffer.lookup_transform(self.base_frame, frame, Time())
        except Exception as exc:  # tf2_ros raises LookupException, ExtrapolationException, ...
            raise BhaError(f"frame_id {frame!r} cannot be transformed into {self.base_frame!r}: {exc}") from None
        t, q = tf.transform.translation, tf.transform.rotation
        return transform_point(np.array([t.x, t.y, t.z]), np.array([q.x, q.y, q.z, q.w]), point)
