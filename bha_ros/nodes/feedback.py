"""Where the controller takes its measured tip from (its `feedback` parameter).

- `estimate` (default): the estimator's `tip_estimate` (PoseWithCovarianceStamped), from
  what the arm itself measures (string pots, pressures) - works on the real arm;
- `truth`: the simulator's ground truth `tip_pose` (PoseStamped) - simulation only;
- any other value: the name of a PoseStamped topic, e.g. motion capture (`/mocap/bha_tip`).
"""
from __future__ import annotations

import numpy as np
from rclpy.validate_topic_name import validate_topic_name

from bha_ros.errors import BhaError


def feedback_topic(feedback: str) -> str | None:
    """The PoseStamped topic named by `feedback`; None for `estimate` (tip_estimate).

    Raises:
        BhaError: `feedback` is neither a choice nor a valid topic name.
    """
    if feedback == "estimate":
        return None
    topic = "tip_pose" if feedback == "truth" else feedback
    try:
        validate_topic_name(topic)
    except Exception as exc:  # rclpy raises its own InvalidTopicNameException
        raise BhaError(f"parameter feedback: {feedback!r} is not allowed: estimate, truth or a PoseStamped "
                       f"topic name ({str(exc).splitlines()[0]})") from None
    return topic


def position_of(pose) -> np.ndarray:
    """(3,) position of a geometry_msgs/Pose, m."""
    p = pose.position
    return np.array([p.x, p.y, p.z], float)
