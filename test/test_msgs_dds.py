"""bha_msgs over real DDS: each message type is published and received intact."""
from __future__ import annotations

import math
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy not installed: run `make test` (it sets up the venv)")
from geometry_msgs.msg import Point, Pose  # noqa: E402

from bha_msgs.msg import ArmState, BellowsPressures  # noqa: E402

pytestmark = pytest.mark.ros


def _roundtrip(msg_type, msg, topic: str, timeout_s: float = 10.0):
    """Publish `msg` until one copy comes back through DDS; return the received copy."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("bha_msgs_roundtrip", context=context)
        received = []
        node.create_subscription(msg_type, topic, received.append, 10)
        pub = node.create_publisher(msg_type, topic, 10)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + timeout_s
        while not received and time.monotonic() < deadline:
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)
    assert received, f"no {msg_type.__name__} received on {topic} within {timeout_s} s"
    return received[0]


def test_bellows_pressures_roundtrip():
    msg = BellowsPressures()
    msg.header.frame_id = "bha_base"
    msg.names = ["s1_b1", "s2_b3"]
    msg.pressures = [12_345.5, 150_000.0]
    got = _roundtrip(BellowsPressures, msg, "bha_test/pressures")
    assert got.header.frame_id == "bha_base"
    assert list(got.names) == ["s1_b1", "s2_b3"]
    assert list(got.pressures) == [12_345.5, 150_000.0]


def test_arm_state_roundtrip():
    msg = ArmState()
    msg.bellows_names = ["s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3"]
    msg.pressures = [float(i) * 1000.0 for i in range(6)]
    msg.bellows_lengths = [0.1014 + 0.001 * i for i in range(6)]
    msg.node_counts = [3] * 6
    msg.node_positions = [Point(x=0.001 * i, y=0.0, z=0.01 * i) for i in range(18)]
    msg.plate_poses = [Pose(), Pose()]
    msg.plate_poses[1].position.z = 0.2028
    msg.tip_pose.position.x = 0.05
    msg.tip_pose.orientation.w = math.cos(0.1)
    msg.tip_pose.orientation.y = math.sin(0.1)
    msg.tip_velocity.angular.y = -0.25
    got = _roundtrip(ArmState, msg, "bha_test/arm_state")
    assert list(got.bellows_names) == list(msg.bellows_names)
    assert list(got.pressures) == list(msg.pressures)
    assert list(got.node_counts) == [3] * 6
    assert len(got.node_positions) == 18
    assert got.node_positions[17].z == pytest.approx(0.17)
    assert got.plate_poses[1].position.z == pytest.approx(0.2028)
    assert got.tip_pose.position.x == pytest.approx(0.05)
    assert got.tip_pose.orientation.y == pytest.approx(math.sin(0.1))
    assert got.tip_velocity.angular.y == -0.25
