"""The end effector in the `full` model: the end body's static moment on the last plate
against m g d, the joint angle turning the tip deflection, the lags in the model's steps
against the exponential, a free swing with a payload against the cantilever-with-tip-mass
formula, eight channels against six, `run` against `step`, and the paper model refusing
the two extra channels."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bha_ros.config_file import Section
from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.end_effector import EndEffectorParams, RigidBody
from bha_ros.model.full import FullArmModel, params_from_config

CONFIG = Path("config/arm.yaml")
P_MAX = 150_000.0
G = 9.81


def _params():
    root = Section.from_file(CONFIG)
    root.string("model")
    return params_from_config(root)


def _with_bodies(params, rotation: RigidBody, gripper: RigidBody):
    return replace(params, end_effector=replace(params.end_effector, rotation_body=rotation, gripper_body=gripper))


def _massless(params):
    return _with_bodies(params, RigidBody(0.0, (0.0, 0.0, 0.0), 0.0), RigidBody(0.0, (0.0, 0.0, 0.0), 0.0))


def _channels(rotation_pa: float = 0.0, gripper_pa: float = 0.0, bellows=None) -> np.ndarray:
    return np.concatenate([np.zeros(6) if bellows is None else bellows, [rotation_pa, gripper_pa]])


# a body well off the joint axis, so that its moment bends the arm by millimetres
OFF_AXIS = RigidBody(0.4, (0.05, 0.0, 0.04), 0.03)
ON_AXIS = RigidBody(0.1, (0.0, 0.0, 0.07), 0.025)


@pytest.fixture(scope="module")
def off_axis() -> FullArmModel:
    return FullArmModel(_with_bodies(_params(), OFF_AXIS, ON_AXIS))


def _rotation(quaternion: np.ndarray) -> np.ndarray:
    x, y, z, w = quaternion
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_end_body_static_moment_is_m_g_d(off_axis):
    """The arm with the bodies bends as the massless arm under the hand-computed wrench at
    the plate centre: weight sum(m) g down and moment d x (sum(m) g), d the bodies' centre
    of mass from the plate centre (joint turned by its angle, plate tilted as solved)."""
    ee: EndEffectorParams = off_axis.end_effector
    bare = FullArmModel(_massless(off_axis.params))
    for pressure in (0.0, 0.5 * P_MAX):
        angle = ee.rotation_angle_rad(pressure)
        with_body = off_axis.static(_channels(pressure))
        c, s = math.cos(angle), math.sin(angle)
        first = np.zeros(3)
        for body in (OFF_AXIS, ON_AXIS):
            x, y, z = body.com_m
            first += body.mass_kg * np.array([c * x - s * y, s * x + c * y, z])  # m c, joint turned by angle
        mass = OFF_AXIS.mass_kg + ON_AXIS.mass_kg
        g_vec = np.array([0.0, 0.0, -G])
        d = _rotation(with_body.tip_quaternion) @ first / mass
        wrench = np.concatenate([mass * g_vec, np.cross(d, mass * g_vec)])
        # about 0.4 kg g 0.05 m, plus the lever the tilt of the plate adds to the bodies' height
        assert np.hypot(*wrench[3:5]) == pytest.approx(OFF_AXIS.mass_kg * G * 0.05, rel=0.05)
        by_wrench = bare.static(np.zeros(6), wrench)
        lateral = with_body.tip_position_m[:2]
        assert np.linalg.norm(lateral) > 2e-3  # millimetres: the test can see a wrong moment
        np.testing.assert_allclose(lateral, by_wrench.tip_position_m[:2], rtol=0,
                                   atol=0.003 * np.linalg.norm(lateral))
        assert with_body.tip_position_m[2] == pytest.approx(by_wrench.tip_position_m[2], abs=2e-6)


def test_the_joint_angle_turns_the_tip_deflection(off_axis):
    """The sections bend alike in every direction (three bellows at 120 deg), so turning the
    off-axis body turns the tip's deflection by the joint angle, with the same magnitude."""
    ee = off_axis.end_effector
    d0 = off_axis.static(_channels(0.0)).tip_position_m[:2].copy()
    for pressure in (0.5 * P_MAX, P_MAX):
        angle = ee.rotation_angle_rad(pressure)
        d = off_axis.static(_channels(pressure)).tip_position_m[:2]
        turned = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]]) @ d0
        np.testing.assert_allclose(d, turned, rtol=0, atol=0.01 * np.linalg.norm(d0))
    snap = off_axis.static(_channels(P_MAX, 0.3 * P_MAX))
    assert snap.end_effector_state[0] == ee.rotation_angle_rad(P_MAX)
    assert snap.end_effector_state[2] == ee.gripper_position_m(0.3 * P_MAX)
    np.testing.assert_array_equal(snap.end_effector_pressures_pa, [P_MAX, 0.3 * P_MAX])


def test_gripper_frame_is_the_tool_centre_on_the_turned_joint(off_axis):
    snap = off_axis.static(_channels(P_MAX))
    plate = _rotation(snap.tip_quaternion)
    centre = np.array(off_axis.end_effector.gripper_centre_m)
    np.testing.assert_allclose(snap.gripper_pose[:3], snap.tip_position_m + plate @ centre, atol=1e-12)
    gx, gy, gz, gw = snap.gripper_pose[3:]
    # the gripper's x axis is the plate's x axis turned by the joint angle about the plate's z
    angle = off_axis.end_effector.rotation_angle_rad(P_MAX)
    np.testing.assert_allclose([1 - 2 * (gy * gy + gz * gz), 2 * (gx * gy + gz * gw), 2 * (gx * gz - gy * gw)],
                               plate @ [math.cos(angle), math.sin(angle), 0.0], atol=1e-12)


def test_eight_channels_at_zero_equal_six_and_the_paper_model_refuses_eight():
    model = build_model(CONFIG)
    six = model.static(np.array([0.4, 0.0, 0.1, 0.0, 0.9, 0.0]) * 1e5).tip_position_m.copy()
    model = build_model(CONFIG)
    eight = model.static(_channels(bellows=np.array([0.4, 0.0, 0.1, 0.0, 0.9, 0.0]) * 1e5)).tip_position_m
    np.testing.assert_array_equal(six, eight)
    with pytest.raises(BhaError, match=r"pressures must be 6 values \(the bellows\) or 8 .* got 7"):
        model.static(np.zeros(7))
    with pytest.raises(BhaError, match="pressure of gripper is 200000 Pa; allowed: 0 to 150000 Pa"):
        model.step(_channels(0.0, 2e5))
    paper = build_model("config/paper.yaml")
    for call in (lambda: paper.static(np.zeros(8)), lambda: paper.step(np.zeros(8)),
                 lambda: paper.run(np.zeros((3, 8)))):
        with pytest.raises(BhaError, match="the paper model has only its two bending sections"):
            call()


def test_lags_in_the_model_follow_the_exponential():
    model = build_model(CONFIG)
    model.reset()
    ee, dt = model.end_effector, model.dt_s
    target = ee.rotation_angle_rad(P_MAX)
    closed, opened = ee.gripper_limits_m
    for k in range(1, 61):
        snap = model.step(_channels(P_MAX, P_MAX))
        t = k * dt
        assert snap.time_s == pytest.approx(t)
        assert snap.end_effector_state[0] == pytest.approx(target * (1 - math.exp(-t / ee.rotation_time_constant_s)),
                                                           rel=1e-9)
        expected = closed + (opened - closed) * math.exp(-t / ee.gripper_close_time_constant_s)
        assert snap.end_effector_state[2] == pytest.approx(expected, rel=1e-9)


def test_a_failed_step_keeps_the_end_effector_and_a_stalled_gripper_holds_the_object():
    model = build_model(CONFIG)
    model.reset()
    before = model.end_effector_state
    with pytest.raises(BhaError):
        model.step(_channels(P_MAX, -1.0))
    assert model.end_effector_state == before
    model.set_payload(0.0, stall_width_m=0.05)
    for _ in range(300):
        snap = model.step(_channels(0.0, P_MAX))
    assert snap.end_effector_state[2] == 0.05 and snap.end_effector_state[3] == 0.0
    with pytest.raises(BhaError, match="stall width 0.06 m not allowed: wider than the gripper's present opening"):
        model.set_payload(0.2, stall_width_m=0.06)
    with pytest.raises(BhaError, match="payload mass -1 kg not allowed"):
        model.set_payload(-1.0)


def test_payload_adds_its_weight_at_the_gripper_centre():
    """The arm holding a payload bends as the arm under the payload's weight and its moment
    about the plate centre, the gripper centre's lever (plate tilted as solved)."""
    params = _params()
    held = FullArmModel(params)
    held.set_payload(0.3)
    loaded = held.static(np.zeros(6))
    weight = np.array([0.0, 0.0, -0.3 * G])
    lever = _rotation(loaded.tip_quaternion) @ np.array(params.end_effector.gripper_centre_m)
    pushed = FullArmModel(params).static(np.zeros(6), np.concatenate([weight, np.cross(lever, weight)]))
    np.testing.assert_allclose(loaded.tip_position_m, pushed.tip_position_m, atol=2e-7)
    assert loaded.tip_position_m[2] < FullArmModel(params).static(np.zeros(6)).tip_position_m[2] - 1e-5
    assert loaded.payload_kg == 0.3


def test_run_is_step_by_step_while_the_joint_turns():
    pressures = np.tile(_channels(P_MAX, P_MAX, np.array([0.3, 0.0, 0.0, 0.0, 0.2, 0.0]) * 1e5), (80, 1))
    pressures[40:, 6] = 0.2 * P_MAX  # and back, mid-run
    a = build_model(CONFIG)
    a.reset()
    trajectory = a.run(pressures)
    b = build_model(CONFIG)
    b.reset()
    snaps = [b.step(row) for row in pressures]
    np.testing.assert_array_equal(trajectory.tip_position_m, [s.tip_position_m for s in snaps])
    np.testing.assert_array_equal(trajectory.end_effector_state, [s.end_effector_state for s in snaps])
    assert a.end_effector_state == b.end_effector_state
    np.testing.assert_array_equal(a.snapshot().tip_position_m, b.snapshot().tip_position_m)


def _period_s(time_s: np.ndarray, signal: np.ndarray) -> float:
    """Mean period from the upward zero crossings (linear interpolation)."""
    up = np.flatnonzero((signal[:-1] < 0) & (signal[1:] >= 0))
    t = time_s[up] - signal[up] * (time_s[up + 1] - time_s[up]) / (signal[up + 1] - signal[up])
    assert len(t) >= 3
    return float(np.mean(np.diff(t)))


def _swing_frequency_hz(params, payload_kg: float, push: np.ndarray) -> float:
    """Swing of the arm (no gravity, no damping) from rest straight after a sideways push on
    the plate is switched on: about the pushed equilibrium, at the first mode's frequency."""
    model = FullArmModel(replace(params, damping_mass_1_s=0.0, damping_stiffness_s=0.0, dt_s=0.002), gravity=False)
    model.set_payload(payload_kg)
    model.reset()
    trajectory = model.run(np.zeros((1000, 6)), push)
    pushed = model.static(np.zeros(6), push).tip_position_m[0]
    assert pushed > 1e-3
    return 1.0 / _period_s(trajectory.time_s, trajectory.tip_position_m[:, 0] - pushed)


def test_free_swing_with_a_payload_matches_the_cantilever_with_tip_mass():
    """omega^2 = k / (M + m_e): from the swings with two payloads M the formula gives k and
    the arm's effective moving mass m_e; k must be the static stiffness at the payload's
    point (a sideways force there)."""
    params = _params()
    h = params.end_effector.gripper_centre_m[2]  # the payload's height above the plate
    force = 0.4
    at_payload = np.array([force, 0.0, 0.0, 0.0, force * h, 0.0])  # the force at the payload, moved to the plate
    masses = (0.5, 1.5)
    w1, w2 = ((2 * math.pi * _swing_frequency_hz(params, m, at_payload)) ** 2 for m in masses)
    m_e = (w2 * masses[1] - w1 * masses[0]) / (w1 - w2)
    k_dynamic = w1 * (masses[0] + m_e)
    snap = FullArmModel(params, gravity=False).static(np.zeros(6), at_payload)
    k_static = force / snap.gripper_pose[0]  # the gripper centre is where the payload sits
    assert 0.0 < m_e < 1.0  # the arm's share of the moving mass: bellows, plates, end bodies
    assert k_dynamic == pytest.approx(k_static, rel=0.02)
