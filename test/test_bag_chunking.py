"""The writer's chunk policy: a chunk is closed by age (wall clock) or by size.

The chunk boundaries are read back from the MCAP summary's chunk indexes with the `mcap`
library, and the clock is injected, so the tests are exact and do not sleep.
"""
from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader

from bha_ros.bag import BagWriter
from bha_ros.bag import messages as msgs

T0_NS = 1_700_000_000_000_000_000


class FakeClock:
    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def chunk_message_counts(path: Path) -> list[tuple[int, int, int]]:
    """(message_start_time, message_end_time, message count) of every chunk, in file order."""
    with (path / f"{path.name}_0.mcap").open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    with (path / f"{path.name}_0.mcap").open("rb") as stream:
        times = [m.log_time for _, _, m in make_reader(stream).iter_messages(log_time_order=False)]
    return [(c.message_start_time, c.message_end_time,
             sum(c.message_start_time <= t <= c.message_end_time for t in times)) for c in chunks]


def test_chunk_closed_when_oldest_message_reaches_duration(tmp_path):
    clock = FakeClock()
    data = msgs.serialize(msgs.point_stamped([1, 2, 3], T0_NS))
    # 100 Hz wall clock; chunk_duration 0.25 s -> the 26th message of a chunk (t = 0.25 s after
    # its first) is the first one that finds the chunk due, so 26 messages per chunk.
    with BagWriter(tmp_path / "b", chunk_duration_s=0.25, clock_ns=clock) as bag:
        for i in range(100):
            clock.now_ns = i * 10_000_000
            bag.write("/p", msgs.POINT_STAMPED, data, T0_NS + i * 10_000_000)
        assert bag.chunks_closed == 3
    counts = [n for _, _, n in chunk_message_counts(tmp_path / "b")]
    assert counts == [26, 26, 26, 22]


def test_flush_if_due_closes_a_quiet_chunk(tmp_path):
    clock = FakeClock()
    data = msgs.serialize(msgs.point_stamped([1, 2, 3], T0_NS))
    with BagWriter(tmp_path / "b", chunk_duration_s=0.5, clock_ns=clock) as bag:
        bag.write("/p", msgs.POINT_STAMPED, data, T0_NS)
        clock.now_ns = 499_999_999
        assert not bag.flush_if_due()
        clock.now_ns = 500_000_000
        assert bag.flush_if_due()
        assert not bag.flush_if_due(), "nothing pending after a flush"
        assert bag.chunks_closed == 1
        bag.write("/p", msgs.POINT_STAMPED, data, T0_NS + 1)
    assert [n for _, _, n in chunk_message_counts(tmp_path / "b")] == [1, 1]


def test_chunk_closed_by_size_and_age_restarts(tmp_path):
    clock = FakeClock()
    data = bytes(msgs.serialize(msgs.point_stamped([0, 0, 0], T0_NS))) + bytes(1000)  # ~1 kB payload
    # The clock never advances: only the size rule can close chunks.
    with BagWriter(tmp_path / "b", chunk_size_bytes=8192, chunk_duration_s=0.5, clock_ns=clock) as bag:
        for i in range(40):
            bag.write("/p", msgs.POINT_STAMPED, data, T0_NS + i)
        size_chunks = bag.chunks_closed
    chunks = chunk_message_counts(tmp_path / "b")
    assert size_chunks >= 4
    assert sum(n for _, _, n in chunks) == 40
    # Each closed chunk went past 8192 bytes with its last message, not before (the first
    # chunk also holds the schema and channel records, so it is left out).
    record = len(data) + 31  # opcode 1, length 8, channel id 2, sequence 4, two times 16
    for _, _, n in chunks[1:-1]:
        assert (n - 1) * record <= 8192 < n * record
