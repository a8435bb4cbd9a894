"""`bha modes --pressures-bar`: natural frequencies about the equilibrium at six given
bellows pressures, for the full model (which has no configured pressures) and the paper model."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from bha_ros.cli import main as bha

ARM = "config/arm.yaml"


def _modes(capsys, config: str, *extra: str) -> dict:
    assert bha(["modes", "--config", config, "--count", "2", "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_full_model_modes_move_with_pressure_and_keep_the_symmetry(capsys, tmp_path):
    # the arm with its end effector's centre of mass on the axis (config/arm.yaml puts the
    # rotation section's 1 cm off it, which splits the pair by about 1e-4)
    text = Path(ARM).read_text()
    off_axis = "com: {value: [0.01, 0.0, 0.03]"
    assert off_axis in text
    arm = tmp_path / "arm.yaml"
    arm.write_text(text.replace(off_axis, "com: {value: [0.0, 0.0, 0.03]"))
    rest = _modes(capsys, str(arm))["frequencies_hz"]
    uniform = _modes(capsys, str(arm), "--pressures-bar", "1", "1", "1", "1", "1", "1")
    one = _modes(capsys, str(arm), "--pressures-bar", "1", "0", "0", "0", "0", "0")
    assert uniform["pressures_pa"] == [1e5] * 6
    f_uniform, f_one = uniform["frequencies_hz"], one["frequencies_hz"]
    # Equal pressures keep the arm straight and axisymmetric: the two bending modes stay a pair.
    assert f_uniform[1] == pytest.approx(f_uniform[0], rel=1e-6)
    assert rest[1] == pytest.approx(rest[0], rel=1e-6)
    assert abs(f_uniform[0] - rest[0]) > 0.1 * rest[0]  # the state about which modes are taken moved
    # One pressurised bellows bends the arm and splits the pair.
    assert abs(f_one[1] - f_one[0]) > 1e-3 * f_one[0]


def test_paper_model_takes_six_pressures_too(capsys):
    configured = _modes(capsys, "config/paper.yaml")
    given = _modes(capsys, "config/paper.yaml", "--pressures-bar", *["0.005"] * 6)
    assert given["pressures_pa"] == pytest.approx([500.0] * 6)
    assert given["frequencies_hz"][0] != pytest.approx(configured["frequencies_hz"][0], rel=1e-3)


def test_one_pressure_and_six_pressures_together_are_refused(capsys):
    code = bha(["modes", "--config", "config/paper.yaml", "--pressure-pa", "500",
                "--pressures-bar", "0", "0", "0", "0", "0", "0"])
    assert code == 2
    assert "either --pressure-pa" in capsys.readouterr().err
