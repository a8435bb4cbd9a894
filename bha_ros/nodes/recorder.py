"""recorder node: writes topics to a rosbag2 bag (MCAP), as `ros2 bag record` would.

By default it records every topic under its namespace, discovered as they appear; the
`topics` parameter names them instead. Each topic is subscribed raw (CDR bytes, no
deserialisation) with the QoS its publishers offer; the bag is written by
bha_ros.bag.writer, which closes a chunk at least every `chunk_duration` seconds, so a
killed recorder loses no more than that. SIGINT/SIGTERM close the bag completely.
When the disk refuses a write (full, removed, read-only) the recorder closes the bag with
what it had accepted (summary and metadata.yaml in the room the writer kept back), prints
one line and exits with status 1.

Like every node it is spun by rclpy's events executor (bha_ros.nodes.runner: a fraction of
the default executor's time per message, docs/performance.md "Recorder"); on SIGINT/SIGTERM
messages that have already arrived are still written before the bag is closed.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from bha_ros.bag.errors import BagWriteError
from bha_ros.bag.qos import qos_profile
from bha_ros.bag.writer import BagWriter
from bha_ros.errors import BhaError
from bha_ros.nodes.message_types import message_class
from bha_ros.nodes.parameters import ParamSpec, declare_all
from bha_ros.nodes.runner import run_node

# After a stop signal: keep taking messages until none arrived for this long, s, but
# at most _DRAIN_MAX_S.
_DRAIN_QUIET_S = 0.1
_DRAIN_MAX_S = 1.0

PARAMS = (
    ParamSpec("output", "", "Bag directory to create (must not exist); empty = bha_<date>_<time> here",
              read_only=True),
    ParamSpec("topics", [""], "Topics to record (absolute or relative); [''] = every topic under the namespace",
              read_only=True),
    ParamSpec("chunk_duration", 0.5, "Longest time a message waits in memory before it is on disk, s",
              minimum=0.05, maximum=10.0, read_only=True),
    ParamSpec("discovery_period", 0.5, "How often new topics are looked for, s", minimum=0.05, maximum=10.0,
              read_only=True),
    ParamSpec("compression", "none", "Chunk compression", read_only=True, choices=("none", "zstd", "lz4")),
)


class RecorderNode(Node):
    def __init__(self, context: Context | None = None) -> None:
        super().__init__("recorder", context=context)
        self.p = declare_all(self, PARAMS)
        out = self.p["output"] or time.strftime("bha_%Y%m%d_%H%M%S")
        wanted = [t for t in self.p["topics"] if t]
        self.wanted = {self.resolve_topic_name(t) for t in wanted} if wanted else None
        self.prefix = self.get_namespace().rstrip("/") + "/"
        self.bag = BagWriter(Path(out), chunk_duration_s=self.p["chunk_duration"],
                             compression=self.p["compression"])
        self.bag.open()
        self.failure: str | None = None  # why recording stopped (run_node ends the node)
        self.subscriptions_by_topic: dict[str, object] = {}
        self.skipped: set[str] = set()  # topics found unrecordable, warned about once
        self.create_timer(self.p["discovery_period"], self._discover)
        self.create_timer(min(0.1, self.p["chunk_duration"] / 2), lambda: self._to_bag(self.bag.flush_if_due))
        self.get_logger().info(f"recording to {out}: "
                               + (" ".join(sorted(self.wanted)) if self.wanted else f"every topic under {self.prefix}"))
        self._discover()

    def _selected(self, topic: str) -> bool:
        if self.wanted is not None:
            return topic in self.wanted
        return topic.startswith(self.prefix) or self.prefix == "/"

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if (topic in self.subscriptions_by_topic or topic in self.skipped or not self._selected(topic)
                    or len(types) != 1):
                continue
            msgtype = types[0]
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            offered = [p.qos_profile for p in publishers]
            try:
                cls = message_class(msgtype)
                self.bag.add_topic(topic, msgtype, [_bag_qos(q) for q in offered])
            except BhaError as exc:
                # One topic the bag cannot describe must not stop the recording of the rest.
                self.skipped.add(topic)
                self.get_logger().warning(f"not recording {topic}: {exc}")
                continue
            self.subscriptions_by_topic[topic] = self.create_subscription(
                cls, topic, self._writer_for(topic, msgtype), _matching_qos(offered), raw=True)
            self.get_logger().info(f"recording {topic} [{msgtype}]")

    def _writer_for(self, topic: str, msgtype: str):
        clock = self.get_clock()

        def write(data: bytes) -> None:
            self._to_bag(lambda: self.bag.write(topic, msgtype, data, clock.now().nanoseconds))

        return write

    def _to_bag(self, action: Callable[[], object]) -> None:
        """Run a bag write; on a disk fault close the bag and stop the node (`failure`)."""
        if self.failure is not None:
            return
        try:
            action()
        except BagWriteError as exc:
            try:
                self.bag.close()
            except BagWriteError as closing:
                self.failure = f"{exc}; {closing}"
                return
            self.failure = (f"{exc}; recording stopped, the bag holds the {self.bag.message_count} messages "
                            "taken before, closed with its metadata.yaml")

    def close(self) -> None:
        if self.bag.fault is not None:
            return  # closed (and reported) when the fault happened
        self.bag.close()
        self.get_logger().info(f"bag closed: {self.bag.message_count} messages")


def _matching_qos(offered: list[QoSProfile]) -> QoSProfile:
    """Subscribe so every publisher matches: best effort if any offers it, transient local
    only if all do (as rosbag2 adapts its QoS). Keep all: a burst that arrives faster than
    the node takes it waits in the reader instead of pushing older messages out."""
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL)
    if any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered):
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
    if offered and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def _bag_qos(q: QoSProfile):
    return qos_profile(
        reliability="best_effort" if q.reliability == ReliabilityPolicy.BEST_EFFORT else "reliable",
        durability="transient_local" if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile",
        history="keep_all" if q.history.name.lower() == "keep_all" else "keep_last",
        depth=int(q.depth),
    )


def main(args: Sequence[str] | None = None) -> int:
    return run_node("recorder", RecorderNode, args, on_stop=_drain)


def _drain(executor: Executor, node: RecorderNode) -> None:
    """Write what DDS has already delivered: spin until no message arrived for
    _DRAIN_QUIET_S (one spin may serve only a timer), at most _DRAIN_MAX_S."""
    now = time.monotonic()
    deadline, count, last_arrival = now + _DRAIN_MAX_S, node.bag.message_count, now
    while now < deadline and now - last_arrival < _DRAIN_QUIET_S:
        executor.spin_once(timeout_sec=_DRAIN_QUIET_S / 4)
        now = time.monotonic()
        if node.bag.message_count != count:
            count, last_arrival = node.bag.message_count, now


if __name__ == "__main__":
    raise SystemExit(main())
