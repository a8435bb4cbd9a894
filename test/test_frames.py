"""The arm's frame chain (pure): transforms recompose to the poses they came from."""
import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.frames import ArmFrames, chain_transforms, compose, mount_transform, relative_pose, transform_point
from bha_ros.model.build import build_model
from bha_ros.model.full.rotations import exp_so3, matrix_to_quaternion, quaternion_to_matrix


def _pose(xyz, rotvec):
    return np.concatenate([xyz, matrix_to_quaternion(exp_so3(np.asarray(rotvec, float)))])


def test_frame_names_follow_the_prefix():
    f = ArmFrames("arm2_")
    assert f.chain == ("arm2_base", "arm2_section1_plate", "arm2_section2_plate", "arm2_tip")


@pytest.mark.parametrize("prefix", ["/bha_", "bha base", "1bha_"])
def test_invalid_prefix_is_refused_with_its_name(prefix):
    with pytest.raises(BhaError, match="frame_prefix"):
        ArmFrames(prefix)


def test_relative_pose_against_hand_computed_case():
    # Parent turned 90 deg about z at (1, 0, 0); child at (1, 1, 0) turned 180 deg about z.
    parent = _pose([1, 0, 0], [0, 0, np.pi / 2])
    child = _pose([1, 1, 0], [0, 0, np.pi])
    t, q = relative_pose(parent, child)
    assert np.allclose(t, [1, 0, 0], atol=1e-12)          # 1 m along the parent's x
    assert np.allclose(quaternion_to_matrix(q), exp_so3(np.array([0, 0, np.pi / 2])), atol=1e-12)


def test_chain_of_a_bent_full_model_recomposes_to_its_poses():
    model = build_model("config/arm.yaml")
    snap = model.static(np.array([1.2e5, 0.2e5, 0.4e5, 0.1e5, 0.9e5, 0.5e5]))
    frames = ArmFrames("bha_")
    chain = chain_transforms(frames, snap.plate_poses, snap.plate_poses[-1])
    assert [(t.parent, t.child) for t in chain] == list(zip(frames.chain[:-1], frames.chain[1:]))
    for k, plate in enumerate(snap.plate_poses):
        pos, q = compose(chain[:k + 1])
        assert np.allclose(pos, plate[:3], atol=1e-12)
        assert np.allclose(quaternion_to_matrix(q), quaternion_to_matrix(plate[3:]), atol=1e-12)
    assert np.linalg.norm(chain[1].translation_m) > 0.05      # section 2 is a real link, not zero
    assert np.allclose(chain[-1].translation_m, 0.0)          # tip = centre of the last plate


def test_mount_from_roll_pitch_yaw_and_point_transform():
    f = ArmFrames()
    m = mount_transform(f, "world", [0.1, 0.0, 0.5], [np.pi, 0.0, 0.0])  # arm hanging down
    assert (m.parent, m.child) == ("world", "bha_base")
    # A point 0.2 m along the arm's z is 0.2 m below the mount point.
    assert np.allclose(transform_point(m.translation_m, m.quaternion, [0, 0, 0.2]), [0.1, 0, 0.3], atol=1e-12)
    with pytest.raises(BhaError, match="mount_xyz"):
        mount_transform(f, "world", [0.0, 0.0], [0, 0, 0])
    with pytest.raises(BhaError, match="mount_frame"):
        mount_transform(f, "bha_base", [0, 0, 0], [0, 0, 0])


def test_end_effector_frames_turn_with_the_rotation_and_open_with_the_gripper():
    from bha_ros.frames import EndEffectorGeometry, end_effector_transforms
    frames = ArmFrames("bha_")
    geometry = EndEffectorGeometry(gripper_centre_m=(0.01, 0.0, 0.07), finger_length_m=0.04)
    chain = end_effector_transforms(frames, geometry, np.pi / 2, 0.03)
    assert [(t.parent, t.child) for t in chain] == [
        ("bha_tip", "bha_rotation_body"), ("bha_rotation_body", "bha_gripper"),
        ("bha_gripper", "bha_gripper_left_finger"), ("bha_gripper", "bha_gripper_right_finger")]
    # Turned 90 deg about the tip's z: the centre's 1 cm and the left finger's 1.5 cm along
    # the rotation body's x lie along the tip's y; the right finger 1.5 cm the other way.
    assert np.allclose(compose(chain[:3])[0], [0.0, 0.025, 0.07], atol=1e-12)
    assert np.allclose(compose([*chain[:2], chain[3]])[0], [0.0, -0.005, 0.07], atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 0.7, 1.5])
def test_gripper_frame_is_the_models(angle):
    from bha_ros.frames import EndEffectorGeometry, end_effector_transforms
    from bha_ros.model.end_effector import gripper_frame, load_end_effector
    params = load_end_effector("config/arm.yaml")
    chain = end_effector_transforms(ArmFrames("bha_"), EndEffectorGeometry(params.gripper_centre_m), angle, 0.05)
    position, quaternion = compose(chain[:2])
    model_position, model_rotation = gripper_frame(params, angle)
    assert np.allclose(position, model_position, atol=1e-12)
    assert np.allclose(quaternion_to_matrix(quaternion), model_rotation, atol=1e-12)
