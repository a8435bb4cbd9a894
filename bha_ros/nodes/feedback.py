"""Where the controller takes its measured tip from (its `feedback` parameter).

- `estimate` (default): the estimator's `tip_estimate` (PoseWithCovarianceStamped), from
  what the arm itself measures (string pots, pressures) - works on the real arm;
- `truth`: the simulator's ground truth `tip_pose` (PoseStamped) - simulation only;
- any other value: the name of a PoseStamped topic, e.g. motion capture (`/mocap/bha_tip`).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.validate_topic_name import validate_topic_name

from bha_ros.errors import BhaError

FEEDBACK_CHOICES = ("estimate", "truth")
ESTIMATE_TOPIC = "tip_estimate"
TRUTH_TOPIC = "tip_pose"


def subscribe_feedback(node: Node, feedback: str, on_tip: Callable[[np.ndarray], None],
                       qos: QoSProfile) -> str:
    """Subscribe `on_tip(position (3,) m)` to the tip source named by `feedback`; returns
    the topic it listens to.

    Raises:
        BhaError: `feedback` is neither a choice nor a valid topic name.
    """
    if feedback == "estimate":
        node.create_subscription(PoseWithCovarianceStamped, ESTIMATE_TOPIC,
                                 lambda m: on_tip(_position(m.pose.pose)), qos)
        return ESTIMATE_TOPIC
    topic = TRUTH_TOPIC if feedback == "truth" else feedback
    try:
        validate_topic_name(topic)
    except Exception as exc:  # rclpy raises its own InvalidTopicNameException
        raise BhaError(f"parameter feedback: {feedback!r} is not allowed: estimate, truth or a PoseStamped "
                       f"topic name ({str(exc).splitlines()[0]})") from None
    node.create_subscription(PoseStamped, topic, lambda m: on_tip(_position(m.pose)), qos)
    return topic


def _position(pose) -> np.ndarray:
    p = pose.position
    return np.array([p.x, p.y, p.z], float)
