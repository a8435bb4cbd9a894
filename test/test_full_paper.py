"""The `full` model reduces to the planar `paper` model for small in-plane loads when it is
configured the same way: bellows on the section axis (offset 0, so the plates add no
parallel-axis stiffness), no elongation law (the paper's bellows do not stretch), the
paper's stiffening tension p pi R^2 - rho A V^2 with its pressures and flows, no gravity,
the paper's nine elements per bellows and lumped masses."""
from __future__ import annotations

import math
from pathlib import Path
from string import Template

import numpy as np
import pytest

from bha_ros.model.build import build_model

PAPER = Path("config/paper.yaml")
PRESSURES = np.array([500.0, 600.0, 800.0, 500.0, 700.0, 900.0])  # Pa, the paper's Table 1

FULL_AS_PAPER = Template("""
model: full
bellows:
  length: {value: [0.1014, 0.1014], unit: m, source: paper}
  offset: {value: [0.0, 0.0], unit: m, source: "as the paper: bellows on the axis"}
  tied_by_rings: false
  youngs_modulus: {value: 155000.0, unit: Pa, source: paper}
  mean_radius: {value: 0.0341, unit: m, source: paper}
  wall_thickness: {value: 0.0007, unit: m, source: paper}
  poisson_ratio: {value: 0.4, unit: "1", source: test}
  mass_per_length: {value: 1.643, unit: kg/m, source: paper}
  axial_stiffness: {value: 1000000.0, unit: N/m, source: "as the paper: axially rigid"}
  effective_area: {value: 0.0, unit: m^2, source: "as the paper: pressure does not lengthen"}
  stiffening_area: {value: $area, unit: m^2, source: "paper: p pi R^2"}
  flow_area: {value: 0.00365308, unit: m^2, source: "as config/paper.yaml"}
  air_density: {value: 1.225, unit: kg/m^3, source: paper}
  flow_velocity: {value: [6.0, 6.4, 6.8, 6.0, 7.0, 7.4], unit: m/s, source: paper}
plates:
  mass: {value: [0.0, 0.0], unit: kg, source: "paper: none"}
  radius: {value: 0.0, unit: m, source: "paper: none"}
end_effector:
  rotation:
    angle_at_zero_pressure: {value: 0.0, unit: rad, source: "paper: none"}
    angle_at_max_pressure: {value: 1.0, unit: rad, source: "paper: none"}
    time_constant: {value: 1.0, unit: s, source: "paper: none"}
    mass: {value: 0.0, unit: kg, source: "paper: none"}
    com: {value: [0.0, 0.0, 0.0], unit: m, source: "paper: none"}
    gyration_radius: {value: 0.0, unit: m, source: "paper: none"}
  gripper:
    opening_at_zero_pressure: {value: 0.08, unit: m, source: "paper: none"}
    opening_at_max_pressure: {value: 0.0, unit: m, source: "paper: none"}
    close_time_constant: {value: 1.0, unit: s, source: "paper: none"}
    open_time_constant: {value: 1.0, unit: s, source: "paper: none"}
    centre: {value: [0.0, 0.0, 0.0], unit: m, source: "paper: none"}
    mass: {value: 0.0, unit: kg, source: "paper: none"}
    com: {value: [0.0, 0.0, 0.0], unit: m, source: "paper: none"}
    gyration_radius: {value: 0.0, unit: m, source: "paper: none"}
base:
  rotation_vector: {value: [0.0, 0.0, 0.0], unit: rad, source: test}
gravity: {value: 9.81, unit: m/s^2, source: "switched off in the test"}
damping:
  mass_coefficient: {value: 0.0, unit: 1/s, source: "paper: none"}
  stiffness_coefficient: {value: 0.0, unit: s, source: "paper: none"}
numerics:
  elements_per_bellows: 9
  mass_matrix: lumped
  time_step: {value: 0.001, unit: s, source: test}
  hht_alpha: {value: 0.0, unit: "1", source: test}
pressure_max: {value: 150000.0, unit: Pa, source: hardware}
""").substitute(area=repr(math.pi * 0.0341**2))


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("paper_like")
    full_path = folder / "full.yaml"
    full_path.write_text(FULL_AS_PAPER)
    # the paper scenario's plate forces are always on; take them off to load only the tip
    text = PAPER.read_text()
    start = text.index("plate_forces:")
    end = text.index("\n", text.index("source:", start))
    paper_path = folder / "paper.yaml"
    paper_path.write_text(text[:start] + 'plate_forces: {value: [0.0, 0.0], unit: N, source: "test: off"}'
                          + text[end:])
    return build_model(full_path, gravity=False), build_model(paper_path)


def test_static_tip_deflection_matches_the_paper_model(models):
    full, paper = models
    force = np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])  # small, in the paper's x-z plane
    ref = paper.static(PRESSURES, force).tip_position_m[0] - paper.static(PRESSURES).tip_position_m[0]
    tip = full.static(PRESSURES, force).tip_position_m[0] - full.static(PRESSURES).tip_position_m[0]
    assert ref > 0
    assert tip == pytest.approx(ref, rel=0.02)


def test_in_plane_frequencies_match_the_paper_model(models):
    full, paper = models
    full.static(PRESSURES)
    k = full._eq_stiffness()
    m = full.structure.mass_matrix(full._eq.x, full._eq.q)
    # straight equilibrium: in-plane bending (x and rotation about y) decouples exactly
    sub = np.concatenate([[6 * j, 6 * j + 4] for j in range(full.structure.ndof // 6)])
    ks, ms = 0.5 * (k + k.T)[np.ix_(sub, sub)], m[np.ix_(sub, sub)]
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(ms, ks)).real)
    freqs = np.sqrt(lam[:3]) / (2 * math.pi)
    ref = paper.modes(3, PRESSURES)
    assert np.allclose(freqs, ref, rtol=0.02)
