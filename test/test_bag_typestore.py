"""Message definitions and type hashes the writer embeds, checked against rosidl's output."""
from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from bha_ros.bag import BagError, BagReader, BagWriter
from bha_ros.bag.messages import header, point_stamped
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


def _move_tip_hashes() -> dict[str, str]:
    generated = bha_msgs_dir().parent / "action" / "MoveTip.json"
    if not generated.exists():
        pytest.skip(f"bha_msgs not built with rosidl ({generated} missing): run `make setup`")
    return {h["type_name"]: h["hash_string"] for h in json.loads(generated.read_text())["type_hashes"]}


# What the MoveTip action puts on the graph: feedback, and with introspection the events.
ACTION_TOPIC_TYPES = ("bha_msgs/action/MoveTip_FeedbackMessage", "bha_msgs/action/MoveTip_SendGoal_Event",
                      "bha_msgs/action/MoveTip_GetResult_Event")


def test_every_move_tip_message_type_has_rosidls_hash():
    """Each X_* message type rosidl generated for MoveTip (its JSON names them all) is in the
    typestore, with rosidl's hash; the services themselves (X_SendGoal, X_GetResult) are not
    messages."""
    hashes = _move_tip_hashes()
    names = [n for n in hashes if n.startswith("bha_msgs/action/MoveTip_")
             and n not in ("bha_msgs/action/MoveTip_SendGoal", "bha_msgs/action/MoveTip_GetResult")]
    assert set(ACTION_TOPIC_TYPES) <= set(names)
    for name in names:
        assert message_definition(default_typestore(), name)[1] == hashes[name], name


def test_action_topics_round_trip_through_a_bag(tmp_path):
    """The action's topic types written and read back, also from the definitions embedded in
    the bag only (an empty typestore). mcap_ros2's decoder cannot serve here: its .msg parser
    refuses type names with "_", which every generated action type has."""
    store = default_typestore()
    t = store.types
    uuid = t["unique_identifier_msgs/msg/UUID"](uuid=np.arange(16, dtype=np.uint8))
    goal = t["bha_msgs/action/MoveTip_Goal"](target=point_stamped([0.1, 0.0, 0.3], 5), tolerance=0.002,
                                             duration=2.0)
    stamp = t["builtin_interfaces/msg/Time"](sec=5, nanosec=0)
    info = t["service_msgs/msg/ServiceEventInfo"](event_type=1, stamp=stamp, client_gid=np.zeros(16, np.uint8),
                                                 sequence_number=1)
    messages = {
        "/bha/move_tip/_action/feedback": t["bha_msgs/action/MoveTip_FeedbackMessage"](
            goal_id=uuid, feedback=t["bha_msgs/action/MoveTip_Feedback"](error=0.01, phase="moving", elapsed=0.5)),
        "/bha/move_tip/_action/send_goal/_service_event": t["bha_msgs/action/MoveTip_SendGoal_Event"](
            info=info, request=[t["bha_msgs/action/MoveTip_SendGoal_Request"](goal_id=uuid, goal=goal)], response=[]),
        "/bha/move_tip/_action/cancel_goal/_service_event": t["action_msgs/srv/CancelGoal_Event"](
            info=info, request=[], response=[t["action_msgs/srv/CancelGoal_Response"](return_code=0, goals_canceling=[
                t["action_msgs/msg/GoalInfo"](goal_id=uuid, stamp=stamp)])]),
    }
    with BagWriter(tmp_path / "bag") as bag:
        for topic, msg in messages.items():
            bag.write(topic, msg.__msgtype__, bytes(store.serialize_cdr(msg, msg.__msgtype__)), 7)
    decoded = {}
    with (tmp_path / "bag" / "bag_0.mcap").open("rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            assert schema.encoding == "ros2msg"
            alone = get_typestore(Stores.EMPTY)
            types = get_types_from_msg(schema.data.decode(), schema.name)
            alone.register(types)
            # rosbags files a pkg/srv type under pkg/srv/msg: find it by its short name
            (name,) = [k for k in types if k.rsplit("/", 1)[1] == schema.name.rsplit("/", 1)[1]]
            decoded[channel.topic] = alone.deserialize_cdr(message.data, name)
    assert decoded["/bha/move_tip/_action/feedback"].feedback.phase == "moving"
    assert decoded["/bha/move_tip/_action/send_goal/_service_event"].request[0].goal.target.point.z == 0.3
    assert decoded["/bha/move_tip/_action/cancel_goal/_service_event"].response[0].goals_canceling[0].stamp.sec == 5
    with BagReader(tmp_path / "bag") as bag:
        ours = {message.topic: obj for message, obj in bag.decoded()}
    assert ours["/bha/move_tip/_action/send_goal/_service_event"].request[0].goal.tolerance == 0.002
    assert ours["/bha/move_tip/_action/feedback"].feedback.error == 0.01


def test_end_effector_actions_and_vendor_messages_round_trip_through_a_bag(tmp_path):
    """What moves the gripper and the rotation (control_msgs' GripperCommand, bha_msgs'
    Rotate) and the vendor's interface (robotino_msgs) are recordable: their types are in the
    default typestore, written to a bag and read back with their field values."""
    store = default_typestore()
    t = store.types
    uuid = t["unique_identifier_msgs/msg/UUID"](uuid=np.arange(16, dtype=np.uint8))
    feedback = t["control_msgs/action/GripperCommand_Feedback"](position=0.031, effort=float("nan"), stalled=True,
                                                                reached_goal=False)
    rotate = next(n for n in t if n.startswith("bha_msgs/action/Rotate_Feedback") and "Message" not in n)
    readings = t["robotino_msgs/msg/BHAReadings"]
    fields = {f for f, _ in store.fielddefs["robotino_msgs/msg/BHAReadings"][1]}
    assert {"pressures", "pressureSensor", "stringPots", "foilPot"} <= fields
    messages = {
        "/bha/gripper_cmd/_action/feedback": t["control_msgs/action/GripperCommand_FeedbackMessage"](
            goal_id=uuid, feedback=feedback),
        "/bha_readings": readings(**{"stamp": t["builtin_interfaces/msg/Time"](sec=7, nanosec=0),
                                     "pressures": np.full(8, 0.25, np.float32), "pressureSensor": True,
                                     "stringPots": np.arange(6, dtype=np.float32), "foilPot": 2.5}),
    }
    with BagWriter(tmp_path / "bag") as bag:
        for topic, msg in messages.items():
            bag.write(topic, msg.__msgtype__, bytes(store.serialize_cdr(msg, msg.__msgtype__)), 7)
    with BagReader(tmp_path / "bag") as bag:
        ours = {message.topic: obj for message, obj in bag.decoded()}
    assert ours["/bha/gripper_cmd/_action/feedback"].feedback.position == 0.031
    assert ours["/bha/gripper_cmd/_action/feedback"].feedback.stalled
    assert list(ours["/bha_readings"].pressures) == [0.25] * 8 and ours["/bha_readings"].foilPot == 2.5
    assert rotate in store.fielddefs
