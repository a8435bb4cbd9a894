"""Bags written by BagWriter, read back by rosbags and, independently, by mcap + mcap_ros2.

The data: the default bha topics at 100 Hz for 10 s of simulated time, each message's
content a known function of its index, so every decoded value can be checked exactly.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from bha_ros.bag import BagError, BagReader, BagWriter, qos_profile
from bha_ros.bag import messages as msgs
from bha_ros.bag.typestore import default_typestore
from bha_ros.names import BELLOWS_NAMES
from bha_ros.snapshot import ArmSnapshot

RATE_HZ = 100
DURATION_S = 10
N = RATE_HZ * DURATION_S
T0_NS = 1_700_000_000_000_000_000
PERIOD_NS = 1_000_000_000 // RATE_HZ
NODES_PER_BELLOWS = 6

TOPICS = {
    "/bha/arm_state": msgs.ARM_STATE,
    "/bha/tip_pose": msgs.POSE_STAMPED,
    "/bha/pressure": msgs.BELLOWS_PRESSURES,
    "/bha/pressure_setpoint": msgs.BELLOWS_PRESSURES,
    "/bha/tip_target": msgs.POINT_STAMPED,
}


def tip(i: int) -> np.ndarray:
    return np.array([0.001 * i, -0.002 * i, 0.5 + 1e-4 * i])


def pressures(i: int) -> np.ndarray:
    return 1000.0 * i + np.arange(6)


def snapshot(i: int) -> ArmSnapshot:
    nodes = [np.full((NODES_PER_BELLOWS, 3), 0.01 * b) + i * 1e-5 for b in range(6)]
    plates = np.array([[0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0], [*tip(i), 0.0, 0.0, 0.0, 1.0]])
    return ArmSnapshot(time_s=i / RATE_HZ, pressures_pa=pressures(i), node_positions_m=nodes,
                       bellows_lengths_m=np.full(6, 0.2 + 1e-5 * i), plate_poses=plates,
                       tip_velocity=np.array([i, 0, 0, 0, 0, -i], dtype=float))


def message(topic: str, i: int, stamp_ns: int) -> object:
    if topic == "/bha/arm_state":
        return msgs.arm_state(snapshot(i), BELLOWS_NAMES, stamp_ns)
    if topic == "/bha/tip_pose":
        return msgs.pose_stamped([*tip(i), 0.0, 0.0, 0.0, 1.0], stamp_ns)
    if topic == "/bha/tip_target":
        return msgs.point_stamped(tip(i) + 0.01, stamp_ns)
    return msgs.bellows_pressures(BELLOWS_NAMES, pressures(i) + (0.5 if topic.endswith("setpoint") else 0.0), stamp_ns)


def write_sample_bag(path: Path, **writer_args) -> dict[str, list[int]]:
    """Write N messages per topic; returns the log times written per topic."""
    written: dict[str, list[int]] = {t: [] for t in TOPICS}
    with BagWriter(path, **writer_args) as bag:
        for topic, msgtype in TOPICS.items():
            bag.add_topic(topic, msgtype, [qos_profile(reliability="reliable", depth=10)])
        for i in range(N):
            for k, (topic, msgtype) in enumerate(TOPICS.items()):
                # Topics arrive slightly apart, as from separate publishers.
                stamp = T0_NS + i * PERIOD_NS + k * 1000
                bag.write(topic, msgtype, msgs.serialize(message(topic, i, stamp)), stamp)
                written[topic].append(stamp)
    return written


@pytest.fixture(scope="module")
def sample_bag(tmp_path_factory) -> tuple[Path, dict[str, list[int]]]:
    path = tmp_path_factory.mktemp("bags") / "run"
    return path, write_sample_bag(path)


def test_layout_and_metadata_v9(sample_bag):
    path, written = sample_bag
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "kilted"
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["message_count"] == N * len(TOPICS)
    first = min(min(v) for v in written.values())
    last = max(max(v) for v in written.values())
    assert info["starting_time"]["nanoseconds_since_epoch"] == first
    assert info["duration"]["nanoseconds"] == last - first
    assert info["files"][0]["message_count"] == N * len(TOPICS)
    store = default_typestore()
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert entry["message_count"] == N
        assert meta["type"] == TOPICS[meta["name"]]
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == store.hash_rihs01(meta["type"])
        (qos,) = meta["offered_qos_profiles"]
        assert (qos["history"], qos["depth"], qos["reliability"], qos["durability"]) == (
            "keep_last", 10, "reliable", "volatile")


def test_read_back_with_bagreader_counts_order_and_values(sample_bag):
    path, written = sample_bag
    seen: dict[str, list[int]] = {t: [] for t in TOPICS}
    with BagReader(path) as bag:
        assert bag.message_count == N * len(TOPICS)
        assert {t: s.message_count for t, s in bag.topics.items()} == {t: N for t in TOPICS}
        assert bag.ros_distro == "kilted"
        for message, obj in bag.decoded():
            i = len(seen[message.topic])
            seen[message.topic].append(message.log_time_ns)
            assert obj.header.stamp.sec * 1_000_000_000 + obj.header.stamp.nanosec == message.log_time_ns
            if message.topic == "/bha/arm_state":
                assert list(obj.node_counts) == [NODES_PER_BELLOWS] * 6
                np.testing.assert_array_equal(obj.pressures, pressures(i))
                assert [obj.tip_pose.position.x, obj.tip_pose.position.y, obj.tip_pose.position.z] == list(tip(i))
                assert obj.tip_velocity.angular.z == -i
            elif message.topic == "/bha/pressure_setpoint":
                np.testing.assert_array_equal(obj.pressures, pressures(i) + 0.5)
                assert list(obj.names) == list(BELLOWS_NAMES)
    for topic in TOPICS:
        assert seen[topic] == written[topic]
        assert all(b > a for a, b in zip(seen[topic], seen[topic][1:])), f"{topic} not monotonic"


def test_read_back_with_rosbags_anyreader(sample_bag):
    """rosbags' own high-level reader, with only the definitions embedded in the bag."""
    path, _ = sample_bag
    counts: dict[str, int] = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            obj = reader.deserialize(raw, conn.msgtype)
            assert obj.__msgtype__ == TOPICS[conn.topic]
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert counts == {t: N for t in TOPICS}


def test_read_back_independently_with_mcap_ros2(sample_bag):
    """mcap's reader plus mcap_ros2's decoder (its own CDR and .msg parser) decode every message."""
    path, written = sample_bag
    times: dict[str, list[int]] = {t: [] for t in TOPICS}
    with (path / "run_0.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            i = len(times[channel.topic])
            times[channel.topic].append(message.log_time)
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert schema.name == TOPICS[channel.topic]
            if channel.topic == "/bha/tip_target":
                assert [decoded.point.x, decoded.point.y, decoded.point.z] == list(tip(i) + 0.01)
            elif channel.topic == "/bha/arm_state":
                assert len(decoded.node_positions) == 6 * NODES_PER_BELLOWS
                assert list(decoded.pressures) == list(pressures(i))
    assert times == written
    assert summary.statistics.message_count == N * len(TOPICS)
    for channel in summary.channels.values():
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}


def test_writer_refuses_to_overwrite(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "exists")


@pytest.mark.parametrize(
    ("topic", "msgtype", "match"),
    [
        ("bha/tip_pose", msgs.POSE_STAMPED, "must be absolute"),
        ("/bha/tip_pose", "geometry_msgs/PoseStamped", "pkg/msg/Name"),
        ("/bha/tip_pose", "geometry_msgs/msg/NoSuchType", "unknown message type"),
    ],
)
def test_writer_rejects_bad_names(tmp_path, topic, msgtype, match):
    with BagWriter(tmp_path / "b") as bag, pytest.raises(BagError, match=match):
        bag.write(topic, msgtype, b"\x00\x01\x00\x00", T0_NS)


def test_writer_rejects_type_change_and_bad_time(tmp_path):
    data = msgs.serialize(msgs.point_stamped([0, 0, 0], T0_NS))
    with BagWriter(tmp_path / "b") as bag:
        bag.write("/t", msgs.POINT_STAMPED, data, T0_NS)
        with pytest.raises(BagError, match="recorded as geometry_msgs/msg/PointStamped"):
            bag.write("/t", msgs.POSE_STAMPED, data, T0_NS)
        with pytest.raises(BagError, match="log_time_ns"):
            bag.write("/t", msgs.POINT_STAMPED, data, -1)
    with pytest.raises(BagError, match="not open"):
        bag.write("/t", msgs.POINT_STAMPED, data, T0_NS)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"chunk_duration_s": 0.0}, "chunk_duration_s"), ({"chunk_duration_s": float("nan")}, "chunk_duration_s"),
     ({"chunk_size_bytes": 10}, "chunk_size_bytes"), ({"compression": "gzip"}, "compression")],
)
def test_writer_rejects_bad_settings(tmp_path, kwargs, match):
    with pytest.raises(BagError, match=match):
        BagWriter(tmp_path / "b", **kwargs)


def test_bad_qos_policy_is_named():
    with pytest.raises(BagError, match="reliability 'sometimes' is not one of: .*best_effort"):
        qos_profile(reliability="sometimes")


def test_empty_bag_is_valid(tmp_path):
    with BagWriter(tmp_path / "empty"):
        pass
    with BagReader(tmp_path / "empty") as bag:
        assert bag.message_count == 0 and bag.topics == {}
