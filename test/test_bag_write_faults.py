"""BagWriter on a disk that refuses writes (injected: a fake disk of a given capacity, or
one that fails with EIO): the bag stops, is completed on close in the room kept back, and
holds exactly the messages accepted before the fault."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from bha_ros.bag import BagError, BagReader, BagWriter
from bha_ros.bag import messages as msgs
from bha_ros.bag.errors import BagWriteError
from bha_ros.bag.output_file import OutputFile


class FakeDisk:
    """Free space shared by the bag file and its reserve; `fail` makes every write fail."""

    def __init__(self, capacity_bytes: int, fail: int | None = None) -> None:
        self.free = capacity_bytes
        self.fail = fail

    def file(self, path: Path, reserve_path: Path, reserve_bytes: int) -> OutputFile:
        disk = self

        class OnFakeDisk(OutputFile):
            def _os_write(self, data: bytearray) -> int:
                if disk.fail is not None:
                    raise OSError(disk.fail, os.strerror(disk.fail))
                if disk.free == 0:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                n = min(len(data), disk.free)
                disk.free -= n
                return super()._os_write(data[:n])

            def _make_reserve(self, path: Path, size: int) -> None:
                if size > disk.free:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                disk.free -= size
                self.reserved = size
                super()._make_reserve(path, 1)

            def _drop_reserve(self, path: Path) -> None:
                disk.free += self.reserved
                super()._drop_reserve(path)

        return OnFakeDisk(path, reserve_path, reserve_bytes)


def payload(i: int) -> bytes:
    return msgs.serialize(msgs.pose_stamped([i, 0, 0, 0, 0, 0, 1], i, frame_id=str(i)))


def fill(bag: BagWriter, limit: int = 100_000) -> int:
    """Write numbered messages until the bag refuses one; returns how many it accepted."""
    for i in range(limit):
        try:
            bag.write("/tip", msgs.POSE_STAMPED, payload(i), 1_000 + i)
        except BagWriteError:
            return bag.message_count
    raise AssertionError("the disk never filled up")


def open_with(disk: FakeDisk, path: Path, messages: int) -> BagWriter:
    """An open bag of small chunks on `disk` holding `messages` numbered messages."""
    bag = BagWriter(path, chunk_size_bytes=4096, open_file=disk.file)
    bag.open()
    for i in range(messages):
        bag.write("/tip", msgs.POSE_STAMPED, payload(i), 1_000 + i)
    return bag


def frame_ids(path: Path, recover: bool = False) -> list[int]:
    with BagReader(path, recover=recover) as reader:
        return [int(m.header.frame_id) for _, m in reader.decoded()]


@pytest.mark.parametrize("chunk_size", [4096, 64 * 1024])
def test_full_disk_stops_the_bag_and_close_completes_it(tmp_path, chunk_size):
    disk = FakeDisk(capacity_bytes=chunk_size + 1024 * 1024 + 300_000)
    bag = BagWriter(tmp_path / "b", chunk_size_bytes=chunk_size, open_file=disk.file)
    bag.open()
    accepted = fill(bag)
    assert disk.free == 0 and bag.fault == f"cannot write bag {tmp_path / 'b'}: No space left on device"
    with pytest.raises(BagWriteError, match="No space left"):  # no more messages, nor flushes
        bag.write("/tip", msgs.POSE_STAMPED, payload(accepted), 10**9)
    with pytest.raises(BagWriteError):
        bag.flush()
    assert bag.flush_if_due() is False
    bag.close()
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["b_0.mcap", "metadata.yaml"]
    assert frame_ids(tmp_path / "b") == list(range(accepted))  # complete, nothing lost, nothing twice
    assert accepted > 100


def test_fault_on_the_closing_write_still_completes_with_the_reserve(tmp_path):
    """The disk fills exactly while closing (no fault seen before): the reserve covers it."""
    disk = FakeDisk(capacity_bytes=10**9)
    bag = open_with(disk, tmp_path / "b", 50)
    disk.free = 0
    bag.close()
    assert frame_ids(tmp_path / "b") == list(range(50))


def test_closing_fails_when_even_the_reserve_is_not_enough(tmp_path):
    disk = FakeDisk(capacity_bytes=10**9)
    bag = open_with(disk, tmp_path / "b", 200)
    bag.flush()
    disk.fail = errno.EIO  # the device is gone: nothing more reaches it
    with pytest.raises(BagWriteError, match=r"could not be closed \(Input/output error\): \d+ bytes are on "
                                            r"disk without summary or metadata.yaml; read them with `bha bag info "
                                            r"--recover`"):
        bag.close()
    assert not (tmp_path / "b" / "metadata.yaml").exists()
    assert frame_ids(tmp_path / "b", recover=True) == list(range(200))  # the flushed chunks survive


def test_io_error_while_recording_is_a_write_fault_too(tmp_path):
    disk = FakeDisk(capacity_bytes=10**9)
    bag = open_with(disk, tmp_path / "b", 20)
    disk.fail = errno.EIO
    with pytest.raises(BagWriteError, match="Input/output error"):
        bag.flush()
    disk.fail = None  # the device came back: close completes the bag with all 20
    bag.close()
    assert frame_ids(tmp_path / "b") == list(range(20))


def test_disk_too_full_for_the_reserve_refuses_to_start(tmp_path):
    disk = FakeDisk(capacity_bytes=100_000)
    with pytest.raises(BagError, match=f"^cannot create bag {tmp_path / 'b'}: No space left on device$"):
        BagWriter(tmp_path / "b", open_file=disk.file).open()
    assert not (tmp_path / "b").exists()
