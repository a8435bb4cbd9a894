"""Many arms stepped in one compiled call (bha_ros.model.full.arms.ArmBatch): each arm as its
own FullArmModel.step, bit for bit."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.full.arms import ArmBatch
from bha_ros.model.full.model import FullArmModel

ARM = "config/arm.yaml"


def _arms(n: int) -> list[FullArmModel]:
    model = build_model(ARM)
    assert isinstance(model, FullArmModel)
    model.reset()
    return [copy.deepcopy(model) for _ in range(n)]


def test_a_batch_steps_each_arm_as_its_own_model_bit_for_bit():
    arms, alone = _arms(3), _arms(3)
    batch = ArmBatch(arms)
    rng = np.random.default_rng(4)
    p = np.zeros((3, 6))
    active = np.array([True, False, True])  # arm 1 sits out from step 10 on
    for k in range(40):
        p = np.clip(p + rng.normal(0.0, 4e3, (3, 6)), 0.0, 1.4e5)
        on = active if k >= 10 else np.ones(3, dtype=bool)
        assert batch.step(p, on) == [None] * 3
        for i in np.flatnonzero(on):
            snap = alone[i].step(p[i])
            np.testing.assert_array_equal(batch.tips_m[i], snap.tip_position_m)
            np.testing.assert_array_equal(batch.lengths_m[i], snap.bellows_lengths_m)
    assert not np.array_equal(batch.tips_m[0], batch.tips_m[2])
    # the model of arm 1 again from the batch's state: it goes on as its twin
    again = batch.sync(1)
    assert again.step(p[1]).tip_position_m.tolist() == alone[1].step(p[1]).tip_position_m.tolist()


def test_bad_pressures_are_the_models_error_for_that_arm_only():
    batch = ArmBatch(_arms(2))
    before = batch.tips_m.copy()
    p = np.array([[1e4] * 6, [1e4, 1e4, 2e5, 1e4, 1e4, 1e4]])
    errors = batch.step(p, np.ones(2, dtype=bool))
    assert errors[0] is None and isinstance(errors[1], BhaError) and "s1_b3" in str(errors[1])
    np.testing.assert_array_equal(batch.tips_m[1], before[1])
    assert not np.array_equal(batch.tips_m[0], before[0])


def test_arms_of_other_parameters_are_refused():
    one = _arms(1)[0]
    other = FullArmModel(one.params.scaled(axial_stiffness=1.2))
    with pytest.raises(ValueError, match="one set of parameters and gravity"):
        ArmBatch([one, other])
