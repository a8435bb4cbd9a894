"""Generated docs stay true: the sensitivity table is what its script computes today, and
the paper-vs-seed figure's script reproduces the periods docs/validation.md quotes."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_sensitivity_table_is_current():
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "sensitivity_table.py"), "--check"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr


def test_paper_vs_seed_figure_periods(tmp_path):
    out = tmp_path / "paper_vs_seed.png"
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "figure_paper_vs_seed.py"), "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 20_000
    data = json.loads(run.stdout)
    configured, third = data["period_from_f1_s"]["configured"], data["period_from_f1_s"]["axial_third"]
    assert configured == pytest.approx(0.4493, abs=5e-4)
    # Every axial force divided by 3 gives the seed's reported cycle.
    assert third == pytest.approx(data["seed_reported_period_s"], rel=0.01)
    # Over the seed's 1 s the measured period is within 1 % of 1/f1 (about two cycles only).
    for reading in ("configured", "axial_third"):
        assert data["dominant_period_over_1s_s"][reading] == pytest.approx(
            data["period_from_f1_s"][reading], rel=0.01)
