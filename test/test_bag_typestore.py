"""Message definitions and type hashes the writer embeds, checked against rosidl's output."""
from __future__ import annotations

import json

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_typestore

from bha_ros.bag import BagError, BagReader, BagWriter
from bha_ros.bag.messages import header
from bha_ros.bag.typestore import bha_msgs_dir, default_typestore, message_definition

BHA_TYPES = ("ArmState", "BellowsPressures")


@pytest.mark.parametrize("name", BHA_TYPES)
def test_bha_msgs_hash_matches_rosidl(name):
    """rosidl writes each type's RIHS01 hash into the installed <Name>.json next to the .msg;
    when the package is built, our hash (rosbags, from the .msg text) must be the same."""
    generated = bha_msgs_dir() / f"{name}.json"
    if not generated.exists():
        pytest.skip(f"bha_msgs not built with rosidl ({generated} missing): run `make build`")
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(generated.read_text())["type_hashes"]}
    _, rihs01 = message_definition(default_typestore(), f"bha_msgs/msg/{name}")
    assert rihs01 == hashes[f"bha_msgs/msg/{name}"]


@pytest.fixture
def demo_prefix(tmp_path, monkeypatch):
    """An ament prefix with a package demo_msgs the Kilted typestore does not know:
    Thing uses Part (same package) and std_msgs/Header (standard)."""
    share = tmp_path / "share"
    (share / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (share / "ament_index" / "resource_index" / "packages" / "demo_msgs").write_text("")
    (share / "demo_msgs" / "msg").mkdir(parents=True)
    (share / "demo_msgs" / "msg" / "Thing.msg").write_text(
        "# a demo\nstd_msgs/Header header\nPart[] parts\nfloat64 mass_kg 1.5\n")
    (share / "demo_msgs" / "msg" / "Part.msg").write_text("string name\nint32 count\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    return tmp_path


def test_unknown_type_is_loaded_from_the_ament_index(demo_prefix, tmp_path):
    store = default_typestore()
    text, rihs01 = message_definition(store, "demo_msgs/msg/Thing")
    assert "MSG: demo_msgs/Part" in text and rihs01.startswith("RIHS01_")
    thing = store.types["demo_msgs/msg/Thing"]
    part = store.types["demo_msgs/msg/Part"]
    msg = thing(header=header(7), parts=[part(name="a", count=2), part(name="b", count=3)], mass_kg=2.0)
    with BagWriter(tmp_path / "bag") as bag:
        bag.write("/demo", "demo_msgs/msg/Thing", bytes(store.serialize_cdr(msg, "demo_msgs/msg/Thing")), 7)
    # Independent decoder, from the definition embedded in the bag only.
    with (tmp_path / "bag" / "bag_0.mcap").open("rb") as stream:
        ((_, _, _, decoded),) = list(make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert [(p.name, p.count) for p in decoded.parts] == [("a", 2), ("b", 3)] and decoded.mass_kg == 2.0
    with BagReader(tmp_path / "bag") as bag:
        ((_, obj),) = list(bag.decoded())
    assert obj.parts[1].count == 3


def test_type_missing_everywhere_is_named(demo_prefix, tmp_path):
    (demo_prefix / "share" / "demo_msgs" / "msg" / "Part.msg").unlink()
    with pytest.raises(BagError, match=r"'demo_msgs/msg/Part' \(used by demo_msgs/msg/Thing\).*ament index"):
        message_definition(get_typestore(Stores.ROS2_KILTED), "demo_msgs/msg/Thing")
    with BagWriter(tmp_path / "b") as bag, pytest.raises(BagError, match="unknown message type 'no_msgs/msg/X'"):
        bag.add_topic("/x", "no_msgs/msg/X")
