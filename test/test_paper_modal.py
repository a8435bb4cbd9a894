"""Paper model, zero pressure and flow: the arm is the equivalent cantilever (3 EI, 3 m, 2 L).

Three equal bellows tied by rigid plates at zero offset bend like one beam with three times
the stiffness and mass; two sections in series double the length. Reference: the uniform
Euler-Bernoulli cantilever, f_n = (beta_n L)^2 / (2 pi) sqrt(EI / (m L^4)), with beta_n L the
roots of cos x cosh x = -1 (solved here, not copied).
"""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from bha_ros.model.build import build_model
from bha_ros.model.paper import PaperModel

CONFIG = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


@pytest.fixture(scope="module")
def unloaded():
    """Table 1 parameters with every pressure and flow velocity at zero."""
    return build_model(CONFIG, pressure_pa=0.0, flow_velocity_m_s=0.0).params


def cantilever_hz(params, count=3):
    roots = [scipy.optimize.brentq(lambda x: math.cos(x) * math.cosh(x) + 1.0, a, b)
             for a, b in [(1.0, 3.0), (4.0, 5.5), (7.0, 8.5)][:count]]
    ei = 3 * params.bending_stiffness_nm2
    mu = 3 * params.mass_per_length_kg_m
    length = 2 * params.bellows_length_m
    return np.array([r**2 / (2 * math.pi) * math.sqrt(ei / (mu * length**4)) for r in roots])


def relative_errors(params, elements, mass):
    model = PaperModel(dataclasses.replace(params, elements_per_bellows=elements, mass_matrix=mass))
    return np.abs(model.modes(3) / cantilever_hz(params) - 1.0)


def test_consistent_mass_matches_cantilever_within_0_05_percent(unloaded):
    assert np.all(relative_errors(unloaded, 9, "consistent") < 5e-4)


def test_lumped_mass_matches_cantilever_within_paper_tolerances(unloaded):
    err = relative_errors(unloaded, 9, "lumped")
    assert err[0] < 0.005
    assert err[1] < 0.01
    assert err[2] < 0.02


def test_lumped_mass_converges_at_second_order(unloaded):
    counts = np.array([2, 4, 8, 16])
    err = np.array([relative_errors(unloaded, n, "lumped")[0] for n in counts])
    slope = -np.polyfit(np.log(counts), np.log(err), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.15)


def test_consistent_mass_converges_at_fourth_order(unloaded):
    # Beyond 8 elements per bellows the f1 error (~1e-7) meets the eigensolver's round-off.
    counts = np.array([1, 2, 4, 8])
    err = np.array([relative_errors(unloaded, n, "consistent")[0] for n in counts])
    slope = -np.polyfit(np.log(counts), np.log(err), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.2)


def test_relative_bellows_modes_are_those_of_a_clamped_clamped_bellows(unloaded):
    # Above the three arm modes, bellows move against each other between base and plate
    # (plates still): each is then a clamped-clamped beam of length L (beta L = 4.73004).
    model = PaperModel(dataclasses.replace(unloaded, mass_matrix="consistent"))
    beta_l = scipy.optimize.brentq(lambda x: math.cos(x) * math.cosh(x) - 1.0, 4.0, 5.0)
    f_cc = beta_l**2 / (2 * math.pi) * math.sqrt(
        unloaded.bending_stiffness_nm2 / (unloaded.mass_per_length_kg_m * unloaded.bellows_length_m**4))
    # Two independent differences between three bellows, in each of two sections.
    np.testing.assert_allclose(model.modes(7)[3:], f_cc, rtol=1e-4)
