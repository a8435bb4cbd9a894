"""Reading rosbag2 bags without rclpy: ours and those of `ros2 bag record` (MCAP or sqlite3).

A closed bag is read with rosbags' rosbag2 reader (metadata.yaml plus the storage's
indexes). With `recover=True`, or for a bare .mcap file, the MCAP files are read front to
back instead (`bha_ros.bag.recover`): that needs neither metadata.yaml nor the MCAP summary,
so it also reads a bag whose recorder was killed, up to its last complete chunk.

Messages are deserialized with the type definitions stored in the bag itself, falling back
to ROS 2 Kilted's and bha_msgs' definitions for a type the bag does not define.
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from rosbags.interfaces import ConnectionExtRosbag2, MessageDefinitionFormat
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.serde import SerdeError
from rosbags.typesys.store import Typestore

from bha_ros.bag.errors import BagError
from bha_ros.bag.metadata import METADATA_FILENAME, TopicSummary
from bha_ros.bag.qos import qos_from_channel_string
from bha_ros.bag.recover import ScanState, scan_messages
from bha_ros.bag.typestore import typestore_with

_SCHEMA_ENCODINGS = {MessageDefinitionFormat.MSG: "ros2msg", MessageDefinitionFormat.IDL: "ros2idl"}


@dataclass(frozen=True)
class BagMessage:
    """One stored message.

    Attributes:
        topic: topic name.
        msgtype: "pkg/msg/Name".
        log_time_ns: receive time, ns since the epoch.
        data: the CDR bytes.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass
class RecoveryReport:
    """How much of each MCAP file a recovering read could use.

    Attributes:
        files: per file: (name, complete, bytes in the file, why reading stopped or "").
    """

    files: list[tuple[str, bool, int, str]] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        """Every file ended with its footer (nothing was lost)."""
        return all(done for _, done, _, _ in self.files)


class BagReader:
    """Context-managed reader of one rosbag2 bag directory (or one .mcap file).

    Attributes after opening:
        topics: TopicSummary per topic name (type, message count, QoS, type hash).
        start_time_ns, end_time_ns: log time of the first and last message, ns (0 if empty).
        recovery: a RecoveryReport when read with recover=True, else None.

    Args:
        path: the bag directory, or an .mcap file.
        recover: rebuild everything from the MCAP records alone (see module docstring).

    Raises:
        BagError: the bag is missing or unreadable; the message says whether `recover`
            can help.
    """

    def __init__(self, path: str | Path, *, recover: bool = False) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"no bag at {self.path}")
        self.recover = recover or self.path.is_file()
        self.topics: dict[str, TopicSummary] = {}
        self.start_time_ns = 0
        self.end_time_ns = 0
        self.storage_identifier = ""
        self.ros_distro = ""
        self.recovery: RecoveryReport | None = None
        self._reader: Reader | None = None
        self._storage_files: list[Path] = []
        self._recovered_counts: list[int] = []
        self._typestore: Typestore | None = None
        self._opened = False

    # -- lifecycle -------------------------------------------------------------------------

    def open(self) -> None:
        """Read the bag's metadata (and, when recovering, scan its MCAP files once)."""
        if self._opened:
            raise BagError(f"bag {self.path} is already open")
        if self.recover:
            self._open_recovering()
        else:
            self._open_rosbags()
        self._opened = True

    def close(self) -> None:
        """Release the storage files."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None
        self._opened = False

    def __enter__(self) -> BagReader:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # -- queries ---------------------------------------------------------------------------

    @property
    def message_count(self) -> int:
        """Messages in the bag (as far as it could be read)."""
        return sum(t.message_count for t in self.topics.values())

    @property
    def duration_ns(self) -> int:
        """Time from the first to the last message, ns."""
        return max(0, self.end_time_ns - self.start_time_ns)

    @property
    def storage_files(self) -> list[Path]:
        """The storage files read."""
        return list(self._storage_files)

    def topic(self, name: str) -> TopicSummary:
        """The topic called `name`.

        Raises:
            BagError: no such topic; the message lists the topics there are.
        """
        if name not in self.topics:
            have = ", ".join(sorted(self.topics)) or "none"
            raise BagError(f"topic {name!r} is not in bag {self.path}; its topics: {have}")
        return self.topics[name]

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order (file order when recovering; the writer stores them
        in arrival order), optionally only those on `topics`.

        Raises:
            BagError: a requested topic is not in the bag, or the storage is damaged.
        """
        self._require_open()
        wanted = None if topics is None else {self.topic(t).name for t in topics}
        if self._reader is not None:
            connections = [c for c in self._reader.connections if wanted is None or c.topic in wanted]
            if not connections:
                return
            try:
                for conn, stamp, data in self._reader.messages(connections=connections):
                    yield BagMessage(conn.topic, conn.msgtype, stamp, bytes(data))
            except ReaderError as exc:
                raise BagError(f"cannot read bag {self.path}: {exc}") from None
            return
        # A file still being recorded grows: read only the messages counted at open().
        for path, count in zip(self._storage_files, self._recovered_counts):
            for index, (channel, message) in enumerate(scan_messages(path, ScanState(path))):
                if index >= count:
                    break
                if wanted is None or channel.topic in wanted:
                    yield BagMessage(channel.topic, self.topics[channel.topic].msgtype, message.log_time, message.data)

    def deserialize(self, message: BagMessage) -> Any:
        """The message as a rosbags message object (fields as attributes, arrays as numpy).

        Raises:
            BagError: the bytes do not match the message type.
        """
        self._require_open()
        assert self._typestore is not None  # set by open()
        try:
            return self._typestore.deserialize_cdr(message.data, message.msgtype)
        except (SerdeError, KeyError, ValueError, IndexError) as exc:
            raise BagError(
                f"cannot decode a {message.msgtype} message on {message.topic} at {message.log_time_ns} ns: {exc}"
            ) from None

    def decoded(self, topics: Iterable[str] | None = None) -> Iterator[tuple[BagMessage, Any]]:
        """Like `messages`, each paired with its deserialized object."""
        for message in self.messages(topics):
            yield message, self.deserialize(message)

    # -- internals -------------------------------------------------------------------------

    def _require_open(self) -> None:
        if not self._opened:
            raise BagError(f"bag {self.path} is not open (use it as a context manager or call open())")

    def _open_rosbags(self) -> None:
        if not (self.path / METADATA_FILENAME).exists():
            raise BagError(
                f"{self.path} has no {METADATA_FILENAME} (was the recording killed?); "
                "read it with `bha bag info --recover` / BagReader(..., recover=True)"
            )
        try:
            reader = Reader(self.path)
            reader.open()
        except (ReaderError, OSError, KeyError, ValueError, TypeError) as exc:
            raise BagError(
                f"cannot read bag {self.path}: {exc}; if the recording was interrupted, try --recover"
            ) from None
        self._reader = reader
        # rosbags has read and checked metadata.yaml; only the storage names are taken from it.
        text = (self.path / METADATA_FILENAME).read_text(encoding="utf-8")
        info = yaml.safe_load(text)["rosbag2_bagfile_information"]
        self.storage_identifier = str(info["storage_identifier"])
        self._storage_files = [self.path / Path(name).name for name in info["relative_file_paths"]]
        self.ros_distro = reader.ros_distro or ""
        definitions = {}
        for conn in reader.connections:
            ext = conn.ext
            qos = list(ext.offered_qos_profiles) if isinstance(ext, ConnectionExtRosbag2) else []
            fmt = ext.serialization_format if isinstance(ext, ConnectionExtRosbag2) else "cdr"
            summary = self.topics.get(conn.topic)
            if summary is None:
                self.topics[conn.topic] = TopicSummary(conn.topic, conn.msgtype, conn.msgcount, qos, conn.digest, fmt)
            else:
                summary.message_count += conn.msgcount
            if conn.msgdef.format in _SCHEMA_ENCODINGS:
                definitions[conn.msgtype] = (conn.msgtype, _SCHEMA_ENCODINGS[conn.msgdef.format], conn.msgdef.data)
        self._typestore = typestore_with(definitions.values())
        if reader.message_count:
            self.start_time_ns = reader.start_time
            # rosbags reports the end as one past the last message.
            self.end_time_ns = reader.end_time - 1

    def _open_recovering(self) -> None:
        if self.path.is_file():
            self._storage_files = [self.path]
        else:
            self._storage_files = sorted(self.path.glob("*.mcap"), key=_split_order)
            if not self._storage_files:
                raise BagError(f"{self.path} holds no .mcap file to recover (recover reads MCAP storage only)")
        self.storage_identifier = "mcap"
        self.recovery = RecoveryReport()
        definitions = {}
        start, end = None, 0
        for path in self._storage_files:
            state = ScanState(path)
            count = 0
            for channel, message in scan_messages(path, state):
                count += 1
                summary = self.topics.get(channel.topic)
                if summary is None:
                    summary = self._topic_from_channel(channel, state)
                    self.topics[channel.topic] = summary
                summary.message_count += 1
                start = message.log_time if start is None else min(start, message.log_time)
                end = max(end, message.log_time)
            for channel in state.channels.values():
                if channel.topic not in self.topics:
                    self.topics[channel.topic] = self._topic_from_channel(channel, state)
            for schema in state.schemas.values():
                definitions[schema.name] = (schema.name, schema.encoding, schema.data.decode("utf-8"))
            self.recovery.files.append((path.name, state.complete, state.file_size, state.stop_reason))
            self._recovered_counts.append(count)
            self.ros_distro = self.ros_distro or _ros_distro(state)
        self._typestore = typestore_with(definitions.values())
        self.start_time_ns = start or 0
        self.end_time_ns = end

    @staticmethod
    def _topic_from_channel(channel, state: ScanState) -> TopicSummary:
        schema = state.schemas.get(channel.schema_id)
        if schema is None:
            raise BagError(f"{state.path}: channel {channel.topic} has no schema, its message type is unknown")
        return TopicSummary(
            name=channel.topic,
            msgtype=schema.name,
            offered_qos=qos_from_channel_string(channel.metadata.get("offered_qos_profiles", "")),
            type_hash=channel.metadata.get("topic_type_hash", ""),
            serialization_format=channel.message_encoding,
        )


def _split_order(path: Path) -> tuple[str, int]:
    """Sort key of rosbag2's split files name_0.mcap, name_1.mcap, ..., name_10.mcap."""
    stem, _, index = path.stem.rpartition("_")
    return (stem, int(index)) if index.isdigit() else (path.stem, -1)


def _ros_distro(state: ScanState) -> str:
    """The ROS distro named in a closed rosbag2 MCAP's "rosbag2" metadata record, or ""."""
    record = state.metadata.get("rosbag2", {})
    if "ROS_DISTRO" in record:  # older rosbag2 versions
        return record["ROS_DISTRO"]
    try:
        info = yaml.safe_load(record.get("serialized_metadata", "")) or {}
    except yaml.YAMLError:
        return ""
    return str(info.get("ros_distro", "")) if isinstance(info, dict) else ""

