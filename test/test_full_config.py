"""config/arm.yaml and the `full` model's overrides: every value read with its unit, typos
and out-of-range values refused with the file and key named, parameter scaling for
deliberately wrong models."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bha_ros.config_file import ConfigError
from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.full import FullArmModel

CONFIG = Path("config/arm.yaml")


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = CONFIG.read_text()
    assert old in text
    path = tmp_path / "arm.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_arm_config_builds_the_full_model_with_its_published_values():
    model = build_model(CONFIG)
    assert isinstance(model, FullArmModel)
    prm = model.params
    # EI = E pi R^3 t of the paper's equivalent pipe, Table 1
    assert prm.bending_stiffness_nm2 == pytest.approx(155000.0 * np.pi * 0.0341**3 * 0.0007, rel=1e-12)
    assert prm.max_pressure_pa == 150000.0
    assert model.dt_s == prm.dt_s


def test_every_value_in_the_arm_config_carries_unit_and_source():
    import yaml
    data = yaml.safe_load(CONFIG.read_text())

    def walk(node, key):
        if isinstance(node, dict) and "value" in node:
            assert set(node) == {"value", "unit", "source"}, key
            assert node["source"].strip(), key
            return 1
        if isinstance(node, dict):
            return sum(walk(v, f"{key}.{k}") for k, v in node.items())
        return 0

    assert walk(data, "") >= 25


@pytest.mark.parametrize("old, new, key", [
    ("  offset: {value: [0.040, 0.040], unit: m,", "  offsett: {value: [0.040, 0.040], unit: m,", "bellows.offset"),
    ("axial_stiffness: {value: 5500.0, unit: N/m,", "axial_stiffness: {value: 5500.0, unit: N/mm,",
     "bellows.axial_stiffness.unit"),
    ("pressure_max: {value: 150000.0,", "pressure_max: {value: -1.0,", "pressure_max.value"),
    ("  elements_per_bellows: 6", "  elements_per_bellows: 0", "numerics.elements_per_bellows"),
    ("hht_alpha: {value: -0.3,", "hht_alpha: {value: -0.5,", "numerics.hht_alpha.value"),
])
def test_bad_config_values_name_the_file_and_key(tmp_path, old, new, key):
    path = _variant(tmp_path, old, new)
    with pytest.raises(ConfigError) as info:
        build_model(path)
    assert str(path) in str(info.value) and key in str(info.value)


def test_overrides_the_cli_may_pass():
    model = build_model(CONFIG, gravity=False, elements_per_bellows=2, dt_s=0.005, mass="lumped",
                        flow_velocity_m_s=1.5)
    assert model.params.elements_per_bellows == 2 and model.dt_s == 0.005
    assert model.params.mass_matrix == "lumped" and not model.structure.consistent_mass
    assert np.all(model.gravity_base == 0.0)
    assert model.params.flow_velocity_m_s == (1.5,) * 6
    with pytest.raises(BhaError, match="lumped, consistent"):
        build_model(CONFIG, mass="diagonal")
    with pytest.raises(BhaError, match="six bellows pressures"):
        build_model(CONFIG, pressure_pa=500.0)


def test_gravity_follows_the_base_orientation(tmp_path):
    path = _variant(tmp_path, "rotation_vector: {value: [0.0, 0.0, 0.0]",
                    "rotation_vector: {value: [0.0, 1.5707963267948966, 0.0]")
    model = build_model(path)  # arm horizontal: base z along world +x, base +x world down
    g = model.gravity_base
    assert g == pytest.approx([9.81, 0.0, 0.0], abs=1e-12)
    tip = model.static(np.zeros(6)).tip_position_m
    assert tip[0] > 0.005  # sags along base +x, which is world down


def test_scaled_parameters_build_a_deliberately_wrong_model():
    base = build_model(CONFIG, gravity=False)
    wrong = FullArmModel(base.params.scaled(axial_stiffness=1.2, effective_area=0.8, bending_stiffness=1.2),
                         gravity=False)
    assert wrong.params.axial_stiffness_n_m == pytest.approx(1.2 * base.params.axial_stiffness_n_m)
    p = np.full(6, 1.0e5)
    grow = base.static(p).bellows_lengths_m[0] - base.params.section_lengths_m[0]
    grow_wrong = wrong.static(p).bellows_lengths_m[0] - base.params.section_lengths_m[0]
    assert grow_wrong == pytest.approx(grow * 0.8 / 1.2, rel=1e-9)  # p A_eff / k
    with pytest.raises(BhaError, match="cannot scale"):
        base.params.scaled(youngs=1.1)
    with pytest.raises(BhaError, match="positive"):
        base.params.scaled(mass=0.0)
