"""Publishing the arm's frames on /tf and the base's mount on /tf_static (tf2's topics and QoS).

tf2_ros is not needed: a TFMessage publisher with the QoS tf2 uses is what its
TransformBroadcaster and StaticTransformBroadcaster are. The transforms come from
bha_ros.frames; this module only turns them into messages.
"""
from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from bha_ros.frames import ArmFrames, Transform, chain_transforms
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
    """/tf for base -> plates -> tip at every state publish; /tf_static for mount -> base once."""

    def __init__(self, node: Node, frames: ArmFrames, mount: Transform, stamp: Time) -> None:
        self.frames = frames
        self.pub = node.create_publisher(TFMessage, "/tf", TF_QOS)
        self.pub_static = node.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        self.pub_static.publish(TFMessage(transforms=[transform_msg(mount, stamp)]))

    def publish(self, stamp: Time, snap: ArmSnapshot) -> None:
        chain = chain_transforms(self.frames, snap.plate_poses, snap.plate_poses[-1])
        self.pub.publish(TFMessage(transforms=[transform_msg(t, stamp) for t in chain]))
