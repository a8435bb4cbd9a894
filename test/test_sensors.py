"""Sensor models: the terminal's pressure read-back and the string pots' ADC counts."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.config_file import ConfigError
from bha_ros.sensors.calibration_file import load_pot_calibration, write_pot_calibration
from bha_ros.sensors.pressure_readback import PressureReadback, PressureReadbackSpec
from bha_ros.sensors.sampling import DelayedSampler
from bha_ros.sensors.string_pots import PotCalibration, PotSensorSpec, StringPots

CAL = "config/string_pots.yaml"


def test_sampler_reports_at_its_rate_the_value_delay_old():
    s = DelayedSampler(rate_hz=20.0, delay_s=0.03)
    reports = []
    for k in range(101):  # 1 s at 100 Hz; the input is its own time stamp
        t = k * 0.01
        out = s.offer(t, np.array([t]))
        if out is not None:
            reports.append((t, float(out[0])))
    assert len(reports) == 21  # t = 0, 0.05, ..., 1.0
    assert np.allclose(np.diff([t for t, _ in reports]), 0.05)
    for t, v in reports[1:]:
        assert v == pytest.approx(t - 0.03, abs=1e-9)


def test_readback_is_whole_mbar_noisy_and_unbiased():
    rb = PressureReadback(PressureReadbackSpec(rate_hz=20.0, noise_mbar=2.0, delay_s=0.0), seed=1)
    true = np.full(6, 123456.0)  # 1234.56 mbar
    reads = np.array([rb.quantise(true) for _ in range(4000)])
    assert np.allclose(reads / 100.0, np.round(reads / 100.0))  # integer mbar
    assert reads.mean() == pytest.approx(123456.0, abs=15.0)  # 0.15 mbar: noise averages out
    assert reads.std() / 100.0 == pytest.approx(np.sqrt(2.0**2 + 1 / 12), rel=0.1)
    quiet = PressureReadback(PressureReadbackSpec(noise_mbar=0.0), seed=1)
    assert quiet.quantise(np.array([123456.0]))[0] == 123500.0


def test_readback_rejects_bad_figures():
    with pytest.raises(ValueError, match="rate_hz"):
        PressureReadback(PressureReadbackSpec(rate_hz=0.0))
    with pytest.raises(ValueError, match="noise_mbar"):
        PressureReadback(PressureReadbackSpec(noise_mbar=-1.0))


def test_default_calibration_is_the_published_one_about_1_6_mm_a_count():
    cal = load_pot_calibration(CAL)
    assert cal.names == ("s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3")
    assert np.allclose(cal.gain_m_per_v, 0.5 / 1.52, rtol=1e-5)
    assert np.allclose(cal.metres_per_count, 1.6e-3, rtol=0.01)
    # at rest the pots read V0
    assert np.allclose(cal.counts(cal.rest_length_m) * 5.0 / 1023, cal.rest_volts)


def test_pots_round_trip_within_half_a_count_without_noise():
    cal = load_pot_calibration(CAL)
    pots = StringPots(cal, PotSensorSpec(noise_counts=0.0))
    lengths = np.array([0.10, 0.12, 0.15, 0.11, 0.2, 0.25])
    counts = pots.read(lengths)
    assert counts.dtype.kind == "i"
    assert np.all(np.abs(cal.lengths_m(counts) - lengths) <= 0.5 * cal.metres_per_count + 1e-12)


def test_pots_saturate_at_the_ends_of_travel_only_when_asked():
    cal = PotCalibration(("a",), np.array([0.1]), np.array([0.5]), np.array([0.1]))
    far = np.array([10.0])  # beyond full scale
    assert StringPots(cal, PotSensorSpec(noise_counts=0.0, saturate=True)).read(far)[0] == 1023
    assert StringPots(cal, PotSensorSpec(noise_counts=0.0, saturate=False)).read(far)[0] > 1023
    assert StringPots(cal, PotSensorSpec(noise_counts=0.0, saturate=True)).read(np.array([0.0]))[0] == 0


def test_calibration_file_round_trip_and_errors(tmp_path):
    cal = load_pot_calibration(CAL)
    out = write_pot_calibration(tmp_path / "c.yaml", cal, {"rest_length": "r", "rest_volts": "v", "gain": "g"},
                                "test file")
    again = load_pot_calibration(out)
    assert np.allclose(again.rest_volts, cal.rest_volts) and np.allclose(again.gain_m_per_v, cal.gain_m_per_v)
    text = out.read_text().replace("unit: m/V", "unit: mm/V", 1)
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(ConfigError, match=r"pots\.s1_b1\.gain\.unit"):
        load_pot_calibration(tmp_path / "bad.yaml")
