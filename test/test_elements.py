"""Hermite beam element matrices (bha_ros/model/elements.py): invariants any beam element must keep."""
import numpy as np
import pytest

from bha_ros.model import elements

L = 0.0113  # m, about one element of a 9-element bellows
EI = 0.0135  # N m^2
MU = 1.643  # kg/m

# Rigid-body motions of one element in (w1, th1, w2, th2): translation, and rotation about node 1.
TRANSLATION = np.array([1.0, 0.0, 1.0, 0.0])
ROTATION = np.array([0.0, 1.0, L, 1.0])


@pytest.mark.parametrize("matrix", [elements.bending_stiffness(EI, L), elements.geometric_stiffness(2.5, L),
                                    elements.lumped_mass(MU, L), elements.consistent_mass(MU, L)])
def test_matrices_are_symmetric(matrix):
    np.testing.assert_allclose(matrix, matrix.T, rtol=0, atol=1e-15 * np.abs(matrix).max())


@pytest.mark.parametrize("stiffness", [elements.bending_stiffness(EI, L), elements.geometric_stiffness(1.0, L)])
def test_stiffness_has_no_energy_in_rigid_translation(stiffness):
    np.testing.assert_allclose(stiffness @ TRANSLATION, 0.0, atol=1e-12 * np.abs(stiffness).max())


def test_bending_stiffness_has_no_energy_in_rigid_rotation():
    k = elements.bending_stiffness(EI, L)
    np.testing.assert_allclose(k @ ROTATION, 0.0, atol=1e-12 * np.abs(k).max())


def test_geometric_stiffness_energy_of_rigid_rotation_is_n_theta2_l():
    # A rigid rotation theta has w' = theta along the element: energy N/2 * theta^2 * l.
    n = 3.0
    k = elements.geometric_stiffness(n, L)
    assert ROTATION @ k @ ROTATION == pytest.approx(n * L, rel=1e-12)


def test_bending_energy_of_constant_curvature_is_exact():
    # w = kappa z^2 / 2 lies in the cubic space: energy EI kappa^2 l / 2 exactly.
    kappa = 2.0
    u = np.array([0.0, 0.0, kappa * L**2 / 2, kappa * L])
    assert 0.5 * u @ elements.bending_stiffness(EI, L) @ u == pytest.approx(0.5 * EI * kappa**2 * L, rel=1e-12)


@pytest.mark.parametrize("mass", [elements.lumped_mass(MU, L), elements.consistent_mass(MU, L)])
def test_mass_of_rigid_translation_is_element_mass(mass):
    assert TRANSLATION @ mass @ TRANSLATION == pytest.approx(MU * L, rel=1e-12)


def test_consistent_mass_rotation_gives_element_second_moment():
    # A rigid rotation about node 1 moves z by theta z: kinetic term integral mu z^2 = mu l^3 / 3.
    assert ROTATION @ elements.consistent_mass(MU, L) @ ROTATION == pytest.approx(MU * L**3 / 3, rel=1e-12)


def test_lumped_mass_is_the_papers_diagonal():
    m = elements.lumped_mass(MU, L)
    np.testing.assert_allclose(np.diag(m), MU * L / 2 * np.array([1.0, L**2 / 12, 1.0, L**2 / 12]), rtol=1e-14)
    assert np.count_nonzero(m - np.diag(np.diag(m))) == 0


def test_consistent_load_resultant_and_moment():
    q = 7.0
    f = elements.consistent_load(q, L)
    assert f[0] + f[2] == pytest.approx(q * L, rel=1e-14)
    # Moment about node 1: forces times arm plus nodal moments = q l^2 / 2.
    assert f[2] * L + f[1] + f[3] == pytest.approx(q * L**2 / 2, rel=1e-14)
