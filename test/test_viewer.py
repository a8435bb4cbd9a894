"""The live viewer (`bha view`, the viewer node): Foxglove WebSocket channels for the suite's
topics, checked with a client of the Foxglove WebSocket protocol (bha_ros.viewer.client,
written from the specification) that subscribes and decodes with the advertised schemas."""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from bha_ros.bag import messages as msgs
from bha_ros.bag.typestore import default_typestore
from bha_ros.errors import BhaError
from bha_ros.viewer.client import FoxgloveClient
from bha_ros.viewer.server import FoxgloveBridge
from bha_ros.viewer.topics import VIEW_TOPICS, ViewTopic, channel_spec, channel_specs

REPO = Path(__file__).resolve().parents[1]


def test_topics_resolve_under_the_namespace():
    assert ViewTopic("tip_pose", "x").resolved("bha") == "/bha/tip_pose"
    assert ViewTopic("tip_pose", "x").resolved("/arm2/") == "/arm2/tip_pose"
    assert ViewTopic("tip_pose", "x").resolved("/") == "/tip_pose"
    assert ViewTopic("/tf", "x").resolved("bha") == "/tf"


def test_the_layout_reads_only_served_topics():
    """foxglove/bha.json works against the live server as against a bag: every topic it names
    is a channel of the viewer under the default namespace."""
    layout = (REPO / "foxglove" / "bha.json").read_text()
    named = set(re.findall(r'"(/bha/[a-z_/]+)', layout))
    assert named, "the layout names no /bha topic"
    served = {s.topic for s in channel_specs("bha")}
    assert named <= served, named - served


def _schema_fields(text: str) -> dict[str, dict[str, str]]:
    """A ros2msg schema as {type: {field: field type}}; "" is the channel's own type."""
    types: dict[str, dict[str, str]] = {}
    for n, section in enumerate(re.split(r"^=+\n", text, flags=re.MULTILINE)):
        lines = [ln.split("#")[0].strip() for ln in section.splitlines()]
        name = "" if n == 0 else lines.pop(0).removeprefix("MSG: ")
        types[name] = {ln.split()[1]: ln.split()[0] for ln in lines if ln and "=" not in ln}
    return types


def test_every_field_the_layout_plots_is_in_the_served_schema():
    """The layout's message paths (topic.field.field[index]) resolve in the schema the live
    channel advertises, as they do in a bag."""
    layout = json.loads((REPO / "foxglove" / "bha.json").read_text())
    paths = [p["value"] for panel in layout["configById"].values() for p in panel.get("paths", [])]
    assert paths, "the layout plots nothing"
    specs = {s.topic: s for s in channel_specs("bha")}
    for path in paths:
        topic, _, fields = path.partition(".")
        types = _schema_fields(specs[topic].schema_text)
        current = ""
        for field in fields.split("."):
            name = re.sub(r"\[\d+\]$", "", field)
            assert name in types[current], f"{path}: no field {name!r} in {current or specs[topic].schema_name}"
            kind = re.sub(r"\[.*\]$", "", types[current][name])
            current = kind  # a message type names its section; a primitive ends the path


def test_channel_schema_is_the_bags_ros2msg_definition():
    spec = channel_spec(ViewTopic("tip_pose", "geometry_msgs/msg/PoseStamped"), "bha")
    assert (spec.topic, spec.schema_name, spec.message_encoding, spec.schema_encoding) == (
        "/bha/tip_pose", "geometry_msgs/msg/PoseStamped", "cdr", "ros2msg")
    assert spec.schema_text.startswith("std_msgs/Header header\ngeometry_msgs/Pose pose\n")
    assert "MSG: geometry_msgs/Point" in spec.schema_text
    assert {t.name for t in VIEW_TOPICS if t.latched} == {"/tf_static", "robot_description"}


def test_unknown_type_is_a_one_line_error():
    with pytest.raises(BhaError, match="viewer topic x: type 'nope/msg/Nope' has no message definition"):
        channel_spec(ViewTopic("x", "nope/msg/Nope"), "bha")


def test_bad_port_refused():
    with pytest.raises(BhaError, match="viewer port 70000: allowed 0..65535"):
        FoxgloveBridge([], port=70000)


@pytest.fixture
def bridge():
    server = FoxgloveBridge(channel_specs("bha"), port=0)
    yield server
    server.stop()


def test_client_subscribes_and_decodes_a_forwarded_message(bridge):
    pose = msgs.pose_stamped([0.1, -0.02, 0.45, 0.0, 0.0, 0.0, 1.0], 1_234_000_000_567)
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as client:
        channels = client.wait_for_channels(["/bha/tip_pose", "/bha/arm_state"])
        assert channels["/bha/tip_pose"].schema_name == "geometry_msgs/msg/PoseStamped"
        client.subscribe([channels["/bha/tip_pose"]])
        deadline = time.monotonic() + 5
        got = None
        while got is None and time.monotonic() < deadline:
            bridge.forward("/bha/tip_pose", msgs.serialize(pose), 42)  # until the subscription is in
            got = client.receive(0.2)
        assert got is not None and got.topic == "/bha/tip_pose" and got.log_time_ns == 42
        decoded = client.decode(got)
        assert decoded.pose.position.x == pytest.approx(0.1) and decoded.pose.position.z == pytest.approx(0.45)
        assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (1234, 567)


def test_latched_message_reaches_a_client_that_subscribes_later(bridge):
    urdf = default_typestore().types["std_msgs/msg/String"](data="<robot name='bha'/>")
    bridge.forward("/bha/robot_description", msgs.serialize(urdf), 7)  # before any client
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as client:
        channel = client.wait_for_channels(["/bha/robot_description"])["/bha/robot_description"]
        client.subscribe([channel])
        got = client.receive(5.0)
        assert got is not None and client.decode(got).data == "<robot name='bha'/>"


def test_server_info_names_the_viewer(bridge):
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as client:
        client.wait_for_channels(["/tf"])
        assert client.server_info.get("name") == "bha_ros viewer"


def test_cli_refuses_a_bad_port(capsys):
    import bha_ros.cli

    assert bha_ros.cli.main(["view", "--port", "-1"]) == 2
    assert "--port -1 not allowed: 0..65535" in capsys.readouterr().err


@pytest.mark.ros
def test_live_simulator_seen_through_the_viewer_node(ros_domain_id, tmp_path):
    """The simulator and the viewer node as processes: a WebSocket client gets the URDF, /tf,
    the bellows markers, arm_state and tip_pose live, decoded with the advertised schemas."""
    from ros_harness import NodeProcesses
    from waiting import wait_until

    nodes = NodeProcesses(ros_domain_id, tmp_path)
    port = _free_tcp_port()
    nodes.run("simulator", "-p", "model:=paper")
    nodes.run("viewer", "-p", f"port:={port}")
    wanted = ["/bha/tip_pose", "/bha/arm_state", "/tf", "/bha/markers", "/bha/robot_description"]
    try:
        client = _connect(f"ws://127.0.0.1:{port}", nodes)
        with client:
            channels = client.wait_for_channels(wanted, timeout_s=10)
            client.subscribe(channels.values())
            seen: dict[str, object] = {}

            def read() -> bool:
                got = client.receive(0.2)
                if got is not None:
                    seen.setdefault(got.topic, client.decode(got))
                return set(wanted) <= set(seen)

            wait_until(read, 60, f"live messages on {wanted} (seen: {sorted(seen)})", period_s=0.0)
        state = seen["/bha/arm_state"]
        assert list(state.bellows_names) == ["s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3"]
        tip = seen["/bha/tip_pose"]
        assert tip.header.frame_id == "bha_base" and tip.pose.position.z > 0.1  # up the arm, m
        assert abs(tip.header.stamp.sec - time.time()) < 30  # live: stamped by the running simulator
        assert "<robot" in seen["/bha/robot_description"].data
        assert any(t.child_frame_id.endswith("tip") for t in seen["/tf"].transforms)
    finally:
        codes = {name: nodes.stop_node(name) for name in ("viewer", "simulator")}
    assert codes == {"viewer": 0, "simulator": 0}, nodes.log("viewer")


def _free_tcp_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _connect(url: str, nodes) -> FoxgloveClient:
    deadline = time.monotonic() + 60
    while True:
        try:
            return FoxgloveClient(url, open_timeout_s=2)
        except BhaError:
            if time.monotonic() > deadline:
                raise AssertionError(f"viewer never listened on {url}: {nodes.log('viewer')}") from None
            time.sleep(0.2)

