"""Which topics the live viewer serves and how each becomes a Foxglove channel.

The channels carry the ROS messages as they are on the wire (CDR, `cdr` message encoding)
with the ros2msg schema rosbag2 writes into a bag for the same type (bha_ros.bag.typestore):
a Foxglove layout reads the live server and a recorded bag alike (same topic names, same
fields). Pure: no rclpy, no Foxglove SDK.
"""
from __future__ import annotations

from dataclasses import dataclass

from rosbags.typesys import TypesysError

from bha_ros.bag.errors import BagError
from bha_ros.bag.typestore import default_typestore, message_definition
from bha_ros.errors import BhaError

MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"


@dataclass(frozen=True)
class ViewTopic:
    """One topic of the suite the viewer forwards.

    Attributes:
        name: relative to the suite's namespace, or absolute (/tf, /diagnostics).
        msgtype: the ROS type, "pkg/msg/Name".
        latched: published once with transient-local durability (robot_description,
            /tf_static): the viewer keeps the last one and sends it again to every client
            that subscribes later.
    """

    name: str
    msgtype: str
    latched: bool = False

    def resolved(self, namespace: str) -> str:
        """The absolute topic name under `namespace` ("bha", "/bha" or "/")."""
        if self.name.startswith("/"):
            return self.name
        ns = "/" + namespace.strip("/")
        return f"{ns.rstrip('/')}/{self.name}"


# What the suite publishes that a viewer shows: the 3-D scene (frames, the URDF, the bellows,
# the target and the tip's path), the pressures, the tip (true, estimated, target) and the
# nodes' diagnostics (the controller's tip error among them).
VIEW_TOPICS: tuple[ViewTopic, ...] = (
    ViewTopic("/tf", "tf2_msgs/msg/TFMessage"),
    ViewTopic("/tf_static", "tf2_msgs/msg/TFMessage", latched=True),
    ViewTopic("robot_description", "std_msgs/msg/String", latched=True),
    ViewTopic("markers", "visualization_msgs/msg/MarkerArray"),
    ViewTopic("tracking_markers", "visualization_msgs/msg/MarkerArray"),
    ViewTopic("arm_state", "bha_msgs/msg/ArmState"),
    ViewTopic("tip_pose", "geometry_msgs/msg/PoseStamped"),
    ViewTopic("tip_estimate", "geometry_msgs/msg/PoseWithCovarianceStamped"),
    ViewTopic("tip_target", "geometry_msgs/msg/PointStamped"),
    ViewTopic("joint_states", "sensor_msgs/msg/JointState"),
    ViewTopic("pressure", "bha_msgs/msg/BellowsPressures"),
    ViewTopic("pressure_setpoint", "bha_msgs/msg/BellowsPressures"),
    ViewTopic("pressure_readback", "bha_msgs/msg/BellowsPressures"),
    ViewTopic("string_pots", "bha_msgs/msg/StringPotReadings"),
    ViewTopic("board_sensors", "bha_msgs/msg/BoardSensors"),
    ViewTopic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
)


@dataclass(frozen=True)
class ChannelSpec:
    """A Foxglove channel: topic, message encoding and schema (name, encoding, text)."""

    topic: str
    schema_name: str
    schema_text: str
    latched: bool
    message_encoding: str = MESSAGE_ENCODING
    schema_encoding: str = SCHEMA_ENCODING


def channel_spec(topic: ViewTopic, namespace: str) -> ChannelSpec:
    """The Foxglove channel that carries `topic` under `namespace`.

    Raises:
        BhaError: the type is unknown to the typestore (not a standard or bha_msgs type).
    """
    try:
        text, _hash = message_definition(default_typestore(), topic.msgtype)
    except (BagError, TypesysError, ValueError) as exc:  # ValueError: not pkg/msg/Name
        raise BhaError(f"viewer topic {topic.name}: type {topic.msgtype!r} has no message definition ({exc})") from None
    return ChannelSpec(topic.resolved(namespace), topic.msgtype, text, topic.latched)


def channel_specs(namespace: str, topics: tuple[ViewTopic, ...] = VIEW_TOPICS) -> list[ChannelSpec]:
    """Every viewer channel under `namespace`, in VIEW_TOPICS order."""
    return [channel_spec(t, namespace) for t in topics]
