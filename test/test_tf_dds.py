"""/tf and /tf_static from the simulator process, read over DDS as a tf listener would."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from bha_msgs.msg import ArmState, BellowsPressures
from bha_ros.frames import Transform, compose
from bha_ros.model.end_effector import gripper_frame, load_end_effector
from bha_ros.model.full.rotations import quaternion_to_matrix
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

CHAIN = ["arm7_base", "arm7_section1_plate", "arm7_section2_plate", "arm7_tip"]
# The full model's end effector below the tip (parent, child).
END_EFFECTOR = [("arm7_tip", "arm7_rotation_body"), ("arm7_rotation_body", "arm7_gripper"),
                ("arm7_gripper", "arm7_gripper_left_finger"), ("arm7_gripper", "arm7_gripper_right_finger")]


def _as_transform(ts) -> Transform:
    t, q = ts.transform.translation, ts.transform.rotation
    return Transform(ts.header.frame_id, ts.child_frame_id, np.array([t.x, t.y, t.z]), np.array([q.x, q.y, q.z, q.w]))


def _stamp(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _pose7(pose) -> np.ndarray:
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w])


def test_tf_chain_matches_arm_state_at_the_same_stamps(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true", "-p", "frame_prefix:=arm7_",
                "-p", "mount_frame:=robot_base_link", "-p", "mount_xyz:=[0.1, 0.0, 0.3]")
    nodes.run("pressure_command", "-p", "watchdog_timeout:=30.0")
    probe = Probe(ros_domain_id)
    try:
        probe.subscribe(ArmState, "/bha/arm_state", depth=500)
        probe.subscribe(TFMessage, "/tf", depth=500)
        static = []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
        wait_until(lambda: pub.get_subscription_count() > 0 and probe.messages("/tf"), 60, "simulator up")
        # Joining after the simulator published /tf_static: latching must still deliver it.
        probe.node.create_subscription(TFMessage, "/tf_static", static.append, latched)
        pub.publish(BellowsPressures(pressures=[1.2e5, 0.2e5, 0.4e5, 0.1e5, 0.9e5, 0.5e5]))
        wait_until(lambda: static, 20, "latched /tf_static")
        (mount,) = static[0].transforms
        assert (mount.header.frame_id, mount.child_frame_id) == ("robot_base_link", "arm7_base")
        assert (mount.transform.translation.x, mount.transform.translation.z) == (0.1, 0.3)

        def bent():
            s = probe.last("/bha/arm_state")
            return s is not None and abs(s.tip_pose.position.x) > 0.01
        wait_until(bent, 60, "the arm to bend under the set-point")

        def pairs():
            """(/tf, arm_state) with one stamp. A slow reader misses some of either (the
            publishers keep the last 10), so not every message has its partner."""
            states = {_stamp(s.header): s for s in probe.messages("/bha/arm_state")}
            return [(m, states[_stamp(m.transforms[0].header)]) for m in probe.messages("/tf")
                    if _stamp(m.transforms[0].header) in states]
        wait_until(lambda: len(pairs()) >= 20, 60, "20 /tf messages with an arm_state of the same stamp")
        checked = 0
        params = load_end_effector("config/arm.yaml")
        for msg, state in pairs():
            chain = [_as_transform(t) for t in msg.transforms]
            arm, end_effector = chain[:len(CHAIN) - 1], chain[len(CHAIN) - 1:]
            assert [t.parent for t in arm] == CHAIN[:-1] and [t.child for t in arm] == CHAIN[1:]
            assert [(t.parent, t.child) for t in end_effector] == END_EFFECTOR
            assert {_stamp(t.header) for t in msg.transforms} == {_stamp(state.header)}
            poses = [_pose7(p) for p in state.plate_poses] + [_pose7(state.tip_pose)]
            for k, pose in enumerate(poses):
                pos, q = compose(chain[:k + 1])
                assert np.allclose(pos, pose[:3], atol=1e-9)
                assert abs(abs(np.dot(q, pose[3:])) - 1.0) < 1e-9   # same rotation (q or -q)
            # the gripper frame on /tf is the model's at the published joint angle
            centre, turn = gripper_frame(params, state.joint_positions[0])
            tip_rotation = quaternion_to_matrix(poses[-1][3:])
            pos, q = compose(chain[:len(CHAIN) + 1])
            assert np.allclose(pos, poses[-1][:3] + tip_rotation @ centre, atol=1e-9)
            assert np.allclose(quaternion_to_matrix(q), tip_rotation @ turn, atol=1e-9)
            checked += 1
        assert checked >= 20
        assert state.header.frame_id == "arm7_base"
    finally:
        probe.close()
        for name in ("pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)
