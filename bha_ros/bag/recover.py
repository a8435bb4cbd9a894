"""Reading an MCAP file front to back without its summary, up to the last complete record.

This is how a bag from a killed recorder (no footer, no summary, a torn last chunk, no
metadata.yaml) is read: the `mcap` library's stream reader walks the records in file order,
and every record it yields was read in full. The file is wrapped so a short read at the end
counts as the end of the file (the stream reader alone would hand a torn record's partial
bytes on); chunk CRCs are checked where the writer stored them.
"""
from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader

from bha_ros.bag.errors import BagError

# Records larger than this are taken as a torn length field, not real data.
_RECORD_SIZE_LIMIT = 1 << 30


class _WholeReads:
    """A binary file whose read(n) gives n bytes or raises EndOfFile: a record cut short by
    a crash is then never parsed from partial bytes."""

    def __init__(self, raw: BinaryIO) -> None:
        self._raw = raw

    def read(self, size: int = -1) -> bytes:
        data = self._raw.read(size)
        if size > 0 and len(data) < size:
            raise EndOfFile()
        return data


@dataclass
class ScanState:
    """What a scan of one MCAP file found so far.

    Attributes:
        path: the MCAP file.
        schemas, channels: by id, as met in the file.
        metadata: MCAP metadata records by name (a closed rosbag2 bag has "rosbag2").
        complete: the footer was reached (the file was closed properly).
        stop_reason: why reading stopped early ("" when complete).
        file_size: bytes in the file when scanned.
    """

    path: Path
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = False
    stop_reason: str = ""
    file_size: int = 0


def scan_messages(path: Path, state: ScanState) -> Iterator[tuple[Channel, Message]]:
    """Yield every complete message of the MCAP file at `path` in file order, with its
    channel, filling `state` (schemas, channels, metadata, complete, stop_reason) as it goes.

    Raises:
        BagError: the file cannot be opened or does not start like an MCAP file.
    """
    try:
        raw = path.open("rb")
    except OSError as exc:
        raise BagError(f"cannot open {path}: {exc.strerror}") from None
    with raw:
        state.file_size = path.stat().st_size
        reader = StreamReader(_WholeReads(raw), validate_crcs=True,  # type: ignore[arg-type]  # read() is all it uses
                              record_size_limit=_RECORD_SIZE_LIMIT)
        records = reader.records
        try:
            first = next(records)
        except (McapError, struct.error, ValueError) as exc:
            raise BagError(f"{path} is not an MCAP file ({exc or 'too short'})") from None
        except StopIteration:
            raise BagError(f"{path} is empty") from None
        del first  # the Header record: profile and library are not needed to read
        try:
            for record in records:
                if isinstance(record, Schema):
                    state.schemas[record.id] = record
                elif isinstance(record, Channel):
                    state.channels[record.id] = record
                elif isinstance(record, Message):
                    channel = state.channels.get(record.channel_id)
                    if channel is not None:
                        yield channel, record
                elif isinstance(record, Metadata):
                    state.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    state.complete = True
        except EndOfFile:
            state.stop_reason = "file ends before its footer: the recording was not closed"
        except CRCValidationError as exc:
            state.stop_reason = f"corrupt chunk: {exc}"
        except (McapError, struct.error, UnicodeDecodeError) as exc:
            state.stop_reason = f"unreadable record: {exc}"
