"""viewer node: the suite's topics live in Foxglove (its WebSocket protocol), no RViz needed.

Subscribes raw (CDR bytes, no deserialisation) to every topic of bha_ros.viewer.topics'
table under its namespace and forwards each message to a Foxglove WebSocket server
(bha_ros.viewer.server) on the same topic name with the type's ros2msg schema, so the
repository's layout (foxglove/bha.json) reads it as it reads a bag. Bound to 127.0.0.1
unless `host` opens it. Open the Foxglove app, "Open connection", ws://HOST:PORT.
"""
from __future__ import annotations

from collections.abc import Sequence

from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bha_ros.nodes.message_types import message_class
from bha_ros.nodes.parameters import ParamSpec, declare_all
from bha_ros.nodes.runner import run_node
from bha_ros.viewer.server import DEFAULT_HOST, DEFAULT_PORT, FoxgloveBridge
from bha_ros.viewer.topics import VIEW_TOPICS, channel_specs

PARAMS = (
    ParamSpec("host", DEFAULT_HOST, "Address the WebSocket server binds to; 0.0.0.0 = every interface "
              "(no login: only on a trusted network)", read_only=True),
    ParamSpec("port", DEFAULT_PORT, "WebSocket port; 0 = any free port (printed at start)", minimum=0,
              maximum=65535, read_only=True),
)
# Streams: best effort matches every publisher and never holds a publisher back; latched
# topics: reliable and transient local, to receive what was published before we started.
_STREAM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
_LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ViewerNode(Node):
    def __init__(self, context: Context | None = None) -> None:
        super().__init__("viewer", context=context)
        self.p = declare_all(self, PARAMS)
        specs = channel_specs(self.get_namespace())
        self.bridge = FoxgloveBridge(specs, host=self.p["host"], port=self.p["port"])
        clock = self.get_clock()
        for topic, spec in zip(VIEW_TOPICS, specs, strict=True):
            def forward(data: bytes, name: str = spec.topic) -> None:
                self.bridge.forward(name, data, clock.now().nanoseconds)

            self.create_subscription(message_class(topic.msgtype), spec.topic, forward,
                                     _LATCHED_QOS if topic.latched else _STREAM_QOS, raw=True)
        self.get_logger().info(f"Foxglove WebSocket on ws://{self.p['host']}:{self.bridge.port} "
                               f"({len(specs)} topics under {self.get_namespace()})")

    def close(self) -> None:
        self.bridge.stop()


def main(args: Sequence[str] | None = None) -> int:
    return run_node("viewer", ViewerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
