"""The string-pot calibration file: read by the simulator's pot model and the estimator,
written by `bha calibrate-pots`; and the foil pot's (`load_foil_pot_calibration`). Format
(every value with unit and source)::

    adc:
      full_scale: {value: 5.0, unit: V, source: ...}
      max_counts: 1023
    pots:
      s1_b1:
        rest_length: {value: 0.1014, unit: m, source: ...}
        rest_volts: {value: 0.626, unit: V, source: ...}
        gain: {value: 0.3289, unit: m/V, source: ...}
      ...   (all six bellows s1_b1 .. s2_b3)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from bha_ros.config_file import Section
from bha_ros.names import BELLOWS_NAMES
from bha_ros.sensors.foil_pot import FoilPotCalibration
from bha_ros.sensors.string_pots import PotCalibration


def load_pot_calibration(path: str | Path) -> PotCalibration:
    """Read a calibration file.

    Raises:
        ConfigError: missing file, missing or unknown key, or a value out of range (names it).
    """
    root = Section.from_file(path)
    adc = root.section("adc")
    full_scale = adc.quantity("full_scale", "V", minimum=0.0, exclusive_minimum=True)
    max_counts = adc.integer("max_counts", minimum=1)
    adc.finish()
    pots = root.section("pots")
    rest, volts, gain = [], [], []
    for name in BELLOWS_NAMES:
        pot = pots.section(name)
        rest.append(pot.quantity("rest_length", "m", minimum=0.0, exclusive_minimum=True))
        volts.append(pot.quantity("rest_volts", "V", minimum=0.0, maximum=full_scale))
        gain.append(pot.quantity("gain", "m/V", minimum=0.0, exclusive_minimum=True))
        pot.finish()
    pots.finish()
    root.finish()
    return PotCalibration(BELLOWS_NAMES, np.array(rest), np.array(volts), np.array(gain), full_scale, max_counts)


def load_foil_pot_calibration(path: str | Path) -> FoilPotCalibration:
    """Read a foil-pot calibration file (config/foil_pot.yaml: `adc` as above, `foil_pot` with
    closed_volts V, open_volts V, open_opening m).

    Raises:
        ConfigError: missing file, missing or unknown key, or a value out of range (names it).
    """
    root = Section.from_file(path)
    adc = root.section("adc")
    full_scale = adc.quantity("full_scale", "V", minimum=0.0, exclusive_minimum=True)
    max_counts = adc.integer("max_counts", minimum=1)
    adc.finish()
    pot = root.section("foil_pot")
    closed = pot.quantity("closed_volts", "V", minimum=0.0, maximum=full_scale)
    opened = pot.quantity("open_volts", "V", minimum=0.0, maximum=full_scale)
    opening = pot.quantity("open_opening", "m", minimum=0.0, exclusive_minimum=True)
    pot.finish()
    root.finish()
    try:
        return FoilPotCalibration(closed, opened, opening, full_scale, max_counts)
    except ValueError as exc:
        raise pot.error(None, str(exc)) from None


def write_pot_calibration(path: str | Path, calibration: PotCalibration, sources: dict[str, str],
                          header: str) -> Path:
    """Write `calibration` in the format above; `sources` gives the source text of
    rest_length, rest_volts and gain (same for every pot); `header` becomes the comment."""
    pots = {}
    for i, name in enumerate(calibration.names):
        pots[name] = {
            "rest_length": {"value": round(float(calibration.rest_length_m[i]), 6), "unit": "m",
                            "source": sources["rest_length"]},
            "rest_volts": {"value": round(float(calibration.rest_volts[i]), 6), "unit": "V",
                           "source": sources["rest_volts"]},
            "gain": {"value": round(float(calibration.gain_m_per_v[i]), 6), "unit": "m/V",
                     "source": sources["gain"]},
        }
    data = {"adc": {"full_scale": {"value": calibration.adc_full_scale_v, "unit": "V",
                                   "source": "10-bit ADC on a 5 V reference (hardware description)"},
                    "max_counts": calibration.adc_max_counts},
            "pots": pots}
    out = Path(path)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    out.write_text(comment + yaml.safe_dump(data, sort_keys=False))
    return out
