"""The seed paper's Table 1 scenario as configured in config/paper.yaml."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from bha_ros.analysis.signal import dominant_period_s
from bha_ros.model.build import build_model
from bha_ros.model.paper import PaperModel

CONFIG = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


@pytest.fixture(scope="module")
def params():
    return build_model(CONFIG).params


def test_config_holds_table_1(params):
    # Behl et al. 2012, Table 1, typed in from the paper.
    assert params.youngs_modulus_pa == 155000.0
    assert params.mean_radius_m == 0.0341
    assert params.mass_per_length_kg_m == 1.643
    assert params.bellows_length_m == 0.1014
    assert params.fluid_density_kg_m3 == 1.225
    np.testing.assert_array_equal(params.pressures_pa, [500, 600, 800, 500, 700, 900])
    np.testing.assert_array_equal(params.flow_velocities_m_s, [6.0, 6.4, 6.8, 6.0, 7.0, 7.4])
    np.testing.assert_array_equal(params.plate_forces_n, [4.0, -4.0])
    assert params.elements_per_bellows == 9
    assert params.mass_matrix == "lumped"


def test_assumed_values_follow_from_table_1(params):
    radius, wall = 0.0341, 0.0007
    assert params.second_moment_m4 == pytest.approx(math.pi * radius**3 * wall, rel=1e-5)
    assert params.flow_area_m2 == pytest.approx(math.pi * radius**2, rel=1e-5)


def test_every_value_names_its_source_and_assumptions_say_so():
    raw = yaml.safe_load(CONFIG.read_text())
    entries = {**raw["bellows"], **raw["time_integration"],
               **{k: raw[k] for k in ("fluid_density", "pressures", "flow_velocities", "plate_forces")}}
    for key, entry in entries.items():
        assert entry["source"].strip(), key
    for key in ("second_moment_of_area", "flow_area"):
        assert raw["bellows"][key]["source"].startswith("assumed:")


def test_frequencies_rise_with_pressure(params):
    # Uniform pressures with the configured flow velocities.
    freqs = []
    for pressure in (250.0, 500.0, 1000.0, 2000.0):
        model = PaperModel(dataclasses.replace(params, pressures_pa=np.full(6, pressure)))
        freqs.append(model.modes(3))
    freqs = np.array(freqs)
    assert np.all(np.diff(freqs, axis=0) > 0)


def test_table_1_tip_response_period_is_that_of_the_first_mode(params):
    # The 1 s step response of Fig. 4: the plate forces switched on at rest.
    model = PaperModel(params)
    f1 = model.modes(1)[0]
    trace = model.run_constant(1000)
    period = dominant_period_s(trace.time_s, trace.tip_position_m[:, 0])
    assert period == pytest.approx(1.0 / f1, rel=0.01)
