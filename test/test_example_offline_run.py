"""examples/offline_run.py, run as a user runs it: it writes a bag of the full model's step
response and plots it; the swing's period in the bag matches the model's first mode."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bha_ros.bag import BagReader
from bha_ros.model.build import build_model

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "offline_run.py"


def test_offline_example_writes_a_bag_and_plots_it(tmp_path):
    out = tmp_path / "offline"
    run = subprocess.run([sys.executable, str(EXAMPLE), "--out", str(out), "--duration", "2"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    for name in ("tip_response.png", "backbone.png", "pressures.png"):
        assert (out / "plots" / name).stat().st_size > 10_000, name
    with BagReader(out / "bag") as bag:
        counts = {t.name: t.message_count for t in bag.topics.values()}
    assert counts == {"/bha/arm_state": 200, "/bha/tip_pose": 200, "/bha/pressure_setpoint": 200}
    # The 0.5 bar step on s1_b1 swings the tip in the x-z plane about the new equilibrium:
    # its period is that of the first bending mode there (modes about the equilibrium).
    summary = json.loads((out / "plots" / "summary.json").read_text())
    f1 = build_model("config/arm.yaml").modes(1, np.array([0.5e5, 0, 0, 0, 0, 0]))[0]
    assert summary["dominant_period_axis"] == "x"
    assert summary["dominant_period_s"] == pytest.approx(1.0 / f1, rel=0.03)
