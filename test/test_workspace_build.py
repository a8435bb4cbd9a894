"""The README's workspace recipe: the repository cloned into ws/src/bha_ros, built with colcon
from ws/ in a clean shell, and a node started from that workspace as `ros2 run` would.

The underlay here is the PyPI set-up's venv (where a ROS install would be /opt/ros/<distro>);
it has no tf2_msgs, control_msgs or robotino_msgs, so the recipe's line for that case is the one used.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from tf2_msgs.msg import TFMessage

from bha_msgs.msg import ArmState
from ros_harness import Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
# The README's commands, word for word (its "Workspace build" section).
BUILD = ("colcon build --base-paths src/bha_ros src/bha_ros/msg_defs/bha_msgs src/bha_ros/msg_defs/tf2_msgs "
         "src/bha_ros/msg_defs/control_msgs src/bha_ros/msg_defs/robotino_msgs "
         "--cmake-args -DPython3_EXECUTABLE=$VIRTUAL_ENV/bin/python")
UNDERLAY = (". {venv}/bin/activate && export AMENT_PREFIX_PATH=$VIRTUAL_ENV CMAKE_PREFIX_PATH=$VIRTUAL_ENV")


def _clone(dest: Path) -> None:
    """The repository's files as a clone has them (tracked and new, no build output)."""
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                           check=True, capture_output=True, text=True).stdout.split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


def _clean_shell(script: str, cwd: Path, domain: int | None = None, **kw) -> subprocess.Popen:
    env = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"), "LANG": "C.UTF-8",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    if domain is not None:
        env["ROS_DOMAIN_ID"] = str(domain)
    return subprocess.Popen(["bash", "-c", script], cwd=cwd, env=env, text=True, **kw)


README = (ROOT / "README.md").read_text()


def test_readme_states_the_recipe_this_test_runs():
    assert BUILD in README
    ros_install = ("colcon build --base-paths src/bha_ros src/bha_ros/msg_defs/bha_msgs "
                   "src/bha_ros/msg_defs/robotino_msgs")
    assert ros_install + "\n" in README


def test_workspace_build_finds_both_packages_and_runs_a_node(tmp_path, ros_domain_id):
    ws = tmp_path / "ws"
    _clone(ws / "src" / "bha_ros")
    build = _clean_shell(f"{UNDERLAY.format(venv=VENV)} && {BUILD} --event-handlers console_cohesion- "
                         f"> build.log 2>&1", ws)
    assert build.wait(timeout=1200) == 0, (ws / "build.log").read_text()[-3000:]
    built = sorted(p.name for p in (ws / "install").iterdir() if p.is_dir())
    assert built == ["bha_msgs", "bha_ros", "control_msgs", "robotino_msgs", "tf2_msgs"]
    # `ros2 run bha_ros simulator`: the ament index of the sourced workspace names the prefix.
    run = (f"{UNDERLAY.format(venv=VENV)} && . install/setup.bash && "
           "prefix=$(python -c 'from ament_index_python import get_package_prefix as p; print(p(\"bha_ros\"))') && "
           "python -c 'import bha_msgs, bha_ros; print(bha_msgs.__file__); print(bha_ros.__file__)' && "
           "exec $prefix/lib/bha_ros/simulator --ros-args -r __ns:=/bha -p model:=paper")
    node = _clean_shell(run, ws, ros_domain_id, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    probe = Probe(ros_domain_id)
    try:
        probe.subscribe(ArmState, "/bha/arm_state")
        probe.subscribe(TFMessage, "/tf")
        wait_until(lambda: probe.messages("/bha/arm_state") and probe.messages("/tf") or node.poll() is not None,
                   120, "arm_state and /tf from the workspace's simulator")
        assert node.poll() is None, node.stdout.read()
    finally:
        probe.close()
        node.send_signal(2)
        out = node.communicate(timeout=30)[0]
    msgs_file, ros_file = out.splitlines()[:2]
    assert msgs_file.startswith(str(ws / "install" / "bha_msgs")), out
    assert ros_file.startswith(str(ws)), out
