"""The recorder node in-process, where the test decides when it is spun: what DDS delivered
but the node has not yet taken is written at the stop, and a topic the bag cannot describe
is skipped without stopping the rest."""
from __future__ import annotations

import pytest
import rclpy
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor
from rclpy.qos import HistoryPolicy, QoSProfile

import bha_ros.bag.writer
from bha_msgs.msg import BellowsPressures
from bha_ros.bag import BagError, BagReader
from bha_ros.nodes.recorder import RecorderNode, _drain
from waiting import wait_until

pytestmark = pytest.mark.ros

KEEP_ALL = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL)
# More than a keep-last subscription of depth 100 would hold (what the recorder once used), few
# enough to be taken well within the drain's time bound.
QUEUED = 400


@pytest.fixture
def graph(ros_domain_id, tmp_path):
    """(recorder node, its executor, a sender node, bag path), all in one private context."""
    bag = tmp_path / "bag"
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id,
               args=["--ros-args", "-r", "__ns:=/bha", "-p", f"output:={bag}"])
    executor = EventsExecutor(context=context)
    recorder = RecorderNode(context=context)
    executor.add_node(recorder)
    sender = rclpy.create_node("sender", context=context)
    try:
        yield recorder, executor, sender, bag
    finally:
        recorder.close()
        sender.destroy_node()
        recorder.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=context)


def _spin_until(executor, condition, what: str) -> None:
    def spun() -> bool:
        executor.spin_once(timeout_sec=0.05)
        return condition()

    wait_until(spun, 20, what)


def test_messages_queued_when_the_stop_comes_are_all_written(graph):
    recorder, executor, sender, bag = graph
    pub = sender.create_publisher(BellowsPressures, "/bha/pressure", KEEP_ALL)
    _spin_until(executor, lambda: pub.get_subscription_count() > 0, "the recorder to subscribe")
    # The recorder is not spun now: everything sent waits in its DDS reader.
    for seq in range(QUEUED):
        pub.publish(BellowsPressures(pressures=[float(seq)] * 6))
    assert pub.wait_for_all_acked(Duration(seconds=10))
    assert recorder.bag.message_count == 0
    _drain(executor, recorder)
    recorder.close()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == QUEUED
    with BagReader(bag) as reader:
        assert [reader.deserialize(m).pressures[0] for m in reader.messages()] == [float(s) for s in range(QUEUED)]


def test_topic_the_bag_cannot_describe_is_skipped_and_the_rest_recorded(graph, monkeypatch):
    recorder, executor, sender, bag = graph
    real = bha_ros.bag.writer.message_definition

    def unknown_pose(store, msgtype):
        if msgtype == "geometry_msgs/msg/PoseStamped":
            raise BagError(f"unknown message type {msgtype!r}")
        return real(store, msgtype)

    monkeypatch.setattr(bha_ros.bag.writer, "message_definition", unknown_pose)
    pose = sender.create_publisher(PoseStamped, "/bha/tip_pose", 10)
    pressure = sender.create_publisher(BellowsPressures, "/bha/pressure", 10)
    _spin_until(executor, lambda: pressure.get_subscription_count() > 0 and "/bha/tip_pose" in recorder.skipped,
                "the recorder to subscribe to pressure and give up on tip_pose")
    pressure.publish(BellowsPressures(pressures=[1.0] * 6))
    pose.publish(PoseStamped())
    _spin_until(executor, lambda: recorder.bag.message_count == 1, "the pressure message written")
    assert pose.get_subscription_count() == 0
    recorder.close()
    with BagReader(bag) as reader:
        assert set(reader.topics) == {"/bha/pressure"}
