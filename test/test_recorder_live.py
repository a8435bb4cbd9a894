"""The recorder as a separate process over real DDS: a live graph into a bag, read back two ways.

A probe node plays the rest of the robot. It publishes numbered messages under /bha (the
number in header.frame_id), so the bag can be checked for loss and order against exactly
what was sent. Every bag is read by bha_ros.bag (rosbags underneath) and, independently, by
the `mcap` library with `mcap-ros2-support` decoding each message from the definitions the
bag itself carries.
"""
from __future__ import annotations

import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import Point, Pose, PoseStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bha_msgs.msg import ArmState, BellowsPressures
from bha_ros.bag import BagError, BagReader
from bha_ros.names import BELLOWS_NAMES
from bha_ros.processes import find_executable
from ros_harness import NodeProcesses, Probe, node_env, on_disk_counts
from waiting import wait_until

pytestmark = pytest.mark.ros

RATE_HZ = 100.0
NODES_PER_BELLOWS = 10  # a realistic ArmState: 6 bellows x 10 FE nodes = 60 points
CHUNK_DURATION_S = 0.5  # the recorder's default, passed explicitly so the SIGKILL bound is tied to it
ARM_STATE_MSG = Path(__file__).resolve().parents[1] / "msg_defs" / "bha_msgs" / "msg" / "ArmState.msg"

RELIABLE = QoSProfile(depth=10)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
# A latched-style publisher: the recorder must offer transient local too or it records nothing
# of the history; keep all it publishes so a late joiner could get everything.
TRANSIENT_LOCAL = QoSProfile(depth=2000, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def arm_state(seq: int) -> ArmState:
    n = NODES_PER_BELLOWS * len(BELLOWS_NAMES)
    return ArmState(
        bellows_names=list(BELLOWS_NAMES),
        pressures=[100.0 * seq + i for i in range(len(BELLOWS_NAMES))],
        bellows_lengths=[0.2] * len(BELLOWS_NAMES),
        node_counts=[NODES_PER_BELLOWS] * len(BELLOWS_NAMES),
        node_positions=[Point(x=1e-3 * seq, y=float(k), z=0.01 * k) for k in range(n)],
        plate_poses=[Pose(), Pose()],
    )


def pressures(seq: int) -> BellowsPressures:
    return BellowsPressures(pressures=[100.0 * seq + i for i in range(len(BELLOWS_NAMES))])


def tip_pose(seq: int) -> PoseStamped:
    msg = PoseStamped()
    msg.pose.position.x = 1e-3 * seq
    return msg


class NumberedPublishers:
    """Publishers on the probe; `tick()` sends the next numbered message on each."""

    def __init__(self, probe: Probe, topics: list[tuple[str, type, QoSProfile, object]]) -> None:
        self.probe = probe
        self.pubs = [(name, probe.node.create_publisher(kind, name, qos), make) for name, kind, qos, make in topics]
        self.sent = {name: 0 for name, _, _, _ in topics}
        self.sent_at_s: list[float] = []  # monotonic time of each tick

    def wait_matched(self, timeout_s: float = 20.0) -> None:
        wait_until(lambda: all(pub.get_subscription_count() > 0 for _, pub, _ in self.pubs), timeout_s,
                   "the recorder to subscribe to " + ", ".join(self.sent))

    def tick(self) -> None:
        stamp = self.probe.node.get_clock().now().to_msg()
        self.sent_at_s.append(time.monotonic())
        for name, pub, make in self.pubs:
            msg = make(self.sent[name])
            msg.header.stamp = stamp
            msg.header.frame_id = str(self.sent[name])
            pub.publish(msg)
            self.sent[name] += 1

    def run(self, count: int, rate_hz: float = RATE_HZ, stop=lambda: False) -> None:
        """`count` ticks paced at `rate_hz` (against an absolute schedule, so no drift)."""
        t0 = time.monotonic()
        for i in range(count):
            delay = t0 + i / rate_hz - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if stop():
                return
            self.tick()


def wait_on_disk(bag: Path, expected: dict[str, int], timeout_s: float = 20.0) -> None:
    """Until the recorder has written at least `expected` to disk: then a stop signal cannot
    race with messages still in flight."""
    wait_until(lambda: all(on_disk_counts(bag).get(t, 0) >= n for t, n in expected.items()), timeout_s,
               f"{expected} messages on disk in {bag}", period_s=0.25)


def mcap_file(bag: Path) -> Path:
    (path,) = bag.glob("*.mcap")
    return path


def read_with_mcap(bag: Path):
    """(summary, {topic: [(log_time_ns, decoded message)] in file order}, schemas by name),
    decoded by mcap-ros2-support alone."""
    with mcap_file(bag).open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        by_topic: dict[str, list] = {}
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            by_topic.setdefault(channel.topic, []).append((message.log_time, decoded))
    return summary, by_topic, {s.name: s for s in summary.schemas.values()}


def read_with_bha(bag: Path, recover: bool = False) -> dict[str, list]:
    """{topic: [(log_time_ns, deserialized message)]} through bha_ros.bag's reader."""
    by_topic: dict[str, list] = {}
    with BagReader(bag, recover=recover) as reader:
        for message, decoded in reader.decoded():
            by_topic.setdefault(message.topic, []).append((message.log_time_ns, decoded))
    return by_topic


def assert_complete_and_ordered(by_topic: dict[str, list], sent: dict[str, int], reader: str) -> None:
    assert set(by_topic) == set(sent), f"{reader}: topics {sorted(by_topic)}, published {sorted(sent)}"
    for topic, items in by_topic.items():
        seqs = [int(msg.header.frame_id) for _, msg in items]
        assert seqs == list(range(sent[topic])), f"{reader}: {topic} lost or reordered messages"
        log_times = [t for t, _ in items]
        assert all(a <= b for a, b in zip(log_times, log_times[1:])), f"{reader}: {topic} log times go back"
        stamps = [msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec for _, msg in items]
        assert all(a <= b for a, b in zip(stamps, stamps[1:])), f"{reader}: {topic} header stamps go back"


def msg_fields(text: str) -> list[tuple[str, str]]:
    """(type, name) of each field line of a .msg text, comments and blank lines dropped."""
    fields = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            kind, name = line.split()[:2]
            fields.append((kind, name))
    return fields


def type_hash(probe: Probe, topic: str) -> str:
    """RIHS01 hash of the topic's type as the publisher announces it in the ROS graph."""
    info = probe.node.get_publishers_info_by_topic(topic)[0].topic_type_hash
    return str(info)


@pytest.fixture
def probe(ros_domain_id):
    p = Probe(ros_domain_id)
    yield p
    p.close()


def _recorder_in_graph(probe: Probe) -> bool:
    return ("recorder", "/bha") in probe.node.get_node_names_and_namespaces()


def test_sigint_bag_is_complete_at_100hz_for_10s(ros_domain_id, probe, tmp_path):
    bag = tmp_path / "run"
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("recorder", "-p", f"output:={bag}", "-p", f"chunk_duration:={CHUNK_DURATION_S}")
    try:
        # The topics appear only after the recorder runs: all three are found by discovery.
        wait_until(lambda: _recorder_in_graph(probe), 20, "the recorder node in the graph")
        topics = NumberedPublishers(probe, [
            ("/bha/arm_state", ArmState, RELIABLE, arm_state),
            ("/bha/pressure", BellowsPressures, BEST_EFFORT, pressures),
            ("/bha/tip_pose", PoseStamped, TRANSIENT_LOCAL, tip_pose),
        ])
        topics.wait_matched()
        topics.run(count=int(10 * RATE_HZ))
        wait_on_disk(bag, topics.sent)
        assert nodes.stop_node("recorder") == 0, nodes.log("recorder")
        hashes = {t: type_hash(probe, t) for t in topics.sent}
    finally:
        nodes.stop()
    sent = topics.sent
    assert sent == {t: 1000 for t in sent}
    # It really was 100 Hz for 10 s: 999 periods from first to last, late by 0.5 s at most.
    assert 9.99 - 1e-3 <= topics.sent_at_s[-1] - topics.sent_at_s[0] <= 9.99 + 0.5

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [mcap_file(bag).name]
    assert meta["message_count"] == sum(sent.values())
    listed = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {name: t["message_count"] for name, t in listed.items()} == sent
    types = {"/bha/arm_state": "bha_msgs/msg/ArmState", "/bha/pressure": "bha_msgs/msg/BellowsPressures",
             "/bha/tip_pose": "geometry_msgs/msg/PoseStamped"}
    for name, t in listed.items():
        md = t["topic_metadata"]
        assert md["type"] == types[name] and md["serialization_format"] == "cdr"
        assert md["type_description_hash"] == hashes[name]
    # The publishers' QoS, as offered, is stored for `ros2 bag play` to offer again.
    assert listed["/bha/pressure"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert listed["/bha/tip_pose"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert listed["/bha/arm_state"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "reliable"

    assert_complete_and_ordered(read_with_bha(bag), sent, "bha_ros.bag")

    summary, by_topic, schemas = read_with_mcap(bag)
    assert_complete_and_ordered(by_topic, sent, "mcap")
    assert summary.statistics.message_count == sum(sent.values())
    assert set(schemas) == set(types.values())
    for schema in schemas.values():
        assert schema.encoding == "ros2msg" and schema.data
    # ArmState's schema: its own fields exactly as the package's .msg declares them, then
    # the definition of every nested type it uses.
    text = schemas["bha_msgs/msg/ArmState"].data.decode()
    own, *nested = re.split(r"^=+\n", text, flags=re.M)
    assert msg_fields(own) == msg_fields(ARM_STATE_MSG.read_text())
    nested_names = {block.splitlines()[0] for block in nested}
    assert nested_names >= {"MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: geometry_msgs/Point",
                            "MSG: geometry_msgs/Pose", "MSG: geometry_msgs/Quaternion",
                            "MSG: geometry_msgs/Twist", "MSG: geometry_msgs/Vector3"}
    # Decoded content equals what was built for that sequence number.
    for seq in (0, 517, 999):
        _, got = by_topic["/bha/arm_state"][seq]
        want = arm_state(seq)
        assert len(got.node_positions) == 60 and list(got.node_counts) == [10] * 6
        assert [(p.x, p.y, p.z) for p in got.node_positions] == [(p.x, p.y, p.z) for p in want.node_positions]
        assert list(got.bellows_names) == list(BELLOWS_NAMES)
        assert list(by_topic["/bha/pressure"][seq][1].pressures) == list(pressures(seq).pressures)
        assert by_topic["/bha/tip_pose"][seq][1].pose.position.x == tip_pose(seq).pose.position.x


def test_sigterm_given_topics_late_and_latched_via_bha_record(ros_domain_id, probe, tmp_path):
    bag = tmp_path / "given"
    log = (tmp_path / "bha_record.log").open("w")
    # `bha record` replaces itself with the recorder: the signal reaches the node directly.
    proc = subprocess.Popen(
        [str(find_executable("bha")), "record", str(bag), "--topics", "pressure", "late/tip_pose", "latched"],
        env=node_env(ros_domain_id), stdout=log, stderr=subprocess.STDOUT)
    try:
        early = NumberedPublishers(probe, [("/bha/pressure", BellowsPressures, RELIABLE, pressures)])
        early.wait_matched()  # the recorder is running now
        unlisted = probe.node.create_publisher(BellowsPressures, "/bha/not_listed", RELIABLE)
        early.run(count=50)
        # Published before the recorder can have found the topic: it gets them only by
        # subscribing transient local, as the publisher offers.
        latched = NumberedPublishers(probe, [("/bha/latched", BellowsPressures, TRANSIENT_LOCAL, pressures)])
        for _ in range(50):
            latched.tick()
        assert latched.pubs[0][1].get_subscription_count() == 0
        late = NumberedPublishers(probe, [("/bha/late/tip_pose", PoseStamped, BEST_EFFORT, tip_pose)])
        late.wait_matched()
        latched.wait_matched()
        for seq in range(50):
            unlisted.publish(pressures(seq))
        late.run(count=50)
        sent = {**early.sent, **latched.sent, **late.sent}
        wait_on_disk(bag, sent)
        assert unlisted.get_subscription_count() == 0
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(15) == 0, (tmp_path / "bha_record.log").read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        log.close()

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]} == sent
    summary, by_topic, _ = read_with_mcap(bag)
    assert summary is not None and summary.statistics.message_count == sum(sent.values())
    assert_complete_and_ordered(by_topic, sent, "mcap")
    assert_complete_and_ordered(read_with_bha(bag), sent, "bha_ros.bag")


def test_sigkill_keeps_all_but_the_last_chunk(ros_domain_id, probe, tmp_path):
    # On disk within chunk_duration of arrival (plus the 0.1 s flush timer), in practice;
    # allowed: three chunk durations, for DDS delivery and scheduling on a loaded machine.
    lost_window_s = 3 * CHUNK_DURATION_S
    bag = tmp_path / "killed"
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    recorder = nodes.run("recorder", "-p", f"output:={bag}", "-p", f"chunk_duration:={CHUNK_DURATION_S}")
    try:
        topics = NumberedPublishers(probe, [
            ("/bha/arm_state", ArmState, RELIABLE, arm_state),
            ("/bha/pressure", BellowsPressures, BEST_EFFORT, pressures),
        ])
        topics.wait_matched()
        killed_at: list[float] = []

        def kill_after_4s() -> bool:
            if not killed_at and len(topics.sent_at_s) >= 4 * RATE_HZ:
                killed_at.append(time.monotonic())
                recorder.send_signal(signal.SIGKILL)
            return bool(killed_at) and time.monotonic() > killed_at[0] + 0.2

        topics.run(count=int(10 * RATE_HZ), stop=kill_after_4s)
        assert recorder.wait(10) == -signal.SIGKILL
    finally:
        nodes.stop()
    assert killed_at, "the recorder was not killed"
    must_have = sum(1 for t in topics.sent_at_s if t < killed_at[0] - lost_window_s)
    assert must_have >= 2 * RATE_HZ  # the bound is not empty

    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(BagError, match="recover"):
        BagReader(bag).open()

    by_topic = read_with_bha(bag, recover=True)
    counts = {t: len(items) for t, items in by_topic.items()}
    assert set(counts) == set(topics.sent)
    for topic, items in by_topic.items():
        # What survives is a gap-free prefix of what was sent, and nothing older than the
        # window before the kill is missing.
        assert [int(m.header.frame_id) for _, m in items] == list(range(len(items)))
        assert len(items) >= must_have, f"{topic}: {len(items)} recovered, {must_have} sent before the window"
        assert len(items) <= topics.sent[topic]

    result = subprocess.run([str(find_executable("bha")), "bag", "info", "--recover", str(bag)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    shown = {m[0]: int(m[1]) for m in re.findall(r"Topic: (\S+)\s*\|.*?\| Count: (\d+)", result.stdout)}
    assert shown == counts
    assert "incomplete" in result.stdout


@pytest.mark.parametrize("make_args,message", [
    (lambda tmp: ["-p", f"output:={tmp}"], "exists already; a bag is never overwritten"),
    (lambda tmp: ["-p", f"output:={tmp}/new", "-p", "compression:=bogus"], "compression: 'bogus' is not allowed"),
])
def test_bad_output_or_parameter_is_one_line_and_exit_2(ros_domain_id, tmp_path, make_args, message):
    result = subprocess.run([str(find_executable("recorder")), "--ros-args", *make_args(tmp_path)],
                            env=node_env(ros_domain_id), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [result.stderr.strip()]
    assert result.stderr.startswith("[recorder] error: ") and message in result.stderr
    assert not (tmp_path / "new").exists()
