"""Bags not written by us (rosbags' rosbag2 writer, the same layout `ros2 bag record` writes,
MCAP and sqlite3 storage) are read by BagReader; the `bha bag` commands on them."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import bha_ros.cli
from bha_ros.bag import BagReader, BagWriter, qos_profile
from bha_ros.bag import messages as msgs
from bha_ros.bag.typestore import default_typestore, message_definition
from bha_ros.names import BELLOWS_NAMES

T0_NS = 1_700_000_000_000_000_000
N = 50


@pytest.fixture
def bha(capsys):
    """Run `bha ARGS...` in-process; returns (status, stdout, stderr)."""
    def run(*argv: str) -> tuple[int, str, str]:
        status = bha_ros.cli.main([str(a) for a in argv])
        out = capsys.readouterr()
        return status, out.out, out.err

    return run


def rosbags_bag(path, storage: StoragePlugin) -> None:
    store = default_typestore()
    with Writer(path, version=9, storage_plugin=storage) as writer:
        pressure = writer.add_connection("/arm1/pressure", msgs.BELLOWS_PRESSURES, typestore=store,
                                         offered_qos_profiles=[qos_profile(reliability="best_effort")])
        target = writer.add_connection("/arm1/tip_target", msgs.POINT_STAMPED, typestore=store)
        for i in range(N):
            stamp = T0_NS + i * 10_000_000
            values = msgs.bellows_pressures(BELLOWS_NAMES, np.full(6, i * 100.0), stamp)
            writer.write(pressure, stamp, msgs.serialize(values))
            writer.write(target, stamp + 1, msgs.serialize(msgs.point_stamped([i, 2 * i, 3 * i], stamp + 1)))


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_reads_rosbags_written_bag(tmp_path, storage):
    rosbags_bag(tmp_path / "theirs", storage)
    with BagReader(tmp_path / "theirs") as bag:
        assert {t: s.message_count for t, s in bag.topics.items()} == {"/arm1/pressure": N, "/arm1/tip_target": N}
        assert bag.topics["/arm1/pressure"].offered_qos[0].reliability.name == "BEST_EFFORT"
        assert bag.duration_ns == (N - 1) * 10_000_000 + 1
        values = [obj.point.y for m, obj in bag.decoded(["/arm1/tip_target"])]
    assert values == [2.0 * i for i in range(N)]


def test_recover_reads_rosbags_mcap_without_its_metadata(tmp_path):
    rosbags_bag(tmp_path / "theirs", StoragePlugin.MCAP)
    (tmp_path / "theirs" / "metadata.yaml").unlink()
    with BagReader(tmp_path / "theirs", recover=True) as bag:
        assert bag.recovery.complete
        assert bag.message_count == 2 * N
        stamps = [obj.header.stamp.nanosec for _, obj in bag.decoded(["/arm1/pressure"])]
    assert stamps == [(i * 10_000_000) % 1_000_000_000 for i in range(N)]


def test_embedded_definition_wins_over_the_default(tmp_path):
    """A bag recorded with another version of a bha_msgs type is decoded with its own definition."""
    old_def = "std_msgs/Header header\nfloat64[] pressures\n"
    store = default_typestore()
    header_def = message_definition(store, "std_msgs/msg/Header")[0]
    full_def = old_def + "=" * 80 + "\nMSG: std_msgs/Header\n" + header_def
    old_store = get_typestore(Stores.ROS2_KILTED)
    old_store.register(get_types_from_msg(old_def, msgs.BELLOWS_PRESSURES))
    old_msg = old_store.types[msgs.BELLOWS_PRESSURES](header=msgs.header(5), pressures=np.array([1.5, 2.5]))
    with BagWriter(tmp_path / "old") as bag:
        bag.add_topic("/p", msgs.BELLOWS_PRESSURES, msgdef=full_def,
                      type_hash=old_store.hash_rihs01(msgs.BELLOWS_PRESSURES))
        bag.write("/p", msgs.BELLOWS_PRESSURES, bytes(old_store.serialize_cdr(old_msg, msgs.BELLOWS_PRESSURES)), 5)
    with BagReader(tmp_path / "old") as bag:
        ((_, obj),) = list(bag.decoded())
    assert list(obj.pressures) == [1.5, 2.5] and not hasattr(obj, "names")


def test_cli_info_export_and_errors(tmp_path, bha):
    rosbags_bag(tmp_path / "b", StoragePlugin.MCAP)
    status, out, _ = bha("bag", "info", tmp_path / "b")
    assert status == 0
    assert "Messages:          100" in out
    assert "Topic: /arm1/pressure   | Type: bha_msgs/msg/BellowsPressures | Count: 50" in out

    status, out, _ = bha("bag", "info", tmp_path / "b", "--json")
    info = json.loads(out)
    assert info["message_count"] == 2 * N and info["duration_s"] == pytest.approx(((N - 1) * 10_000_000 + 1) / 1e9)

    csv_path = tmp_path / "t.csv"
    status, out, _ = bha("bag", "export", tmp_path / "b", "--topic", "/arm1/tip_target", "--csv", csv_path)
    assert status == 0 and f"wrote {N} rows" in out
    with csv_path.open() as stream:
        rows = list(csv.DictReader(stream))
    assert list(rows[0]) == ["log_time_ns", "time_s", "header.stamp.sec", "header.stamp.nanosec",
                             "point.x", "point.y", "point.z"]
    assert [float(r["point.z"]) for r in rows] == [3.0 * i for i in range(N)]
    assert float(rows[-1]["time_s"]) == pytest.approx((N - 1) * 0.01 + 1e-9)

    status, _, err = bha("bag", "export", tmp_path / "b", "--topic", "/arm1/tip_target", "--csv", csv_path)
    assert status == 2 and "exists already; pass --force" in err
    status, _, err = bha("bag", "export", tmp_path / "b", "--topic", "/nope", "--csv", tmp_path / "x.csv")
    assert status == 2
    assert err.strip() == (f"bha: error: topic '/nope' is not in bag {tmp_path / 'b'}; "
                           "its topics: /arm1/pressure, /arm1/tip_target")
    status, _, err = bha("bag", "info", tmp_path / "missing")
    assert status == 2 and "no bag at" in err


def test_cli_export_flattens_arrays(tmp_path, bha):
    rosbags_bag(tmp_path / "b", StoragePlugin.MCAP)
    status, _, _ = bha("bag", "export", tmp_path / "b", "--topic", "/arm1/pressure", "--csv", tmp_path / "p.csv")
    assert status == 0
    with (tmp_path / "p.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert [k for k in rows[0] if k.startswith("pressures")] == [f"pressures[{i}]" for i in range(6)]
    assert all(float(r["pressures[5]"]) == 100.0 * i for i, r in enumerate(rows))
