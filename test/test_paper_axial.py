"""The axial (geometric-stiffness) term of the paper model on single beams with known answers.

Each case is one bellows-like beam (Table 1 EI, mass, length; 9 elements) built with the
low-level assembly, so only the boundary conditions and the axial force differ. A first
frequency that vanishes marks buckling (compression) or, for a pipe with flow, divergence.
"""
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from bha_ros.model.build import build_model
from bha_ros.model.modal import eigenvalues_rad2_s2
from bha_ros.model.paper import axial_force_n
from bha_ros.model.planar import BeamSpec, PlanarStructure

CONFIG = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"
ELEMENTS = 9
BOUNDARIES = {
    "clamped-free": [(0, "w"), (0, "theta")],
    "clamped-clamped": [(0, "w"), (0, "theta"), (1, "w"), (1, "theta")],
    "pinned-pinned": [(0, "w"), (1, "w")],
}


@pytest.fixture(scope="module")
def params():
    return build_model(CONFIG).params


def beam(params, boundary, mass="lumped"):
    spec = BeamSpec(0, 1, ELEMENTS, params.bending_stiffness_nm2, params.mass_per_length_kg_m)
    return PlanarStructure([0.0, params.bellows_length_m], [spec], BOUNDARIES[boundary], mass)


def lowest_eigenvalue(structure, axial_force):
    return eigenvalues_rad2_s2(structure.stiffness([axial_force]), structure.mass, 1)[0]


def critical_compression(structure, bracket):
    """Compressive force (N, > 0) at which omega_1^2 crosses zero."""
    return -scipy.optimize.brentq(lambda n: lowest_eigenvalue(structure, n), -bracket[1], -bracket[0], xtol=1e-12)


@pytest.mark.parametrize("boundary, factor", [("clamped-free", 0.25), ("clamped-clamped", 4.0),
                                              ("pinned-pinned", 1.0)])
def test_compression_that_kills_the_first_frequency_is_euler_buckling(params, boundary, factor):
    euler = factor * math.pi**2 * params.bending_stiffness_nm2 / params.bellows_length_m**2
    found = critical_compression(beam(params, boundary), (0.5 * euler, 1.5 * euler))
    assert found == pytest.approx(euler, rel=0.01)


def test_tension_raises_and_compression_lowers_the_first_frequency(params):
    structure = beam(params, "clamped-free")
    values = [lowest_eigenvalue(structure, n) for n in (-0.5, 0.0, 0.5)]
    assert values[0] < values[1] < values[2]


@pytest.mark.parametrize("boundary, u_critical", [("clamped-clamped", 2 * math.pi), ("pinned-pinned", math.pi)])
def test_flow_induced_divergence_at_paidoussis_u(params, boundary, u_critical):
    # u = V L sqrt(rho_f A_f / EI); the flow enters only through N = -rho_f A_f V^2.
    structure = beam(params, boundary)

    def omega2(velocity):
        n = axial_force_n(0.0, velocity, params.mean_radius_m, params.fluid_density_kg_m3, params.flow_area_m2)
        return lowest_eigenvalue(structure, float(n))

    velocity = scipy.optimize.brentq(omega2, 1.0, 1000.0, xtol=1e-10)
    u = velocity * params.bellows_length_m * math.sqrt(
        params.fluid_density_kg_m3 * params.flow_area_m2 / params.bending_stiffness_nm2)
    assert u == pytest.approx(u_critical, rel=0.01)


def test_pressure_tension_follows_the_papers_sign(params):
    # p pi R^2 stiffens, rho_f A_f V^2 softens.
    n = axial_force_n(np.array([600.0, 0.0]), np.array([0.0, 6.0]), params.mean_radius_m,
                      params.fluid_density_kg_m3, params.flow_area_m2)
    assert n[0] == pytest.approx(600.0 * math.pi * params.mean_radius_m**2, rel=1e-12)
    assert n[1] == pytest.approx(-params.fluid_density_kg_m3 * params.flow_area_m2 * 36.0, rel=1e-12)


@pytest.mark.parametrize("mass, modes", [("consistent", 3), ("lumped", 1)])
def test_pinned_pinned_string_beam_frequencies(params, mass, modes):
    # omega_n^2 = (n pi / L)^4 EI / m + (n pi / L)^2 N / m for a taut pinned-pinned beam.
    tension = 2.0
    structure = beam(params, "pinned-pinned", mass)
    omega2 = eigenvalues_rad2_s2(structure.stiffness([tension]), structure.mass, modes)
    k = np.arange(1, modes + 1) * math.pi / params.bellows_length_m
    mu = params.mass_per_length_kg_m
    expected = k**4 * params.bending_stiffness_nm2 / mu + k**2 * tension / mu
    np.testing.assert_allclose(np.sqrt(omega2), np.sqrt(expected), rtol=0.01)
