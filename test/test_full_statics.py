"""Statics of the `full` model against analytic references (issue 3, validation 1-3, 5).

Pressure alone, no gravity: constant-curvature arcs matching the Webster & Jones formulas;
small pressure differences: kappa = M_p / ((3 EI + 1.5 EA r^2)(1 + mean eps_a)) (derived in
docs/model.md); equal pressures: pure, symmetric elongation; a pattern rotated by one
bellows rotates the tip by 120 deg. The implicit tip Jacobian against finite differences of
the static solution.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.full.kinematics import arc_from_lengths
from bha_ros.model.full.topology import bellows_angles_rad

CONFIG = "config/arm.yaml"
BAR = 1e5


@pytest.fixture(scope="module")
def arm():
    return build_model(CONFIG, gravity=False)


def _angle_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


# Triples across the whole 0-1.5 bar box (one bellows, two, all three, extremes).
TRIPLES = [(1.5, 0.0, 0.0), (1.0, 0.5, 0.0), (0.3, 1.2, 0.7), (1.5, 1.5, 0.0), (1.5, 0.75, 0.0),
           (0.2, 0.1, 0.0), (0.0, 0.0, 1.5), (1.4, 0.1, 0.9)]


@pytest.mark.parametrize("triple", TRIPLES)
def test_pressure_alone_gives_constant_curvature_arcs_matching_webster_jones(arm, triple):
    # section 2 gets the triple rotated, so both sections bend, in different planes
    p = np.array(list(triple) + [triple[1], triple[2], triple[0]]) * BAR
    snap = arm.static(p)
    arcs = arm.section_arcs(snap)
    for s in range(2):
        fit = arcs[s]
        kin = arc_from_lengths(snap.bellows_lengths_m[3 * s:3 * s + 3], arm.params.bellows_offset_m[s])
        assert fit.max_deviation_m < 0.01 * fit.length_m, f"section {s + 1} is not an arc"
        assert fit.length_m == pytest.approx(kin.length_m, rel=0.02)
        assert fit.curvature_1_m == pytest.approx(kin.curvature_1_m, rel=0.02, abs=1e-6)
        if kin.curvature_1_m > 0.05:  # the plane is undefined for a straight section
            assert _angle_diff(fit.plane_rad, kin.plane_rad) < 0.02 * 2 * math.pi


@pytest.mark.parametrize("base_bar, delta_bar", [(0.0, (0.02, 0.0, 0.0)), (0.5, (0.03, -0.01, 0.0)),
                                                 (1.0, (0.0, 0.02, 0.01))])
def test_small_pressure_difference_curvature_is_moment_over_section_stiffness(arm, base_bar, delta_bar):
    prm = arm.params
    p3 = base_bar + np.array(delta_bar)
    snap = arm.static(np.concatenate([p3, np.zeros(3)]) * BAR)
    fit = arm.section_arcs(snap)[0]
    r, a_eff = prm.bellows_offset_m[0], prm.effective_area_m2
    g = bellows_angles_rad()
    pa = p3 * BAR
    moment = a_eff * r * math.hypot(pa @ np.cos(g), pa @ np.sin(g))  # |sum p_i A r e_i|
    ea = prm.axial_stiffness_n_m * prm.section_lengths_m[0]
    mean_strain = (pa * a_eff / ea).mean()
    expected = moment / ((3 * prm.bending_stiffness_nm2 + 1.5 * ea * r**2) * (1 + mean_strain))
    assert fit.curvature_1_m == pytest.approx(expected, rel=0.02)
    # plane: towards the side opposite the strongest push
    expected_plane = math.atan2(-(pa @ np.sin(g)), -(pa @ np.cos(g)))
    assert _angle_diff(fit.plane_rad, expected_plane) < 0.02


@pytest.mark.parametrize("bar", [0.3, 1.0, 1.5])
def test_equal_pressures_only_lengthen_and_stay_symmetric(bar):
    arm = build_model(CONFIG, gravity=False)  # fresh: no tangent left over from a bent pose
    prm = arm.params
    snap = arm.static(np.full(6, bar * BAR))
    length0 = prm.section_lengths_m[0]
    expected = length0 + bar * BAR * prm.effective_area_m2 / prm.axial_stiffness_n_m  # p A / k
    assert np.allclose(snap.bellows_lengths_m, expected, rtol=1e-9, atol=0)
    assert np.abs(snap.tip_position_m[:2]).max() < 1e-9
    assert snap.tip_position_m[2] == pytest.approx(2 * expected, rel=1e-9)
    assert np.allclose(snap.tip_quaternion, [0, 0, 0, 1], atol=1e-9)
    for nodes in snap.node_positions_m:  # every bellows stays straight and parallel to z
        assert np.ptp(nodes[:, 0]) < 1e-9 and np.ptp(nodes[:, 1]) < 1e-9


@pytest.mark.parametrize("pattern", [(1.2, 0.3, 0.0, 0.0, 0.9, 0.4), (0.5, 0.0, 1.5, 1.0, 1.0, 0.0)])
def test_rotating_the_pressure_pattern_by_one_bellows_rotates_the_tip_by_120_degrees(arm, pattern):
    p = np.array(pattern) * BAR
    shifted = np.concatenate([np.roll(p[:3], 1), np.roll(p[3:], 1)])  # bellows i+1 gets p_i
    tip = arm.static(p).tip_position_m
    tip_rot = arm.static(shifted).tip_position_m
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    expected = np.array([c * tip[0] - s * tip[1], s * tip[0] + c * tip[1], tip[2]])
    assert np.abs(tip_rot - expected).max() < 1e-7
    assert np.hypot(*tip[:2]) > 0.01  # the case does bend


def test_tip_jacobian_matches_finite_differences_of_the_equilibrium():
    model = build_model(CONFIG)  # with gravity: the Jacobian the controller will use
    p = np.array([0.8, 0.2, 0.1, 0.3, 0.1, 0.6]) * BAR
    jac = model.tip_jacobian(p)
    assert jac.shape == (3, 6)
    h = 200.0  # Pa: central differences, truncation error ~ (h / p)^2
    for j in range(6):
        dp = np.zeros(6)
        dp[j] = h
        fd = (model.static(p + dp).tip_position_m - model.static(p - dp).tip_position_m) / (2 * h)
        assert np.abs(jac[:, j] - fd).max() < 1e-3 * np.abs(jac).max()


def test_warm_started_statics_need_few_newton_iterations():
    model = build_model(CONFIG)
    p = np.array([0.8, 0.2, 0.0, 0.3, 0.0, 0.6]) * BAR
    model.static(p)
    snap = model.static(p + np.array([500.0, 0, 0, 0, 0, -500.0]))  # a controller's next request
    assert snap.extra["newton_iterations"] <= 6
    assert snap.extra["stable"] is True


@pytest.mark.parametrize("bad, message", [
    ([0.0] * 5, "6 values"),
    ([0.0, 0.0, -1.0, 0.0, 0.0, 0.0], "s1_b3"),
    ([0.0, 0.0, 0.0, 0.0, 0.0, 150001.0], "s2_b3"),
    ([0.0, float("nan"), 0.0, 0.0, 0.0, 0.0], "s1_b2"),
])
def test_pressures_outside_the_hardware_range_are_refused(arm, bad, message):
    with pytest.raises(BhaError, match=message):
        arm.static(np.array(bad))


def test_tip_force_bends_the_arm_towards_it():
    model = build_model(CONFIG, gravity=False)
    snap = model.static(np.zeros(6), np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0]))
    # small load: linear response of the two sections of stiffness EI_tot in series
    prm = model.params
    ei = (3 * prm.bending_stiffness_nm2
          + 1.5 * prm.axial_stiffness_n_m * prm.section_lengths_m[0] * prm.bellows_offset_m[0] ** 2)
    length = sum(prm.section_lengths_m)
    bending = 0.3 * length**3 / (3 * ei)
    assert snap.tip_position_m[1] > bending  # bending plus the bellows' shear between rings
    assert snap.tip_position_m[1] < 3 * bending
    assert abs(snap.tip_position_m[0]) < 1e-9
