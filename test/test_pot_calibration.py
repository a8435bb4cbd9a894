"""Pot calibration maths and the `bha calibrate-pots` argument checks."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.sensors.calibration_file import load_pot_calibration
from bha_ros.sensors.pot_calibration import calibrate, mean_counts

BASE = load_pot_calibration("config/string_pots.yaml")


def test_rest_counts_and_reference_recover_a_known_calibration():
    """Readings made through a known calibration give that calibration back (within what
    averaging noisy counts allows)."""
    truth = BASE
    rng = np.random.default_rng(3)
    rest_len = np.array([0.110, 0.101, 0.104, 0.098, 0.096, 0.092])
    ref_len = rest_len + np.array([0.05, 0.08, 0.06, 0.07, 0.05, 0.09])
    read = lambda lengths: np.round(truth.counts(lengths) + rng.normal(0, 0.5, (200, 6)))  # noqa: E731
    # truth here: V0 at the given rest lengths is BASE's rest_volts shifted by the length difference
    rest = mean_counts(read(rest_len), BASE.names)
    ref = mean_counts(read(ref_len), BASE.names)
    cal = calibrate(BASE, rest, rest_len, reference_counts=ref, reference_length_m=ref_len)
    for lengths in (rest_len, ref_len, rest_len + 0.03):
        assert np.allclose(cal.lengths_m(truth.counts(lengths)), lengths, atol=5e-4)
    assert np.allclose(cal.gain_m_per_v, truth.gain_m_per_v, rtol=0.02)
    spec = calibrate(BASE, rest, rest_len, gain_m_per_v=0.5 / 1.52)
    assert np.allclose(spec.lengths_m(truth.counts(ref_len)), ref_len, atol=5e-4)


def test_calibration_refuses_what_gives_no_gain():
    rest = np.full(6, 130.0)
    with pytest.raises(BhaError, match="either the travel specification or a reference"):
        calibrate(BASE, rest, BASE.rest_length_m)
    with pytest.raises(BhaError, match="pot s1_b1: reference reading only 5.0 counts"):
        calibrate(BASE, rest, BASE.rest_length_m, reference_counts=rest + 5,
                  reference_length_m=BASE.rest_length_m + 0.01)
    with pytest.raises(BhaError, match=r"gives gain -0.04092 m/V \(must be > 0\)"):
        calibrate(BASE, rest, BASE.rest_length_m, reference_counts=rest + 50,
                  reference_length_m=BASE.rest_length_m - 0.01)
    with pytest.raises(BhaError, match="the arm is moving"):
        mean_counts(np.array([[100.0] * 6, [120.0] * 6]), BASE.names)


@pytest.mark.parametrize("args, message", [
    (["--travel-mm-per-volt", "-3"], "--travel-mm-per-volt: -3.0 not allowed: must be > 0"),
    (["--travel-mm-per-volt", "328.9", "--wait", "0"], "--wait: 0.0 not allowed: must be a number of seconds > 0"),
    (["--travel-mm-per-volt", "328.9", "--timeout", "nan"], "--timeout: nan not allowed"),
])
def test_cli_bad_input_is_one_line_and_nothing_is_written(tmp_path, args, message):
    out = tmp_path / "pots.yaml"
    run = subprocess.run([sys.executable, "-m", "bha_ros", "calibrate-pots", "--out", str(out), *args],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode != 0
    assert message in run.stderr
    assert "Traceback" not in run.stderr and not out.exists()
