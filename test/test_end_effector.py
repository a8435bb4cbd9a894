"""The end effector's laws (bha_ros/model/end_effector.py): the lag's step response against
the exponential, the limits, the inverse laws, the stall, the mass distribution against
hand calculations, and config/arm.yaml's `end_effector:` block."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bha_ros.config_file import ConfigError
from bha_ros.model import end_effector as ee

CONFIG = Path("config/arm.yaml")
P_MAX = 150_000.0


@pytest.fixture(scope="module")
def prm() -> ee.EndEffectorParams:
    return ee.load_end_effector(CONFIG)


def test_config_values_are_read_with_their_units(prm):
    import yaml
    block = yaml.safe_load(CONFIG.read_text())["end_effector"]
    assert prm.rotation_limits_rad == (block["rotation"]["angle_at_zero_pressure"]["value"],
                                       block["rotation"]["angle_at_max_pressure"]["value"])
    assert prm.gripper_close_time_constant_s == block["gripper"]["close_time_constant"]["value"]
    assert prm.max_pressure_pa == P_MAX
    for part in block.values():  # every value estimated, with its unit
        for entry in part.values():
            assert entry["unit"] and "estimate" in entry["source"]


def test_laws_are_linear_between_their_ends(prm):
    lo, hi = prm.rotation_limits_rad
    assert prm.rotation_angle_rad(0.0) == lo and prm.rotation_angle_rad(P_MAX) == hi
    assert prm.rotation_angle_rad(0.25 * P_MAX) == pytest.approx(lo + 0.25 * (hi - lo), rel=1e-12)
    closed, opened = prm.gripper_limits_m
    # pressure closes the gripper: open when vented
    assert prm.gripper_position_m(0.0) == opened and prm.gripper_position_m(P_MAX) == closed
    assert prm.gripper_position_m(0.5 * P_MAX) == pytest.approx(0.5 * (opened + closed), rel=1e-12)


@pytest.mark.parametrize("fraction", [0.0, 1e-7, 0.3, 0.77, 1.0])
def test_inverse_laws_round_trip(prm, fraction):
    p = fraction * P_MAX
    assert prm.rotation_pressure_pa(prm.rotation_angle_rad(p)) == pytest.approx(p, abs=1e-6)
    assert prm.gripper_pressure_pa(prm.gripper_position_m(p)) == pytest.approx(p, abs=1e-6)
    angle = prm.rotation_limits_rad[0] + fraction * (prm.rotation_limits_rad[1] - prm.rotation_limits_rad[0])
    assert prm.rotation_angle_rad(prm.rotation_pressure_pa(angle)) == pytest.approx(angle, abs=1e-12)


@pytest.mark.parametrize("call, value, words", [
    ("rotation_pressure_pa", 2.0, ["rotation angle 2 rad", "0 to 1.5708 rad"]),
    ("rotation_pressure_pa", -0.1, ["rotation angle -0.1 rad"]),
    ("gripper_pressure_pa", 0.09, ["gripper opening 0.09 m", "0 to 0.08 m"]),
    ("gripper_pressure_pa", math.nan, ["gripper opening nan m"]),
    ("rotation_angle_rad", 160_000.0, ["rotation angle pressure 160000 Pa", "0 to 150000 Pa"]),
    ("gripper_position_m", -1.0, ["gripper opening pressure -1 Pa"]),
])
def test_values_outside_a_law_are_a_one_line_value_error(prm, call, value, words):
    with pytest.raises(ValueError) as info:
        getattr(prm, call)(value)
    text = str(info.value)
    assert "\n" not in text
    for word in words:
        assert word in text


def test_rotation_lag_follows_the_exponential(prm):
    dt, tau = 0.01, prm.rotation_time_constant_s
    state = ee.at_rest(prm)
    target = prm.rotation_angle_rad(P_MAX)
    for k in range(1, 201):
        state = ee.step(prm, state, P_MAX, 0.0, dt)
        t = k * dt
        expected = target * (1.0 - math.exp(-t / tau))  # from 0 rad at rest
        assert state.angle_rad == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert state.rate_rad_s == pytest.approx(target / tau * math.exp(-t / tau), rel=1e-9)
    assert state.angle_rad <= prm.rotation_limits_rad[1]


def test_gripper_closes_and_opens_with_its_own_time_constants(prm):
    dt = 0.01
    closed, opened = prm.gripper_limits_m
    state = ee.at_rest(prm)
    assert state.gripper_position_m == opened
    t_close = prm.gripper_close_time_constant_s
    for _ in range(int(round(t_close / dt))):  # one time constant: 63.2 % of the way
        state = ee.step(prm, state, 0.0, P_MAX, dt)
    assert state.gripper_position_m == pytest.approx(closed + (opened - closed) * math.exp(-1.0), rel=1e-3)
    assert state.gripper_rate_m_s < 0.0
    start = state.gripper_position_m
    t_open = prm.gripper_open_time_constant_s
    for _ in range(int(round(t_open / dt))):
        state = ee.step(prm, state, 0.0, 0.0, dt)
    assert state.gripper_position_m == pytest.approx(opened - (opened - start) * math.exp(-1.0), rel=1e-3)
    assert state.gripper_rate_m_s > 0.0


def test_a_closing_gripper_stalls_at_the_object_and_lets_go_when_opened(prm):
    width = 0.03
    state = ee.at_rest(prm)
    for _ in range(1000):  # 10 s of full closing pressure
        state = ee.step(prm, state, 0.0, P_MAX, 0.01, stall_width_m=width)
        assert state.gripper_position_m >= width
    assert state.gripper_position_m == width and state.gripper_rate_m_s == 0.0
    state = ee.step(prm, state, 0.0, 0.0, 0.01, stall_width_m=width)
    assert state.gripper_position_m > width and state.gripper_rate_m_s > 0.0
    assert ee.at_rest(prm, 0.0, P_MAX, stall_width_m=width).gripper_position_m == width


def test_a_stall_width_outside_the_gripper_range_is_refused(prm):
    with pytest.raises(ValueError, match="stall width 0.2 m not allowed: must be 0 to 0.08 m"):
        ee.step(prm, ee.at_rest(prm), 0.0, 0.0, 0.01, stall_width_m=0.2)


def test_tip_load_matches_a_hand_calculation(prm):
    rb, gb = prm.rotation_body, prm.gripper_body
    payload = 0.2
    for angle in (0.0, 0.7, math.pi / 2):
        load = ee.tip_load(prm, angle, payload)
        c, s = math.cos(angle), math.sin(angle)
        total = rb.mass_kg + gb.mass_kg + payload
        assert load.mass_kg == pytest.approx(total, rel=1e-12)
        # first moment: each body's m (x cos - y sin, x sin + y cos, z)
        expected = np.zeros(3)
        for m, (x, y, z) in ((rb.mass_kg, rb.com_m), (gb.mass_kg, gb.com_m), (payload, prm.gripper_centre_m)):
            expected += m * np.array([x * c - y * s, x * s + y * c, z])
        np.testing.assert_allclose(load.first_moment_kg_m, expected, rtol=1e-12, atol=1e-15)
        # inertia about the plate normal: sum m (k^2 + x^2 + y^2), independent of the angle
        izz = sum(m * (k * k + x * x + y * y) for m, (x, y, _), k in (
            (rb.mass_kg, rb.com_m, rb.gyration_radius_m), (gb.mass_kg, gb.com_m, gb.gyration_radius_m),
            (payload, prm.gripper_centre_m, 0.0)))
        assert load.inertia_kg_m2[2, 2] == pytest.approx(izz, rel=1e-12)
        np.testing.assert_allclose(load.inertia_kg_m2, load.inertia_kg_m2.T, atol=1e-15)


def test_gripper_frame_turns_with_the_joint(prm):
    x, y, z = 0.03, -0.01, 0.12  # off the joint axis, so that turning moves it
    pos, rot = ee.gripper_frame(replace(prm, gripper_centre_m=(x, y, z)), math.pi / 2)
    np.testing.assert_allclose(pos, [-y, x, z], atol=1e-15)
    np.testing.assert_allclose(rot[:, 0], [0.0, 1.0, 0.0], atol=1e-15)


def test_config_errors_name_the_key(tmp_path):
    text = CONFIG.read_text()
    bad = tmp_path / "arm.yaml"
    bad.write_text(text.replace("angle_at_max_pressure: {value: 1.5708", "angle_at_max_pressure: {value: 0.0", 1))
    with pytest.raises(ConfigError, match="end_effector.rotation.angle_at_max_pressure: 0 rad not allowed"):
        ee.load_end_effector(bad)
    bad.write_text(text.replace("close_time_constant: {value: 1.33, unit: s", "close_time_constant: {value: 1.33, "
                                                                              "unit: ms", 1))
    with pytest.raises(ConfigError, match="close_time_constant.unit"):
        ee.load_end_effector(bad)
