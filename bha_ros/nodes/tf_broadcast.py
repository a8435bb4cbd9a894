"""Publishing the arm's frames on /tf and the base's mount on /tf_static (tf2's topics and QoS).

tf2_ros is not needed: a TFMessage publisher with the QoS tf2 uses is what its
TransformBroadcaster and StaticTransformBroadcaster are. The transforms come from
bha_ros.frames; this module only turns them into messages.
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from bha_ros.frames import ArmFrames, EndEffectorGeometry, Transform, chain_transforms, end_effector_transforms
from bha_ros.snapshot import ArmSnapshot

# tf2_ros's own profiles: /tf keeps a deep queue, /tf_static is latched for late joiners.
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def transform_msg(t: Transform, stamp: Time) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = t.parent
    msg.child_frame_id = t.child
    tr, q = msg.transform.translation, msg.transform.rotation
    tr.x, tr.y, tr.z = (float(v) for v in t.translation_m)
    q.x, q.y, q.z, q.w = (float(v) for v in t.quaternion)
    return msg


class ArmTfBroadcaster:
    """/tf for base -> plates -> tip (-> the end effector, with its geometry) at every state
    publish, in one message with the scene object's base -> object; /tf_static for mount ->
    base once."""

    def __init__(self, node: Node, frames: ArmFrames, mount: Transform, stamp: Time,
                 end_effector: EndEffectorGeometry | None = None) -> None:
        self.frames = frames
        self.end_effector = end_effector
        self.pub = node.create_publisher(TFMessage, "/tf", TF_QOS)
        self.pub_static = node.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        self.pub_static.publish(TFMessage(transforms=[transform_msg(mount, stamp)]))

    def publish(self, stamp: Time, snap: ArmSnapshot, rotation_opening: tuple[float, float] | None = None,
                object_pose7: np.ndarray | None = None) -> None:
        """The arm's frames; the end effector's at (rotation rad, opening m) when it has one;
        the object's at its pose in the base frame when there is one."""
        chain = chain_transforms(self.frames, snap.plate_poses, snap.plate_poses[-1])
        if self.end_effector is not None and rotation_opening is not None:
            chain += end_effector_transforms(self.frames, self.end_effector, *rotation_opening)
        if object_pose7 is not None:
            chain.append(Transform(self.frames.base, self.frames.scene_object, np.asarray(object_pose7[:3]),
                                   np.asarray(object_pose7[3:])))
        self.pub.publish(TFMessage(transforms=[transform_msg(t, stamp) for t in chain]))
