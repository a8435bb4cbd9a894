"""`bha bag info --check`: every chunk against its CRC, damaged ones named (flipped bytes)."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from mcap.reader import make_reader

from bha_ros.bag import BagWriter
from bha_ros.bag import messages as msgs
from bha_ros.bag.check import check_bag
from bha_ros.processes import find_executable

MESSAGES = 400


def write_bag(path: Path, compression: str = "none") -> list:
    """A bag of numbered tip poses in many small chunks; returns the chunk indexes."""
    with BagWriter(path, chunk_size_bytes=4096, compression=compression) as bag:
        for i in range(MESSAGES):
            bag.write("/bha/tip_pose", msgs.POSE_STAMPED, msgs.serialize(msgs.pose_stamped([i, 0, 0, 0, 0, 0, 1], i)),
                      1_000_000_000 + i * 10_000_000)
    with (path / f"{path.name}_0.mcap").open("rb") as f:
        return list(make_reader(f).get_summary().chunk_indexes)


def flip(file: Path, offset: int) -> None:
    data = bytearray(file.read_bytes())
    data[offset] ^= 0x5A
    file.write_bytes(bytes(data))


def bha(*args) -> subprocess.CompletedProcess:
    return subprocess.run([str(find_executable("bha")), *map(str, args)], capture_output=True, text=True, timeout=120)


def test_intact_bag_passes_the_check(tmp_path):
    chunks = write_bag(tmp_path / "b")
    result = bha("bag", "info", "--check", tmp_path / "b")
    assert result.returncode == 0, result.stderr
    assert f"Check:             b_0.mcap: {len(chunks)} chunks ({len(chunks)} checked), every chunk CRC matches" \
        in result.stdout


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_flipped_bytes_in_two_chunks_are_named(tmp_path, compression):
    chunks = write_bag(tmp_path / "b", compression)
    assert len(chunks) >= 8
    mcap = tmp_path / "b" / "b_0.mcap"
    for n in (3, 7):  # 1-based chunk numbers; a byte near the end of each is in its data
        ci = chunks[n - 1]
        flip(mcap, ci.chunk_start_offset + ci.chunk_length - 20)

    plain = bha("bag", "info", tmp_path / "b")
    assert plain.returncode == 0  # the summary alone does not see it: that is what --check is for

    result = bha("bag", "info", "--check", tmp_path / "b")
    assert result.returncode == 1, result.stdout + result.stderr
    assert f"b_0.mcap: {len(chunks)} chunks ({len(chunks)} checked), 2 damaged" in result.stdout
    named = [int(m) for m in re.findall(r"damaged chunk (\d+) at byte", result.stdout)]
    assert named == [3, 7]
    for n in (3, 7):
        ci = chunks[n - 1]
        line = next(ln for ln in result.stdout.splitlines() if f"damaged chunk {n} " in ln)
        assert f"at byte {ci.chunk_start_offset}, messages {ci.message_start_time / 1e9:.3f} .. " in line
        assert ("CRC mismatch" in line) if compression == "none" else ("CRC mismatch" in line or "decompressed" in line)


def test_damaged_summary_is_reported_and_chunks_still_checked(tmp_path):
    chunks = write_bag(tmp_path / "b")
    mcap = tmp_path / "b" / "b_0.mcap"
    flip(mcap, mcap.stat().st_size - 60)  # inside the summary section
    flip(mcap, chunks[1].chunk_start_offset + chunks[1].chunk_length - 20)
    [check] = check_bag(tmp_path / "b")
    assert check.summary == "damaged" and not check.ok
    assert check.chunks == len(chunks)  # found by walking the records instead
    assert [d.index for d in check.damaged] == [2]


def test_unclosed_file_is_walked_up_to_where_it_is_cut(tmp_path):
    chunks = write_bag(tmp_path / "b")
    mcap = tmp_path / "b" / "b_0.mcap"
    cut = chunks[5].chunk_start_offset + 100  # inside chunk 6: as a SIGKILL leaves it
    mcap.write_bytes(mcap.read_bytes()[:cut])
    (tmp_path / "b" / "metadata.yaml").unlink()
    [check] = check_bag(tmp_path / "b")
    assert check.summary == "absent" and check.chunks == 5 and not check.damaged
    assert check.problems == [f"the record at byte {chunks[5].chunk_start_offset} runs past the end of the file "
                              "(cut short, or its length field is damaged): nothing after it was checked"]
    result = bha("bag", "info", "--check", "--recover", tmp_path / "b")
    assert result.returncode == 1 and "runs past the end of the file" in result.stdout
