"""The `full` model from the command line: `bha static` carries the tip, its orientation
and the fitted arcs per section; `bha workspace` writes the reachable tip set."""
from __future__ import annotations

import csv
import json
import math

import pytest

from bha_ros.cli import main


def test_static_json_has_tip_orientation_and_section_arcs(capsys):
    code = main(["static", "--config", "config/arm.yaml", "--pressures-bar", "1", "0", "0", "0", "0.5", "0",
                 "--no-gravity", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["tip"]) == 3 and out["tip"][0] < -0.05  # bellows 1 on +x pushes the tip to -x
    assert len(out["tip_orientation"]["quaternion_xyzw"]) == 4
    assert len(out["sections"]) == 2
    s1, s2 = out["sections"]
    assert s1["curvature_1_m"] > 1.0 and abs(math.remainder(s1["bending_plane_rad"] - math.pi, 2 * math.pi)) < 1e-6
    assert s1["length_m"] > 0.1014 and s2["length_m"] > 0.1014  # pressurised bellows lengthen
    assert out["stable"] is True


def test_static_with_a_tip_force_and_gravity(capsys):
    assert main(["static", "--config", "config/arm.yaml", "--pressures-bar", "0", "0", "0", "0", "0", "0",
                 "--tip-force", "0", "0.5", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["tip"][1] > 0.001


def test_workspace_writes_csv_and_plot(tmp_path, capsys):
    assert main(["workspace", "--config", "config/arm.yaml", "--samples", "6", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["samples"] == 6 and summary["solved"] + len(summary["failed"]) == 6
    rows = list(csv.DictReader((tmp_path / "workspace.csv").open()))
    assert len(rows) == summary["solved"]
    assert (tmp_path / "workspace.png").stat().st_size > 10000
    # the first sample is the all-zero corner: the arm at rest, sagging a little under gravity
    assert float(rows[0]["tip_z_m"]) == pytest.approx(2 * 0.1014, abs=0.005)


@pytest.mark.parametrize("argv, message", [
    (["workspace", "--config", "config/paper.yaml", "--samples", "3"], "needs a `model: full` config"),
    (["workspace", "--config", "config/arm.yaml", "--samples", "0"], "--samples 0 not allowed"),
    (["static", "--config", "config/arm.yaml", "--pressures-bar", "2", "0", "0", "0", "0", "0"], "s1_b1"),
])
def test_bad_requests_are_one_line_errors(argv, message, capsys, tmp_path):
    assert main(argv + (["--out", str(tmp_path)] if argv[0] == "workspace" else [])) == 2
    err = capsys.readouterr().err
    assert err.startswith("bha: error:") and message in err and len(err.strip().splitlines()) == 1


def test_static_takes_the_rotation_and_gripper_pressures(capsys):
    from bha_ros.model.end_effector import load_end_effector

    ee = load_end_effector("config/arm.yaml")
    assert main(["static", "--config", "config/arm.yaml", "--rotation-bar", "0.75", "--gripper-bar", "0.3",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["end_effector"]
    assert out["rotation_angle_rad"] == ee.rotation_angle_rad(0.75e5)
    assert out["gripper_position_m"] == ee.gripper_position_m(0.3e5)
    assert out["pressures_pa"] == {"rotation": 0.75e5, "gripper": 0.3e5}
    assert main(["static", "--config", "config/arm.yaml", "--rotation-bar", "1.5"]) == 0
    text = capsys.readouterr().out
    assert f"rotation joint: {ee.rotation_angle_rad(1.5e5):.6f} rad" in text and "gripper opening: 0.080000 m" in text


def test_simulate_records_the_joint_and_the_gripper(tmp_path, capsys):
    from bha_ros.model.end_effector import load_end_effector

    ee = load_end_effector("config/arm.yaml")
    assert main(["simulate", "--config", "config/arm.yaml", "--duration", "0.5", "--rotation-bar", "1.5",
                 "--out", str(tmp_path), "--json"]) == 0
    final = json.loads(capsys.readouterr().out)["end_effector"]
    expected = ee.rotation_angle_rad(1.5e5) * (1 - math.exp(-0.5 / ee.rotation_time_constant_s))
    assert final["rotation_angle_rad"] == pytest.approx(expected, rel=1e-9)
    rows = list(csv.DictReader((tmp_path / "tip_response.csv").open()))
    assert float(rows[0]["rotation_angle_rad"]) == 0.0 and float(rows[-1]["gripper_position_m"]) == 0.08
    assert float(rows[-1]["rotation_angle_rad"]) == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize("argv, message", [
    (["static", "--config", "config/paper.yaml", "--rotation-bar", "1"],
     "--rotation-bar is not available for the paper model: it has only its two bending sections"),
    (["simulate", "--config", "config/paper.yaml", "--duration", "0.1", "--gripper-bar", "1"],
     "--gripper-bar is not available for the paper model"),
    (["static", "--config", "config/arm.yaml", "--gripper-bar", "2"],
     "--gripper-bar 2 not allowed: must be 0 to 1.5 bar"),
])
def test_end_effector_options_refused_in_one_line(argv, message, capsys, tmp_path):
    assert main(argv + (["--out", str(tmp_path)] if argv[0] == "simulate" else [])) == 2
    err = capsys.readouterr().err
    assert err.startswith("bha: error:") and message in err and len(err.strip().splitlines()) == 1
