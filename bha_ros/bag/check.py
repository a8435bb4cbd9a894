"""Checking the bytes of a bag's MCAP files: every chunk against the CRC stored with it.

`bha bag info` reads only metadata.yaml and the MCAP summary, so flipped bytes in the data
go unnoticed until a plot shows garbage or a reader gives up halfway. This reads every
chunk, decompresses it and compares the CRC-32 of its content with the one the writer
stored, and checks the summary's CRC. Chunks are found through the summary's chunk index
when the summary is intact (a damaged chunk then cannot hide the ones after it), else by
walking the records from the start of the file.
"""
from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Chunk, ChunkIndex

from bha_ros.bag.errors import BagError

_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
_FOOTER = struct.Struct("<BQQQI")    # opcode, length, summary start, summary offset start, summary CRC


@dataclass(frozen=True)
class ChunkDamage:
    """One chunk that failed its check: position in the file, time span, what is wrong."""

    index: int           # 1-based, in file order
    offset: int          # byte offset of the chunk record
    start_time_ns: int
    end_time_ns: int
    problem: str


@dataclass
class FileCheck:
    """What the check of one MCAP file found."""

    file: str
    chunks: int = 0                   # chunks found
    without_crc: int = 0              # chunks whose writer stored no CRC (not checkable)
    damaged: list[ChunkDamage] = field(default_factory=list)
    summary: str = "ok"               # ok | damaged | absent (file not closed)
    problems: list[str] = field(default_factory=list)  # damage outside the chunks

    @property
    def ok(self) -> bool:
        return not self.damaged and not self.problems and self.summary != "damaged"


def check_mcap(path: Path) -> FileCheck:
    """Check every chunk CRC (and the summary CRC) of one MCAP file.

    Raises:
        BagError: the file cannot be read or is not an MCAP file.
    """
    try:
        raw = path.open("rb")
    except OSError as exc:
        raise BagError(f"cannot open {path}: {exc.strerror}") from None
    with raw:
        size = path.stat().st_size
        if raw.read(len(_MAGIC)) != _MAGIC:
            raise BagError(f"{path} is not an MCAP file")
        result = FileCheck(path.name)
        indexes = _chunk_index(raw, size, result)
        if indexes is None:
            located = _walk_chunks(raw, size, result)
        else:
            located = [(ci.chunk_start_offset, ci.message_start_time, ci.message_end_time) for ci in indexes]
        for number, (offset, start_ns, end_ns) in enumerate(located, 1):
            problem = _check_chunk(raw, offset, size, result)
            if problem:
                result.damaged.append(ChunkDamage(number, offset, start_ns, end_ns, problem))
        result.chunks = len(located)
        return result


def _chunk_index(raw: BinaryIO, size: int, result: FileCheck) -> list[ChunkIndex] | None:
    """The summary's chunk indexes, or None when the file has no intact summary."""
    if size < len(_MAGIC) * 2 + _FOOTER.size:
        result.summary = "absent"
        return None
    raw.seek(size - len(_MAGIC) - _FOOTER.size)
    tail = raw.read(_FOOTER.size + len(_MAGIC))
    opcode, length, summary_start, offset_start, summary_crc = _FOOTER.unpack(tail[:_FOOTER.size])
    if tail[_FOOTER.size:] != _MAGIC or opcode != Opcode.FOOTER or length != _FOOTER.size - _RECORD_HEAD.size:
        result.summary = "absent"
        return None
    footer_at = size - len(_MAGIC) - _FOOTER.size
    if summary_start == 0 or not len(_MAGIC) <= summary_start <= footer_at:
        result.summary = "absent" if summary_start == 0 else "damaged"
        return None
    raw.seek(summary_start)
    summary = raw.read(footer_at - summary_start)
    if summary_crc and zlib.crc32(tail[:_FOOTER.size - 4], zlib.crc32(summary)) != summary_crc:
        result.summary = "damaged"
        return None
    indexes = []
    pos = 0
    while pos + _RECORD_HEAD.size <= len(summary):
        opcode, length = _RECORD_HEAD.unpack_from(summary, pos)
        body = summary[pos + _RECORD_HEAD.size:pos + _RECORD_HEAD.size + length]
        if opcode == Opcode.CHUNK_INDEX:
            indexes.append(ChunkIndex.read(ReadDataStream(io.BytesIO(body))))
        pos += _RECORD_HEAD.size + length
    return indexes


def _walk_chunks(raw: BinaryIO, size: int, result: FileCheck) -> list[tuple[int, int, int]]:
    """(offset, start, end) of every chunk, walking the records from the file's start."""
    found = []
    pos = len(_MAGIC)
    while pos < size:
        raw.seek(pos)
        head = raw.read(_RECORD_HEAD.size)
        if len(head) < _RECORD_HEAD.size:
            result.problems.append(f"a record header at byte {pos} is cut short (the file was not closed)")
            break
        opcode, length = _RECORD_HEAD.unpack(head)
        if pos + _RECORD_HEAD.size + length > size:
            result.problems.append(f"the record at byte {pos} runs past the end of the file "
                                   "(cut short, or its length field is damaged): nothing after it was checked")
            break
        if opcode == Opcode.CHUNK:
            times = raw.read(16)
            start_ns, end_ns = struct.unpack("<QQ", times) if len(times) == 16 else (0, 0)
            found.append((pos, start_ns, end_ns))
        elif opcode in (Opcode.FOOTER, Opcode.DATA_END):
            break
        pos += _RECORD_HEAD.size + length
    return found


def _check_chunk(raw: BinaryIO, offset: int, size: int, result: FileCheck) -> str:
    """Why the chunk at `offset` is damaged, or "" if its content matches its CRC."""
    raw.seek(offset)
    head = raw.read(_RECORD_HEAD.size)
    if len(head) < _RECORD_HEAD.size:
        return "missing: the file ends before it"
    opcode, length = _RECORD_HEAD.unpack(head)
    if opcode != Opcode.CHUNK:
        return f"not a chunk record at its indexed offset (opcode 0x{opcode:02x}): the record header is damaged"
    if offset + _RECORD_HEAD.size + length > size:
        return "its length runs past the end of the file: the record header is damaged or the file cut short"
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(raw.read(length))))
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        return f"unreadable chunk header ({exc})"
    if chunk.uncompressed_crc == 0:
        result.without_crc += 1
        return ""
    try:
        if chunk.compression == "":
            data = chunk.data
        elif chunk.compression == "zstd":
            data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            data = lz4.frame.decompress(chunk.data)
        else:
            return f"unknown compression {chunk.compression!r}"
    except (zstandard.ZstdError, RuntimeError, ValueError) as exc:
        return f"cannot be decompressed ({chunk.compression}: {exc})"
    crc = zlib.crc32(data)
    if len(data) != chunk.uncompressed_size or crc != chunk.uncompressed_crc:
        return f"CRC mismatch (stored 0x{chunk.uncompressed_crc:08x}, content 0x{crc:08x})"
    return ""


def check_bag(path: Path) -> list[FileCheck]:
    """Check every MCAP file of a bag directory (or one .mcap file), in name order.

    Raises:
        BagError: no MCAP file there, or one cannot be read.
    """
    files = [path] if path.is_file() else sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path} holds no .mcap file (--check reads MCAP storage only)")
    return [check_mcap(f) for f in files]


def format_check(checks: list[FileCheck]) -> list[str]:
    """The check's findings as lines for `bha bag info`."""
    lines = []
    for c in checks:
        checked = c.chunks - c.without_crc
        state = "every chunk CRC matches" if not c.damaged else f"{len(c.damaged)} damaged"
        extra = f", {c.without_crc} without a stored CRC" if c.without_crc else ""
        summary = {"ok": "", "absent": "; no summary (not closed)", "damaged": "; summary CRC mismatch"}[c.summary]
        lines.append(f"Check:             {c.file}: {c.chunks} chunks ({checked} checked), {state}{extra}{summary}")
        for d in c.damaged:
            lines.append(f"                   damaged chunk {d.index} at byte {d.offset}, messages "
                         f"{d.start_time_ns / 1e9:.3f} .. {d.end_time_ns / 1e9:.3f} s: {d.problem}")
        lines += [f"                   {p}" for p in c.problems]
    return lines
