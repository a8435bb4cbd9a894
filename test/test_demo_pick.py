"""The demo's pick-and-place scenario end to end: live suite with an object in the scene, the
controller's MoveTip, gripper and rotate actions, the figures per phase and the plot."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ros_harness import node_env

pytestmark = pytest.mark.ros


def test_demo_pick_holds_the_tip_within_5_mm_with_the_payload(ros_domain_id, tmp_path):
    out = tmp_path / "demo"
    run = subprocess.run([sys.executable, "-m", "bha_ros", "demo", "--only", "pick", "--out", str(out)],
                         env=node_env(ros_domain_id), capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    pick = out / "pick"
    assert (pick / "pick_place.png").stat().st_size > 10_000
    summary = json.loads((pick / "summary.json").read_text())
    phases = {row["phase"]: row for row in summary["phases"]}
    assert list(phases) == ["above", "open", "descend", "close", "lift", "rotate", "carry", "place", "release"]
    # The gripper closed on the object (stalled at its width: the payload from then on), the
    # rotation got there, the object was let go at the place point.
    close = phases["close"]["goal"]
    assert close["succeeded"] and close["stalled"] and not close["reached_goal"]
    assert close["position_m"] == pytest.approx(summary["object"]["object.width"], abs=1e-3)
    assert phases["rotate"]["goal"]["reached_goal"] and phases["release"]["goal"]["reached_goal"]
    assert all(row["move"]["succeeded"] for row in summary["phases"] if "move" in row)
    # Every phase held within 5 mm, the ones carrying the payload included.
    worst = {name: row["error_max_last_2s_mm"] for name, row in phases.items()}
    assert summary["all_within_tolerance"], worst
    assert all(v <= 5.0 for v in worst.values()), worst
    logs = (pick / "logs" / "simulator.log").read_text()
    assert "object held (0.1 kg)" in logs and "object released" in logs
    assert "venting" not in (pick / "logs" / "pressure_command.log").read_text()
