"""Reading what is left of a bag after a crash.

1. A child process records in real time and is SIGKILLed; it reports each message it wrote
   through a pipe. Whatever was older than 1 s at its last write must be recovered, and the
   recovered messages must be exactly the first ones written, bytes unchanged.
2. A complete bag cut at many offsets: the recovered messages are always a prefix of the
   written ones, and include every message of every chunk that ends before the cut.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from bha_ros.bag import BagError, BagReader, BagWriter
from bha_ros.bag import messages as msgs
from bha_ros.bag.info import bag_info, format_info

REPO = Path(__file__).resolve().parents[1]
CHUNK_DURATION_S = 0.5
MUST_SURVIVE_S = 1.0

CHILD = r"""
import sys, time
from bha_ros.bag import BagWriter
from bha_ros.bag import messages as msgs
bag = BagWriter(sys.argv[1], chunk_duration_s=float(sys.argv[2]))
bag.open()
i = 0
while True:
    now = time.time_ns()
    bag.write("/bha/tip_pose", msgs.POSE_STAMPED,
              msgs.serialize(msgs.pose_stamped([i * 1e-3, 0, 0.5, 0, 0, 0, 1], i)), now)
    sys.stdout.write(f"{i} {now}\n")
    sys.stdout.flush()
    i += 1
    time.sleep(0.004)
"""


def test_recovers_everything_older_than_one_second_after_sigkill(tmp_path):
    path = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(path), str(CHUNK_DURATION_S)],
                             stdout=subprocess.PIPE, text=True, env=env)
    reported: list[tuple[int, int]] = []
    deadline = time.monotonic() + 60.0
    try:
        # Record for at least 2.5 s of the child's own time, so several chunks are on disk.
        while not reported or reported[-1][1] - reported[0][1] < 2.5e9:
            line = child.stdout.readline()
            assert line, f"child stopped early with status {child.poll()}"
            reported.append(tuple(int(v) for v in line.split()))
            assert time.monotonic() < deadline, "child too slow to record 2.5 s"
        child.send_signal(signal.SIGKILL)
        reported += [tuple(int(v) for v in line.split()) for line in child.stdout]
    finally:
        child.kill()
        child.wait()
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL

    with pytest.raises(BagError, match="--recover"):
        BagReader(path).open()
    with BagReader(path, recover=True) as bag:
        assert not bag.recovery.complete
        got = [(obj.header.stamp.nanosec, m.log_time_ns) for m, obj in bag.decoded()]
    # The child may die between a write and its report: one unreported message may be there.
    shared = min(len(got), len(reported))
    assert got[:shared] == reported[:shared], "recovered messages are not the first ones written"
    assert len(got) <= len(reported) + 1
    last_write_ns = reported[-1][1]
    must_have = [r for r in reported if r[1] <= last_write_ns - MUST_SURVIVE_S * 1e9]
    assert len(got) >= len(must_have), (
        f"lost messages older than {MUST_SURVIVE_S} s: recovered {len(got)}, needed {len(must_have)}")


def write_bag(path: Path, n: int) -> list[bytes]:
    payloads = [msgs.serialize(msgs.pose_stamped([i, 0, 0, 0, 0, 0, 1], i)) for i in range(n)]
    with BagWriter(path, chunk_size_bytes=4096) as bag:
        for i, data in enumerate(payloads):
            bag.write("/tip", msgs.POSE_STAMPED, data, 1_000 + i)
    return payloads


def test_cut_anywhere_recovers_a_prefix_up_to_the_last_whole_chunk(tmp_path):
    payloads = write_bag(tmp_path / "full", 300)
    mcap_file = tmp_path / "full" / "full_0.mcap"
    data = mcap_file.read_bytes()
    with mcap_file.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    # Messages available once a chunk (and everything before it) is on disk.
    chunk_ends = sorted((c.chunk_start_offset + c.chunk_length, c.message_end_time - 1_000 + 1)
                        for c in summary.chunk_indexes)
    assert len(chunk_ends) >= 5
    cut_dir = tmp_path / "cut"
    previous = 0
    for cut in range(0, len(data) + 1, 211):
        shutil.rmtree(cut_dir, ignore_errors=True)
        cut_dir.mkdir()
        (cut_dir / "cut_0.mcap").write_bytes(data[:cut])
        if cut < 8 + 9:  # not even the magic and a record header: nothing to recover
            with pytest.raises(BagError):
                BagReader(cut_dir, recover=True).open()
            continue
        with BagReader(cut_dir, recover=True) as bag:
            got = [m.data for m in bag.messages()]
        assert got == payloads[: len(got)]
        expected_min = max((n for end, n in chunk_ends if end <= cut), default=0)
        assert len(got) >= expected_min, f"cut at {cut}: {len(got)} < {expected_min}"
        assert len(got) >= previous
        previous = len(got)
    assert previous == len(payloads)


def test_info_recover_reports_an_incomplete_file(tmp_path):
    write_bag(tmp_path / "full", 100)
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (tmp_path / "full" / "full_0.mcap").read_bytes()
    (cut / "cut_0.mcap").write_bytes(data[: len(data) // 2])
    with BagReader(cut, recover=True) as bag:
        info = bag_info(bag)
    assert info["recovery"][0]["complete"] is False
    assert 0 < info["message_count"] < 100
    assert "incomplete" in format_info(info)


def test_garbage_file_is_a_clear_error(tmp_path):
    bag = tmp_path / "junk"
    bag.mkdir()
    (bag / "junk_0.mcap").write_bytes(b"this is not an mcap file at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        BagReader(bag, recover=True).open()


def test_recover_reads_a_recording_in_progress(tmp_path):
    """While the writer is open: the flushed chunks are read, the open one is not, and a
    reader opened earlier does not see messages written after it opened."""
    payloads = [msgs.serialize(msgs.pose_stamped([i, 0, 0, 0, 0, 0, 1], i)) for i in range(30)]
    with BagWriter(tmp_path / "live") as writer:
        for i in range(20):
            writer.write("/tip", msgs.POSE_STAMPED, payloads[i], 1_000 + i)
        writer.flush()
        writer.write("/tip", msgs.POSE_STAMPED, payloads[20], 1_020)  # in the open chunk
        with BagReader(tmp_path / "live", recover=True) as bag:
            assert bag.message_count == 20 and not bag.recovery.complete
            writer.flush()
            for i in range(21, 30):
                writer.write("/tip", msgs.POSE_STAMPED, payloads[i], 1_000 + i)
            writer.flush()
            assert [m.data for m in bag.messages()] == payloads[:20]
