"""The foil pot (pure): calibration law against hand figures, the counts round trip, the
two-reading calibration, the config file and its errors, and the sensor's noise and clipping."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.config_file import ConfigError
from bha_ros.sensors.calibration_file import load_foil_pot_calibration
from bha_ros.sensors.foil_pot import FoilPot, FoilPotCalibration, FoilPotSpec, calibrate_foil_pot
from bha_ros.share import share_config


def test_law_against_hand_figures():
    cal = FoilPotCalibration(closed_volts=1.0, open_volts=3.0, open_opening_m=0.04)
    # 2 V over 4 cm: 0.02 m/V; 2.0 V is half-way, 0.02 m.
    assert cal.metres_per_volt == pytest.approx(0.02)
    counts_at_2v = 2.0 * 1023 / 5.0
    assert cal.opening_m(counts_at_2v) == pytest.approx(0.02)
    assert cal.counts(0.0) == pytest.approx(1.0 * 1023 / 5.0)


def test_falling_voltage_calibration_works_too():
    cal = FoilPotCalibration(closed_volts=3.5, open_volts=1.5, open_opening_m=0.05)
    assert cal.metres_per_volt < 0
    assert cal.opening_m(cal.counts(0.03)) == pytest.approx(0.03)


@pytest.mark.parametrize("opening", [0.0, 0.013, 0.03, 0.06])
def test_round_trip_within_half_a_count_without_noise(opening):
    cal = load_foil_pot_calibration(share_config("foil_pot.yaml"))
    pot = FoilPot(cal, FoilPotSpec(noise_counts=0.0))
    counts = pot.read(opening)
    metres_per_count = abs(cal.metres_per_volt) * cal.volts_per_count
    assert isinstance(counts, int)
    assert abs(cal.opening_m(counts) - opening) <= 0.5 * metres_per_count + 1e-12


def test_two_reading_calibration_recovers_the_sensor_it_was_taken_on():
    truth = FoilPotCalibration(closed_volts=0.9, open_volts=2.7, open_opening_m=0.055)
    pot = FoilPot(truth, FoilPotSpec(noise_counts=0.5), seed=3)
    closed = np.mean([pot.read(0.0) for _ in range(400)])
    opened = np.mean([pot.read(0.055) for _ in range(400)])
    cal = calibrate_foil_pot(closed, opened, 0.055)
    for opening in (0.01, 0.03, 0.05):
        assert cal.opening_m(truth.counts(opening)) == pytest.approx(opening, abs=2e-4)


@pytest.mark.parametrize("closed, opened, opening, match", [
    (100, 105, 0.05, "20 counts apart"),
    (-1, 500, 0.05, "closed_counts = -1"),
    (100, 2000, 0.05, "open_counts = 2000"),
    (100, 500, 0.0, "open_opening = 0.0"),
])
def test_bad_calibration_readings_are_refused_by_name(closed, opened, opening, match):
    with pytest.raises(ValueError, match=match):
        calibrate_foil_pot(closed, opened, opening)


def test_noise_is_unbiased_and_readings_clip_at_the_adc_ends():
    cal = FoilPotCalibration(closed_volts=1.0, open_volts=3.0, open_opening_m=0.04)
    pot = FoilPot(cal, FoilPotSpec(noise_counts=2.0), seed=1)
    readings = np.array([pot.read(0.02) for _ in range(2000)])
    assert abs(readings.mean() - cal.counts(0.02)) < 0.2
    assert 1.5 < readings.std() < 2.5
    assert pot.read(1.0) == 1023 and pot.read(-1.0) == 0


def test_sensor_reports_at_its_rate():
    pot = FoilPot(FoilPotCalibration(1.0, 3.0, 0.04), FoilPotSpec(rate_hz=20.0, noise_counts=0.0))
    reports = [pot.offer(k * 0.01, 0.02) for k in range(100)]   # 1 s at 100 Hz
    assert sum(r is not None for r in reports) == 20


def test_config_file_errors_name_the_key(tmp_path):
    text = share_config("foil_pot.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("open_volts: {value: 3.2", "open_volts: {value: 7.2"))
    with pytest.raises(ConfigError, match=r"foil_pot.open_volts.value: 7.2 not allowed"):
        load_foil_pot_calibration(bad)
    bad.write_text(text.replace("open_volts: {value: 3.2", "open_volts: {value: 1.21"))
    with pytest.raises(ConfigError, match=r"foil_pot: .*20 counts apart"):
        load_foil_pot_calibration(bad)
