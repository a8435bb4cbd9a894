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
