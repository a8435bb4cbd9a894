"""The main job's scenario (a) end to end: live suite, recorder, bag, `bha plot`.

The seed paper's run is the undamped free vibration of the arm about its loaded
equilibrium, so the period `bha plot` finds in the recorded bag must be the model's 1/f1.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from bha_ros.model.build import build_model
from ros_harness import node_env

pytestmark = pytest.mark.ros


def test_demo_paper_scenario_records_and_plots_the_seed_run(ros_domain_id, tmp_path):
    out = tmp_path / "demo"
    run = subprocess.run([sys.executable, "-m", "bha_ros", "demo", "--only", "paper", "--out", str(out)],
                         env=node_env(ros_domain_id), capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    paper = out / "paper"
    for png in ("tip_response.png", "backbone.png", "pressures.png"):
        assert (paper / png).stat().st_size > 10_000, png
    summary = json.loads((paper / "summary.json").read_text())
    counts = summary["message_counts"]
    assert counts["/demo/arm_state"] >= 100  # 1 s at 100 Hz
    model = build_model("config/paper.yaml")
    period = 1.0 / model.modes(1, model.params.pressures_pa)[0]
    assert summary["dominant_period_s"] == pytest.approx(period, rel=0.02)
    assert "bha demo: finished" in run.stdout
