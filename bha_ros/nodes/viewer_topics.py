"""What RViz and Foxglove read besides /tf: the latched robot_description and the tracking
markers (current tip target, the tip's recent path). Field mapping only."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import Point
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA, Header, String
from visualization_msgs.msg import Marker, MarkerArray

# Latched as robot_state_publisher does it: a viewer that starts later still gets the model.
ROBOT_DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
_TARGET_COLOUR = ColorRGBA(r=0.1, g=0.8, b=0.2, a=0.9)
_PATH_COLOUR = ColorRGBA(r=0.9, g=0.1, b=0.6, a=0.9)
# Drawing sizes, m.
_TARGET_DIAMETER_M = 0.012
_PATH_WIDTH_M = 0.002


def publish_robot_description(node: Node, urdf_xml: str) -> Publisher:
    pub = node.create_publisher(String, "robot_description", ROBOT_DESCRIPTION_QOS)
    pub.publish(String(data=urdf_xml))
    return pub


def _point(xyz) -> Point:
    return Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def tracking_markers(header: Header, target_m: np.ndarray | None, path_m: Sequence[np.ndarray]) -> MarkerArray:
    """A sphere at the current target (deleted when there is none) and a line along the path."""
    target = Marker(header=header, ns="tip_target", id=0, type=Marker.SPHERE)
    if target_m is None:
        target.action = Marker.DELETE
    else:
        target.action = Marker.ADD
        target.pose.position = _point(target_m)
        target.pose.orientation.w = 1.0
        target.scale.x = target.scale.y = target.scale.z = _TARGET_DIAMETER_M
        target.color = _TARGET_COLOUR
    path = Marker(header=header, ns="tip_path", id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
    path.pose.orientation.w = 1.0
    path.scale.x = _PATH_WIDTH_M
    path.color = _PATH_COLOUR
    path.points = [_point(p) for p in path_m]
    return MarkerArray(markers=[target, path])
