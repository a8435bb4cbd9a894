"""Model results to messages: stamps and field mapping."""
import numpy as np
import pytest
from std_msgs.msg import Header

from bha_ros.nodes import convert
from bha_ros.snapshot import ArmSnapshot


@pytest.mark.parametrize("seconds,sec,nanosec", [
    (0.0, 0, 0), (3.9999999999999587, 4, 0), (2.9999999999, 3, 0), (1.25, 1, 250_000_000),
    (0.0109999999, 0, 11_000_000), (12.000000001, 12, 1)])
def test_stamp_rounds_to_the_nanosecond_without_wrapping(seconds, sec, nanosec):
    t = convert.stamp(seconds)
    assert (t.sec, t.nanosec) == (sec, nanosec)


def test_stamps_of_accumulated_time_never_go_back():
    t, last = 0.0, -1
    for _ in range(5000):
        t += 0.001  # the way a simulation clock sums its steps
        st = convert.stamp(t)
        ns = st.sec * 1_000_000_000 + st.nanosec
        assert ns > last
        last = ns


def test_arm_state_carries_every_node_in_bellows_order():
    nodes = [np.column_stack([np.full(3, i), np.zeros(3), np.arange(3)]) for i in range(6)]
    poses = np.array([[0, 0, 0.1, 0, 0, 0, 1.0], [0.01, 0, 0.2, 0, 0, 0, 1.0]])
    snap = ArmSnapshot(1.0, np.arange(6.0), nodes, np.full(6, 0.1), poses, np.arange(6.0))
    msg = convert.arm_state_msg(Header(frame_id="bha_base"), tuple(f"b{i}" for i in range(6)), snap)
    assert list(msg.node_counts) == [3] * 6
    assert [p.x for p in msg.node_positions] == [float(i) for i in range(6) for _ in range(3)]
    assert msg.tip_pose.position.x == 0.01 and msg.plate_poses[0].position.z == 0.1
    assert msg.tip_velocity.angular.z == 5.0


def test_arm_state_joints_are_the_end_effectors_and_empty_without_one():
    nodes = [np.zeros((2, 3)) for _ in range(6)]
    poses = np.array([[0, 0, 0.1, 0, 0, 0, 1.0], [0.01, 0, 0.2, 0, 0, 0, 1.0]])
    snap = ArmSnapshot(1.0, np.arange(6.0), nodes, np.full(6, 0.1), poses,
                       end_effector_state=np.array([0.3, -0.1, 0.05, 0.002]),
                       end_effector_pressures_pa=np.array([2.0e4, 9.0e4]))
    msg = convert.arm_state_msg(Header(), tuple(f"b{i}" for i in range(6)), snap)
    assert list(msg.joint_names) == ["rotation", "gripper"]
    assert list(msg.joint_pressures) == [2.0e4, 9.0e4]
    assert list(msg.joint_positions) == [0.3, 0.05] and list(msg.joint_velocities) == [-0.1, 0.002]
    assert list(msg.pressures) == list(np.arange(6.0))
    paper = ArmSnapshot(1.0, np.arange(6.0), nodes, np.full(6, 0.1), poses)
    msg = convert.arm_state_msg(Header(), tuple(f"b{i}" for i in range(6)), paper)
    assert (len(msg.joint_names), len(msg.joint_pressures), len(msg.joint_positions), len(msg.joint_velocities)) \
        == (0, 0, 0, 0)


def test_simulator_and_offline_bags_give_the_same_arm_state_bytes():
    """One mapping, two message families: the rclpy message the simulator publishes and the
    rosbags message an offline run writes are the same message (compared field by field
    after CDR: padding bytes may differ)."""
    from rclpy.serialization import deserialize_message

    from bha_msgs.msg import ArmState
    from bha_ros.bag import messages as msgs

    rng = np.random.default_rng(3)
    nodes = [rng.normal(size=(4 + i, 3)) for i in range(6)]
    poses = np.column_stack([rng.normal(size=(2, 3)), np.tile([0.0, 0.0, 0.6, 0.8], (2, 1))])
    snap = ArmSnapshot(2.5, rng.uniform(0, 1.5e5, 6), nodes, rng.uniform(0.1, 0.3, 6), poses, rng.normal(size=6),
                       end_effector_state=rng.normal(size=4), end_effector_pressures_pa=rng.uniform(0, 1.5e5, 2))
    names = tuple(f"s{i // 3 + 1}_b{i % 3 + 1}" for i in range(6))
    offline = msgs.arm_state(snap, names, 1_700_000_000_123_456_789, frame_id="bha_base")
    live = convert.arm_state_msg(Header(stamp=convert.stamp(1_700_000_000.123456789), frame_id="bha_base"),
                                 names, snap)
    live.header.stamp.sec, live.header.stamp.nanosec = 1_700_000_000, 123_456_789
    assert deserialize_message(msgs.serialize(offline), ArmState) == live
