"""Large deflection and dynamics of one clamped rod built from the `full` model's elements,
against exact references: the circle of an end moment (kappa = M / EI) up to a full roll-up,
the elastica under a large tip force (boundary-value problem solved by scipy), the
Euler-Bernoulli cantilever frequency and its step response.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp
from scipy.optimize import brentq

from bha_ros.model.full.rod import ClampedRod, RodSpec

# beta_1 L of the clamped-free beam, the root of cos(x) cosh(x) = -1 (1.87510...)
BETA1 = brentq(lambda x: math.cos(x) * math.cosh(x) + 1.0, 1.5, 2.5, xtol=1e-14)
# The arm's equivalent rod (docs/validation.md, reference problems): 3 EI, 3 m, length 2 L of one bellows.
EI = 3 * 155000.0 * math.pi * 0.0341**3 * 0.0007
MASS = 3 * 1.643
LENGTH = 2 * 0.1014


@pytest.mark.parametrize("turns", [0.25, 0.5, 0.75, 1.0])
def test_end_moment_rolls_the_rod_into_the_exact_circle(turns):
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=24))
    moment = 2 * math.pi * turns * EI / LENGTH  # M = kappa EI with kappa L = 2 pi turns
    nodes = rod.static(np.array([0.0, 0.0, 0.0, 0.0, moment, 0.0]), load_steps=int(8 * turns))
    radius = EI / moment
    centre = np.array([radius, 0.0, 0.0])  # +My bends the rod towards +x
    dist = np.linalg.norm(nodes - centre, axis=1)
    assert np.abs(dist - radius).max() < 0.01 * radius
    angle = 2 * math.pi * turns
    tip = np.array([radius * (1 - math.cos(angle)), 0.0, radius * math.sin(angle)])
    assert np.linalg.norm(nodes[-1] - tip) < 0.01 * LENGTH
    assert np.abs(nodes[:, 1]).max() < 1e-9  # stays in its plane


def _elastica_tip(force: float) -> tuple[float, float]:
    """Tip (x, z) of the inextensible cantilever under a dead tip force along x:
    EI theta'' = -F cos(theta), theta(0) = 0, theta'(L) = 0, x' = sin(theta), z' = cos(theta)."""
    def rhs(s, y):
        return np.vstack([y[1], -force / EI * np.cos(y[0]), np.sin(y[0]), np.cos(y[0])])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    s = np.linspace(0.0, LENGTH, 200)
    guess = np.vstack([0.5 * s / LENGTH, np.zeros_like(s), 0.1 * s, s])
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=100000)
    assert sol.success
    return float(sol.sol(LENGTH)[2]), float(sol.sol(LENGTH)[3])


@pytest.mark.parametrize("load", [0.5, 3.0])  # F L^2 / EI: moderate and large (about 60 deg)
def test_tip_force_matches_the_elastica(load):
    force = load * EI / LENGTH**2
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=12))
    tip = rod.static(np.array([force, 0.0, 0.0, 0.0, 0.0, 0.0]), load_steps=2)[-1]
    x_ref, z_ref = _elastica_tip(force)
    assert abs(tip[0] - x_ref) < 0.002 * LENGTH
    assert abs(tip[2] - z_ref) < 0.002 * LENGTH


def test_small_tip_force_gives_the_linear_cantilever_deflection():
    force = 1e-3
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=4))
    tip = rod.static(np.array([force, 0.0, 0.0, 0.0, 0.0, 0.0]))[-1]
    assert tip[0] == pytest.approx(force * LENGTH**3 / (3 * EI), rel=1e-4)  # Hermite: exact


def test_first_frequency_converges_to_the_euler_bernoulli_value():
    exact = BETA1**2 / (2 * math.pi) * math.sqrt(EI / (MASS * LENGTH**4))
    errors = [abs(ClampedRod(RodSpec(LENGTH, EI, MASS, elements=n)).modes(1)[0] / exact - 1) for n in (4, 8, 16)]
    assert errors[2] < 0.005
    # lumped mass: second order in the element length (measured, not assumed)
    rates = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(1.8 < r < 2.2 for r in rates)


def test_undamped_step_response_oscillates_about_the_static_deflection_at_the_modal_period():
    force = 1e-3
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=8), hht_alpha=0.0)
    f1 = rod.modes(1)[0]
    static = force * LENGTH**3 / (3 * EI)
    rod.start_dynamics()
    dt = 1.0 / (f1 * 100)
    trace = np.array([rod.step(dt, np.array([force, 0, 0, 0, 0, 0]))[0] for _ in range(300)])
    dev = trace - static
    ups = np.flatnonzero((dev[:-1] < 0) & (dev[1:] >= 0))
    period = np.diff(ups).mean() * dt
    assert period == pytest.approx(1 / f1, rel=0.01)
    # averaged over whole periods the tip sits at the static deflection; the first peak of
    # a suddenly applied load is twice that, less what the higher modes take
    assert trace[ups[0]:ups[-1]].mean() == pytest.approx(static, rel=0.02)
    assert 1.9 * static < trace.max() < 2.0 * static


def test_consistent_mass_is_the_hermite_building_block_in_each_plane():
    from bha_ros.model import elements

    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=2, consistent_mass=True))
    m = rod.structure.mass_matrix(rod.x, rod.q)
    l = LENGTH / 2
    ref = np.zeros((6, 6))  # w, theta of nodes 0, 1, 2 (node 0 clamped)
    for e in range(2):
        ref[2 * e:2 * e + 4, 2 * e:2 * e + 4] += elements.consistent_mass(MASS, l)
    plane_x = [0, 4, 6, 10]      # x and theta_y of the two free nodes
    assert np.allclose(m[np.ix_(plane_x, plane_x)], ref[2:, 2:], rtol=1e-12, atol=1e-15)
    plane_y = [1, 3, 7, 9]       # y and -theta_x: dy/dz = -theta_x
    sign = np.diag([1.0, -1.0, 1.0, -1.0])
    assert np.allclose(sign @ m[np.ix_(plane_y, plane_y)] @ sign, ref[2:, 2:], rtol=1e-12, atol=1e-15)


def test_consistent_mass_frequencies_converge_as_h4():
    exact = BETA1**2 / (2 * math.pi) * math.sqrt(EI / (MASS * LENGTH**4))
    errors = [abs(ClampedRod(RodSpec(LENGTH, EI, MASS, elements=n, consistent_mass=True)).modes(1)[0] / exact - 1)
              for n in (2, 4, 8)]
    assert errors[1] < 1e-4
    rates = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(3.6 < r < 4.4 for r in rates)
