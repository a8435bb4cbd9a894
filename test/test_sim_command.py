"""What a command on sim/pressure_command sets (pure): six bellows keep rotation and gripper,
eight channels set all, a model without end effector reports them, bad commands are refused."""
import numpy as np

from bha_ros.command.validate import Rejection, RejectReason
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.sim_command import SimCommand, apply_command

CURRENT = np.array([1.0e4] * 6 + [5.0e4, 7.0e4])


def test_six_bellows_keep_the_end_effectors_command():
    out = apply_command(BELLOWS_NAMES[::-1], [6e4, 5e4, 4e4, 3e4, 2e4, 1e4], CURRENT, CHANNEL_NAMES, 1.5e5)
    assert isinstance(out, SimCommand)
    assert np.array_equal(out.pressures_pa, [1e4, 2e4, 3e4, 4e4, 5e4, 6e4, 5.0e4, 7.0e4])
    assert out.ignored == ()


def test_eight_channels_named_or_in_order_set_every_one():
    values = [1e4 * (i + 1) for i in range(8)]
    named = apply_command(CHANNEL_NAMES[::-1], values[::-1], CURRENT, CHANNEL_NAMES, 1.5e5)
    unnamed = apply_command([], values, CURRENT, CHANNEL_NAMES, 1.5e5)
    assert isinstance(named, SimCommand) and isinstance(unnamed, SimCommand)
    assert np.array_equal(named.pressures_pa, values) and np.array_equal(unnamed.pressures_pa, values)


def test_a_model_without_end_effector_takes_the_bellows_and_names_what_it_ignores():
    out = apply_command(CHANNEL_NAMES, [1e4] * 6 + [0.0, 3e4], np.zeros(6), BELLOWS_NAMES, 1.5e5)
    assert isinstance(out, SimCommand)
    assert np.array_equal(out.pressures_pa, [1e4] * 6) and out.ignored == ("gripper",)


def test_bad_commands_are_refused_and_change_nothing():
    for names, values, reason in ((CHANNEL_NAMES[:7], [0.0] * 7, RejectReason.COUNT),
                                  ([], [0.0] * 7, RejectReason.COUNT),
                                  (CHANNEL_NAMES, [0.0] * 7 + [2e5], RejectReason.ABOVE_MAX),
                                  (list(BELLOWS_NAMES[:5]) + ["rotation"], [0.0] * 6, RejectReason.UNKNOWN_NAME)):
        out = apply_command(list(names), values, CURRENT, CHANNEL_NAMES, 1.5e5)
        assert isinstance(out, Rejection) and out.reason == reason, (names, out)
