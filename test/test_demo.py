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


def test_headline_prints_each_figure_to_its_meaningful_digits():
    from bha_ros.demo import headline

    summary = {"duration_s": 20.591, "dominant_period_s": None,
               "targets": [{"at_s": 1.09, "target_mm": [104.8, -0.0, 233.5], "hold_s": 3.0, "step_mm": 109.49,
                            "settled_error_mm": 0.15, "time_to_2mm_s": 2.17, "overshoot_mm": 14.97},
                           {"at_s": 4.09, "target_mm": [-95.94, 63.57, 226.65], "hold_s": 3.0, "step_mm": 210.58,
                            "settled_error_mm": 4.17, "time_to_2mm_s": None, "overshoot_mm": 47.55,
                            "path_deviation_mm": 3.456}],
               "tip_loads": [{"at_s": 13.1, "force_n": [1.0, 0.0, 0.0], "peak_deviation_mm": 6.95,
                              "recovery_to_2mm_s": 0.88, "final_deviation_mm": 0.09},
                             {"at_s": 16.1, "force_n": [0.0, 0.0, 0.0], "peak_deviation_mm": 6.96,
                              "recovery_to_2mm_s": None, "final_deviation_mm": 2.5}]}
    assert headline(summary) == [
        "20.591 s recorded",
        "target 1 [105, 0, 234] mm (a 109.5 mm step): within 2 mm after 2.170 s, overshoot 14.97 mm, "
        "error 0.15 mm at the end of its 3.0 s hold",
        "target 2 [-96, 64, 227] mm (a 210.6 mm step): never within 2 mm, overshoot 47.55 mm, "
        "3.46 mm off the straight line, error 4.17 mm at the end of its 3.0 s hold",
        "push (1, 0, 0) N: peak deviation 6.95 mm, back within 2 mm after 0.880 s, 0.09 mm at the end",
        "load released: peak deviation 6.96 mm, not back within 2 mm, 2.50 mm at the end",
    ]
    assert headline({"duration_s": 4.313, "dominant_period_s": 0.45}) == [
        "4.313 s recorded, dominant period of the tip 0.450 s (free vibration)"]
