"""The grasp logic (pure): capture only between open fingers near the grasp centre, the stall
at the object's width, holding (payload, the object moving with the gripper) and release."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.scene_object import WIDTH_TOLERANCE_M, Grasp, SceneObject

OBJ = SceneObject(position_m=(0.1, 0.0, 0.3), mass_kg=0.1, width_m=0.03, capture_distance_m=0.01)
IDENTITY = [0.0, 0.0, 0.0, 1.0]


def _at(xyz, quaternion=IDENTITY):
    return np.array([*xyz, *quaternion], float)


def test_far_from_the_object_nothing_happens_whatever_the_gripper_does():
    grasp = Grasp(OBJ)
    for opening in (0.05, 0.03, 0.0):
        out = grasp.update(_at((0.1, 0.0, 0.35)), opening)    # 5 cm above: outside 1 cm
        assert (out.held, out.payload_kg, out.stall_width_m) == (False, 0.0, None)
    assert np.allclose(grasp.pose7, _at(OBJ.position_m))


def test_closing_around_it_stalls_at_its_width_then_holds_its_mass():
    grasp = Grasp(OBJ)
    near = _at((0.105, 0.0, 0.3))                              # 5 mm off: inside
    out = grasp.update(near, 0.05)
    assert (out.held, out.stall_width_m) == (False, OBJ.width_m)   # between the fingers: stall armed
    out = grasp.update(near, OBJ.width_m + 2 * WIDTH_TOLERANCE_M)
    assert not out.held
    out = grasp.update(near, OBJ.width_m + 0.2 * WIDTH_TOLERANCE_M)  # the stalled law at the width
    assert (out.held, out.payload_kg, out.stall_width_m) == (True, 0.1, OBJ.width_m)


def test_closed_fingers_arriving_at_it_do_not_catch_it():
    grasp = Grasp(OBJ)
    out = grasp.update(_at(OBJ.position_m), 0.01)
    assert (out.held, out.stall_width_m) == (False, None)


def test_held_object_moves_rigidly_with_the_gripper_and_stays_where_released():
    grasp = Grasp(OBJ)
    near = _at((0.105, 0.0, 0.3))
    grasp.update(near, 0.05)
    grasp.update(near, OBJ.width_m)
    # Lift 0.1 m and turn the gripper 90 deg about z: the 5 mm offset (object at -x of the
    # grasp centre) turns to -y.
    s = np.sqrt(0.5)
    out = grasp.update(_at((0.0, 0.0, 0.4), (0.0, 0.0, s, s)), OBJ.width_m)
    assert out.held
    assert np.allclose(grasp.pose7[:3], [0.0, -0.005, 0.4], atol=1e-12)
    assert np.allclose(np.abs(grasp.pose7[3:]), [0.0, 0.0, s, s], atol=1e-12)
    out = grasp.update(_at((0.0, 0.0, 0.4), (0.0, 0.0, s, s)), OBJ.width_m + 2 * WIDTH_TOLERANCE_M)
    assert (out.held, out.payload_kg) == (False, 0.0)
    # Released: the gripper moves away, the object stays put (and is still between the
    # fingers' reach only while they are near it).
    grasp.update(_at((0.2, 0.2, 0.5)), 0.05)
    assert np.allclose(grasp.pose7[:3], [0.0, -0.005, 0.4], atol=1e-12)


def test_reset_puts_it_back():
    grasp = Grasp(OBJ)
    grasp.update(_at(OBJ.position_m), 0.05)
    grasp.update(_at(OBJ.position_m), OBJ.width_m)
    grasp.update(_at((0.0, 0.0, 0.5)), OBJ.width_m)
    grasp.reset()
    assert not grasp.held and np.allclose(grasp.pose7, _at(OBJ.position_m))


@pytest.mark.parametrize("kwargs, match", [
    (dict(position_m=[0.0, 0.1], mass_kg=0.1, width_m=0.03, capture_distance_m=0.01),
     r"object.position = \[0.0, 0.1\]"),
    (dict(position_m=[0.0, 0.1, 0.2], mass_kg=0.0, width_m=0.03, capture_distance_m=0.01), "object.mass = 0.0"),
    (dict(position_m=[0.0, 0.1, 0.2], mass_kg=0.1, width_m=-1.0, capture_distance_m=0.01), "object.width = -1.0"),
    (dict(position_m=[0.0, 0.1, 0.2], mass_kg=0.1, width_m=0.03, capture_distance_m=float("nan")),
     "object.capture_distance = nan"),
])
def test_bad_parameters_are_refused_by_name(kwargs, match):
    with pytest.raises(BhaError, match=match):
        SceneObject.from_parameters(**kwargs)
