"""The recorder when the disk fails it: a full disk (a real one: a small tmpfs) and a bag
path it may not write to. One clear line, the bag closed with its metadata, exit status 1."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import time

import pytest
from test_recorder_live import RELIABLE, NumberedPublishers, arm_state

from bha_msgs.msg import ArmState
from bha_ros.bag import BagReader
from bha_ros.processes import find_executable
from ros_harness import Probe, node_env

pytestmark = pytest.mark.ros

DISK_BYTES = 4 * 1024 * 1024  # the writer keeps 2 MiB of it back for closing


def _can_mount_tmpfs() -> bool:
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
                           capture_output=True, timeout=30)
    return probe.returncode == 0


def _error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "error" in line.lower() or "Traceback" in line]


@pytest.mark.skipif(not _can_mount_tmpfs(), reason="needs root to mount a small tmpfs in a mount namespace")
def test_full_disk_closes_the_bag_with_metadata_and_exits_1(ros_domain_id, tmp_path):
    disk, kept = tmp_path / "disk", tmp_path / "kept"
    disk.mkdir()
    kept.mkdir()
    recorder = find_executable("recorder")
    # The tmpfs exists only in the recorder's mount namespace: copy the bag out before it goes.
    script = (f"mount -t tmpfs -o size={DISK_BYTES} tmpfs {disk} && "
              f"{recorder} --ros-args -r __ns:=/bha -p output:={disk}/bag -p 'topics:=[/bha/arm_state]'; "
              f"rc=$?; cp -a {disk}/bag {kept}/ ; exit $rc")
    proc = subprocess.Popen(["unshare", "-m", "bash", "-c", script], env=node_env(ros_domain_id),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    probe = Probe(ros_domain_id)
    try:
        topics = NumberedPublishers(probe, [("/bha/arm_state", ArmState, RELIABLE, arm_state)])
        topics.wait_matched(60)
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline:
            topics.run(count=20, rate_hz=400.0)
        out, err = proc.communicate(timeout=60)
    finally:
        probe.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    errors = _error_lines(err)
    assert len(errors) == 1, err
    match = re.fullmatch(rf"\[recorder\] error: cannot write bag {disk}/bag: No space left on device; recording "
                         r"stopped, the bag holds the (\d+) messages taken before, closed with its metadata.yaml",
                         errors[0])
    assert match, errors[0]
    held = int(match.group(1))

    bag = kept / "bag"
    assert sorted(p.name for p in bag.iterdir()) == ["bag_0.mcap", "metadata.yaml"]  # reserve gone
    with BagReader(bag) as reader:  # complete: metadata.yaml and the MCAP summary, no recovery
        assert reader.message_count == held > 100
        seqs = [int(m.header.frame_id) for _, m in reader.decoded()]
    assert seqs == list(range(held))  # what it holds is everything up to the fault
    assert held < topics.sent["/bha/arm_state"]  # the disk did fill up


def test_unwritable_bag_path_is_one_line_and_exit_2(ros_domain_id, tmp_path):
    """Root writes through permissions, so as root the path is on a read-only tmpfs."""
    locked = tmp_path / "locked"
    locked.mkdir()
    recorder = [str(find_executable("recorder")), "--ros-args", "-p", f"output:={locked}/bag"]
    if os.geteuid() == 0:
        if not _can_mount_tmpfs():
            pytest.skip("root without the right to mount: no path is unwritable for it")
        command = ["unshare", "-m", "bash", "-c", f"mount -t tmpfs -o ro tmpfs {locked} && exec \"$@\"", "-",
                   *recorder]
        reason = "Read-only file system"
    else:
        locked.chmod(0o500)
        command, reason = recorder, "Permission denied"
    try:
        result = subprocess.run(command, env=node_env(ros_domain_id), capture_output=True, text=True, timeout=120)
    finally:
        locked.chmod(0o700)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip() == f"[recorder] error: cannot create bag {locked}/bag: {reason}"
    assert not (locked / "bag").exists()
