"""Paper model statics against closed-form cantilever deflections, and load handling."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.interface import ArmModel
from bha_ros.model.paper import PaperModel

CONFIG = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"
ZERO = np.zeros(6)


@pytest.fixture(scope="module")
def params():
    return build_model(CONFIG).params


@pytest.fixture(scope="module")
def unloaded_arm(params):
    """No plate forces, no pressure or flow: the equivalent cantilever of 3 EI over 2 L."""
    return PaperModel(dataclasses.replace(params, plate_forces_n=np.zeros(2), pressures_pa=ZERO,
                                          flow_velocities_m_s=ZERO))


def equivalent(params):
    return 3 * params.bending_stiffness_nm2, 2 * params.bellows_length_m


def test_tip_force_deflection_matches_f_l3_over_3ei(params, unloaded_arm):
    ei, length = equivalent(params)
    force = 0.3
    tip = unloaded_arm.static(ZERO, np.array([force, 0, 0, 0, 0, 0])).tip_position_m
    assert tip[0] == pytest.approx(force * length**3 / (3 * ei), rel=0.005)
    assert tip[1] == 0.0
    assert tip[2] == pytest.approx(length, rel=1e-12)


def test_end_moment_deflection_matches_m_l2_over_2ei(params, unloaded_arm):
    ei, length = equivalent(params)
    moment = 0.02
    snap = unloaded_arm.static(ZERO, np.array([0, 0, 0, 0, moment, 0]))
    assert snap.tip_position_m[0] == pytest.approx(moment * length**2 / (2 * ei), rel=0.005)
    # Slope M L / EI, as a rotation about +y in the tip quaternion.
    qy, qw = snap.tip_quaternion[1], snap.tip_quaternion[3]
    assert math.tan(2 * math.atan2(qy, qw)) == pytest.approx(moment * length / ei, rel=0.005)


def test_configured_plate_forces_superpose_as_on_a_cantilever(params):
    # Force F at a on a cantilever: w(x >= a) = F a^2 (3x - a) / (6 EI).
    model = PaperModel(dataclasses.replace(params, pressures_pa=ZERO, flow_velocities_m_s=ZERO))
    ei, length = equivalent(params)
    f1, f2 = params.plate_forces_n
    a1 = length / 2
    expected_tip = f1 * a1**2 * (3 * length - a1) / (6 * ei) + f2 * length**3 / (3 * ei)
    expected_plate1 = f1 * a1**3 / (3 * ei) + f2 * a1**2 * (3 * length - a1) / (6 * ei)
    snap = model.static(ZERO)
    assert snap.tip_position_m[0] == pytest.approx(expected_tip, rel=0.005)
    assert snap.plate_poses[0, 0] == pytest.approx(expected_plate1, rel=0.005)


def test_tension_cantilever_matches_closed_form(params):
    # Tip force F on a cantilever under axial tension N: w_tip = F/N (L - tanh(k L)/k),
    # k = sqrt(N / EI). The equal pressures give each bellows the same N.
    pressure = 800.0
    model = PaperModel(dataclasses.replace(params, plate_forces_n=np.zeros(2), flow_velocities_m_s=ZERO))
    ei, length = equivalent(params)
    tension = 3 * pressure * math.pi * params.mean_radius_m**2
    k = math.sqrt(tension / ei)
    force = 0.3
    tip = model.static(np.full(6, pressure), np.array([force, 0, 0, 0, 0, 0])).tip_position_m[0]
    assert tip == pytest.approx(force / tension * (length - math.tanh(k * length) / k), rel=0.005)


def test_node_positions_run_from_base_to_tip(params):
    model = build_model(CONFIG)
    snap = model.static(params.pressures_pa)
    assert len(snap.node_positions_m) == 6
    for i, nodes in enumerate(snap.node_positions_m):
        assert nodes.shape == (params.elements_per_bellows + 1, 3)
        start = 0.0 if i < 3 else params.bellows_length_m
        assert nodes[0, 2] == pytest.approx(start) and nodes[-1, 2] == pytest.approx(start + params.bellows_length_m)
        assert np.all(nodes[:, 1] == 0.0)
    # Plates tie the bellows' ends: all three of a section end where the plate is.
    for section, plate in ((slice(0, 3), 0), (slice(3, 6), 1)):
        for nodes in snap.node_positions_m[section]:
            np.testing.assert_array_equal(nodes[-1], snap.plate_poses[plate, :3])
    np.testing.assert_allclose(np.linalg.norm(snap.plate_poses[:, 3:], axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("index, name", [(1, "Fy"), (2, "Fz"), (3, "Mx"), (5, "Mz")])
def test_out_of_plane_wrench_is_refused(params, index, name):
    wrench = np.zeros(6)
    wrench[index] = 1.0
    with pytest.raises(BhaError, match=name):
        build_model(CONFIG).static(params.pressures_pa, wrench)


@pytest.mark.parametrize("pressures", [np.full(5, 100.0), np.array([1, 2, 3, 4, 5, np.nan]),
                                       np.array([1, 2, 3, 4, 5, -1.0])])
def test_bad_pressures_are_refused(pressures):
    with pytest.raises(BhaError, match="pressures"):
        build_model(CONFIG).static(pressures)


def test_no_stable_equilibrium_is_an_error():
    # Flow alone compresses each bellows; far beyond divergence there is no equilibrium.
    with pytest.raises(BhaError, match="no stable equilibrium"):
        build_model(CONFIG, flow_velocity_m_s=200.0).static(np.zeros(6))


def test_paper_model_is_an_arm_model():
    model = build_model(CONFIG)
    assert isinstance(model, ArmModel)
    assert model.bellows_names == ("s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3")
