"""Writing rosbag2 bags (MCAP storage) from already-serialized CDR messages, without rclpy.

The recorder node hands over what a raw subscription gives it (topic, type, CDR bytes,
receive time); this module stores it as `ros2 bag record` would: a bag directory with one
`<name>_0.mcap` file (profile "ros2", one schema per type holding the full ros2msg
definition, one channel per topic carrying its offered QoS and type hash) and, on close,
`metadata.yaml` version 9.

Chunking is what decides how much survives a crash. The `mcap` writer keeps the current
chunk in memory; only closed chunks are on disk. A chunk is closed when it grows past
`chunk_size_bytes` or when its oldest message has waited `chunk_duration_s` of wall-clock
time, so after a SIGKILL at most about `chunk_duration_s` of data is lost, at any message
rate. (rosbags' own MCAP writer only closes chunks at 1 MiB, which is many seconds at the
default topics.) A chunk is also closed by `flush_if_due()`, which the recorder calls from a
timer so a quiet topic does not hold old data back.

A write the disk refuses (full, gone, read-only) stops the bag: `write` and the flushes
raise `BagWriteError`, and `close()` then finishes the bag in the room a space reserve
kept back (bha_ros.bag.output_file), summary and metadata.yaml included, so everything
accepted before the fault is a complete bag.
"""
from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType

from mcap.writer import CompressionType, Writer
from rosbags.typesys.store import Typestore

from bha_ros import __version__
from bha_ros.bag.errors import BagError, BagWriteError
from bha_ros.bag.metadata import (
    TopicSummary,
    bagfile_information,
    dump_information,
    write_metadata_file,
)
from bha_ros.bag.output_file import OutputFile
from bha_ros.bag.qos import Qos, qos_to_channel_string
from bha_ros.bag.typestore import default_typestore, message_definition

_COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
_MSGTYPE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*/(msg|srv|action)/[A-Za-z][A-Za-z0-9_]*$")
# Smallest chunk size accepted: below this the per-chunk index overhead dominates.
MIN_CHUNK_SIZE_BYTES = 4096
# Disk space kept back for closing after a full disk, on top of one chunk: the summary
# (about 150 bytes per chunk: an hour of 0.5 s chunks) and metadata.yaml, bytes.
_CLOSING_ROOM_BYTES = 1024 * 1024


class BagWriter:
    """Context-managed writer of one rosbag2 MCAP bag. Thread-safe.

    Example::

        with BagWriter("run1", chunk_duration_s=0.5) as bag:
            bag.add_topic("/bha/arm_state", "bha_msgs/msg/ArmState", [qos_profile()])
            bag.write("/bha/arm_state", "bha_msgs/msg/ArmState", cdr_bytes, stamp_ns)

    Args:
        path: the bag directory to create; must not exist yet.
        chunk_duration_s: longest wall-clock time a message stays in memory, s (> 0).
        chunk_size_bytes: uncompressed size at which a chunk is closed, bytes.
        compression: chunk compression, "none" (rosbag2's default), "zstd" or "lz4".
        typestore: where message definitions and type hashes come from
            (default: ROS 2 Kilted standard types plus bha_msgs).
        custom_data: string pairs stored in metadata.yaml's custom_data.
        clock_ns: monotonic clock used for the chunk-age rule, ns (tests inject one).
        open_file: how the MCAP file is created, (path, reserve path, reserve bytes) ->
            OutputFile (tests inject disk faults).

    Raises:
        BagError: the path exists, or an argument is out of range.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        chunk_duration_s: float = 0.5,
        chunk_size_bytes: int = 1024 * 1024,
        compression: str = "none",
        typestore: Typestore | None = None,
        custom_data: dict[str, str] | None = None,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        open_file: Callable[[Path, Path, int], OutputFile] = OutputFile,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; a bag is never overwritten, choose another name")
        if not (math.isfinite(chunk_duration_s) and chunk_duration_s > 0):
            raise BagError(f"chunk_duration_s must be a finite number > 0 s, got {chunk_duration_s}")
        if chunk_size_bytes < MIN_CHUNK_SIZE_BYTES:
            raise BagError(f"chunk_size_bytes must be >= {MIN_CHUNK_SIZE_BYTES}, got {chunk_size_bytes}")
        if compression not in _COMPRESSION:
            raise BagError(f"compression {compression!r} is not one of: {', '.join(_COMPRESSION)}")
        if custom_data and not all(isinstance(k, str) and isinstance(v, str) for k, v in custom_data.items()):
            raise BagError("custom_data keys and values must all be strings")
        self.storage_file = f"{self.path.name}_0.mcap"
        self._chunk_duration_ns = int(chunk_duration_s * 1e9)
        self._chunk_size_bytes = int(chunk_size_bytes)
        self._compression = _COMPRESSION[compression]
        self._typestore = typestore or default_typestore()
        self._custom_data = dict(custom_data or {})
        self._clock_ns = clock_ns
        self._open_file = open_file
        self._lock = threading.Lock()
        self._stream: OutputFile | None = None
        self._fault: str | None = None
        self._mcap: Writer | None = None
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._topics: dict[str, TopicSummary] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._pending_since_ns: int | None = None
        self._chunks_closed = 0

    # -- lifecycle -------------------------------------------------------------------------

    def open(self) -> None:
        """Create the bag directory and start the MCAP file.

        Raises:
            BagError: the directory exists (also when created by someone else meanwhile) or
                cannot be created.
        """
        with self._lock:
            if self._mcap is not None:
                raise BagError(f"bag {self.path} is already open")
            try:
                self.path.mkdir(parents=True)
            except FileExistsError:
                raise BagError(f"{self.path} exists already; a bag is never overwritten, choose another name") from None
            except OSError as exc:
                raise BagError(f"cannot create bag {self.path}: {exc.strerror}") from None
            try:
                reserve = self.path / f".{self.storage_file}.reserve"
                self._stream = self._open_file(self.path / self.storage_file, reserve,
                                               self._chunk_size_bytes + _CLOSING_ROOM_BYTES)
            except OSError as exc:
                if not any(self.path.iterdir()):
                    self.path.rmdir()
                raise BagError(f"cannot create bag {self.path}: {exc.strerror}") from None
            self._mcap = Writer(
                self._stream,  # type: ignore[arg-type]  # write/tell/flush is all the writer uses
                chunk_size=self._chunk_size_bytes,
                compression=self._compression,
            )
            self._mcap.start(profile="ros2", library=f"bha_ros-{__version__} (mcap python)")

    def close(self) -> None:
        """Close the last chunk, write the MCAP summary and footer, then metadata.yaml.

        After a disk fault the space reserve is given back first, so the bag is still
        completed with what was accepted before the fault. Calling it again does nothing.

        Raises:
            BagWriteError: the disk refused the closing writes even so; the message says
                what is on disk (readable with `bha bag info --recover`).
        """
        with self._lock:
            if self._mcap is None or self._stream is None:
                return
            stream = self._stream
            info = self._information()
            try:
                # rosbag2 embeds the same metadata in the MCAP, so the .mcap alone is a full bag.
                self._mcap.add_metadata("rosbag2", {"serialized_metadata": dump_information(info)})
                self._mcap.finish()  # into memory: OutputFile.write never fails halfway
                if self._fault is not None:
                    stream.release_reserve()
                try:
                    stream.flush()
                except OSError:
                    if not stream.release_reserve():
                        raise
                    stream.flush()
            except OSError as exc:
                stream.close()
                raise BagWriteError(
                    f"bag {self.path} could not be closed ({exc.strerror}): {stream.bytes_on_disk} bytes are on "
                    "disk without summary or metadata.yaml; read them with `bha bag info --recover`") from None
            finally:
                self._mcap = None
                self._stream = None
            stream.close()
            try:
                write_metadata_file(self.path, info)
            except OSError as exc:
                raise BagWriteError(f"bag {self.path}: the MCAP file is complete, metadata.yaml could not be "
                                    f"written ({exc.strerror}); read the bag with `bha bag info --recover`") from None

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        # Also on an error: what was written so far is valid data, so finish the bag.
        self.close()

    # -- topics and messages ---------------------------------------------------------------

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        offered_qos: Sequence[Qos] = (),
        *,
        msgdef: str | None = None,
        type_hash: str | None = None,
    ) -> None:
        """Register a topic before its first message (to store its publishers' QoS).

        Args:
            topic: absolute topic name, e.g. "/bha/arm_state".
            msgtype: "pkg/msg/Name".
            offered_qos: the QoS offered by each publisher (see `bha_ros.bag.qos.qos_profile`).
            msgdef, type_hash: the ros2msg definition text and RIHS01 hash, for a type the
                typestore does not know (both or neither).

        Raises:
            BagError: bag not open, malformed names, a type the typestore does not know, or
                the topic already registered with another type. Adding a topic again with
                the same type does nothing (its channel, with the first QoS, is on disk).
        """
        with self._lock:
            self._require_open()
            self._add_topic(topic, msgtype, list(offered_qos), msgdef, type_hash)

    def write(
        self,
        topic: str,
        msgtype: str,
        data: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Store one serialized (CDR) message; registers the topic on first use.

        Args:
            topic, msgtype: as for `add_topic`.
            data: the message serialized as CDR (what a raw rclpy subscription delivers).
            log_time_ns: receive time, ns since the epoch (rosbag2's recv_timestamp).
            publish_time_ns: send time, ns (default: the receive time).

        Raises:
            BagError: bag not open, bad names, negative time, or a topic/type mismatch.
        """
        if not isinstance(log_time_ns, int) or log_time_ns < 0:
            raise BagError(f"log_time_ns must be an integer >= 0 (ns since the epoch), got {log_time_ns!r}")
        with self._lock:
            mcap, stream = self._live()
            self._require_healthy()
            summary = self._topics.get(topic)
            if summary is None:
                summary = self._add_topic(topic, msgtype, [], None, None)
            elif summary.msgtype != msgtype:
                raise BagError(f"topic {topic} is recorded as {summary.msgtype}, got a message of type {msgtype}")
            before = stream.tell()
            mcap.add_message(
                channel_id=self._channel_ids[topic],
                log_time=log_time_ns,
                data=bytes(data),
                publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
                sequence=summary.message_count & 0xFFFF_FFFF,
            )
            summary.message_count += 1
            if self._start_ns is None or log_time_ns < self._start_ns:
                self._start_ns = log_time_ns
            self._end_ns = max(self._end_ns, log_time_ns)
            if stream.tell() != before:
                # The mcap writer closed a full chunk, this message included: to the OS now.
                self._chunks_closed += 1
                self._pending_since_ns = None
                self._to_disk(stream.flush)
            elif self._pending_since_ns is None:
                self._pending_since_ns = self._clock_ns()
            self._flush_if_due_locked()

    def flush_if_due(self) -> bool:
        """Close the open chunk if its oldest message is `chunk_duration_s` old.

        Returns:
            True if a chunk was written.

        Raises:
            BagWriteError: the disk refused the chunk.
        """
        with self._lock:
            if self._mcap is None or self._fault is not None:
                return False
            return self._flush_if_due_locked()

    def flush(self) -> None:
        """Close the open chunk now (if it holds messages) and hand it to the OS.

        Raises:
            BagWriteError: the disk refused it.
        """
        with self._lock:
            self._require_open()
            self._require_healthy()
            self._flush_locked()

    # -- state -----------------------------------------------------------------------------

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(t.message_count for t in self._topics.values())

    @property
    def fault(self) -> str | None:
        """Why the bag stopped taking messages (a disk error), or None."""
        return self._fault

    @property
    def chunks_closed(self) -> int:
        """Chunks written to the file so far (the open one not counted)."""
        return self._chunks_closed

    @property
    def topics(self) -> list[TopicSummary]:
        """Copies of the topic summaries, in registration order."""
        return [TopicSummary(**vars(t)) for t in self._topics.values()]

    # -- internals -------------------------------------------------------------------------

    def _require_open(self) -> None:
        self._live()

    def _live(self) -> tuple[Writer, OutputFile]:
        """The open MCAP writer and its file; BagError if the bag is not open."""
        if self._mcap is None or self._stream is None:
            raise BagError(f"bag {self.path} is not open (use it as a context manager or call open())")
        return self._mcap, self._stream

    def _require_healthy(self) -> None:
        if self._fault is not None:
            raise BagWriteError(self._fault)

    def _to_disk(self, action: Callable[[], None]) -> None:
        """Run a step that writes to the OS; a refused write stops the bag."""
        try:
            action()
        except OSError as exc:
            self._fault = f"cannot write bag {self.path}: {exc.strerror or exc}"
            raise BagWriteError(self._fault) from None

    def _add_topic(
        self, topic: str, msgtype: str, offered_qos: list[Qos], msgdef: str | None, type_hash: str | None
    ) -> TopicSummary:
        if not isinstance(topic, str) or not topic.startswith("/") or len(topic) < 2 or topic.endswith("/"):
            raise BagError(f"topic name {topic!r} must be absolute, e.g. /bha/arm_state")
        if not isinstance(msgtype, str) or not _MSGTYPE.match(msgtype):
            raise BagError(f"message type {msgtype!r} must be written pkg/msg/Name, e.g. bha_msgs/msg/ArmState")
        if topic in self._topics:
            have = self._topics[topic]
            if have.msgtype != msgtype:
                raise BagError(f"topic {topic} is already recorded as {have.msgtype}, cannot add it as {msgtype}")
            return have
        if msgdef is None and type_hash is None:
            msgdef, type_hash = message_definition(self._typestore, msgtype)
        elif msgdef is None or type_hash is None:
            raise BagError(f"topic {topic}: give both msgdef and type_hash, or neither")
        if msgtype not in self._schema_ids:
            self._schema_ids[msgtype] = self._live()[0].register_schema(
                name=msgtype, encoding="ros2msg", data=msgdef.encode("utf-8")
            )
        self._channel_ids[topic] = self._live()[0].register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schema_ids[msgtype],
            metadata={"offered_qos_profiles": qos_to_channel_string(offered_qos), "topic_type_hash": type_hash},
        )
        summary = TopicSummary(name=topic, msgtype=msgtype, offered_qos=offered_qos, type_hash=type_hash)
        self._topics[topic] = summary
        return summary

    def _flush_if_due_locked(self) -> bool:
        if self._pending_since_ns is None:
            return False
        if self._clock_ns() - self._pending_since_ns < self._chunk_duration_ns:
            return False
        self._flush_locked()
        return True

    def _flush_locked(self) -> None:
        if self._pending_since_ns is not None:
            self._chunks_closed += 1
        self._pending_since_ns = None
        self._to_disk(self._live()[0].flush)

    def _information(self) -> dict:
        return bagfile_information(
            self.storage_file, list(self._topics.values()), self._start_ns or 0, self._end_ns,
            custom_data=self._custom_data or None,
        )
