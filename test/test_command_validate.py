"""Set-point validation: by name, in bellows order or in full channel order (the eight
channels), every way a set-point can be wrong is refused with its own reason, channels a
set-point does not give keep their value, and max_pressure can never exceed the hardware's
1.5 bar."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bha_ros.command.validate import (
    LimitError,
    Rejection,
    RejectReason,
    SetpointValidator,
    check_max_pressure,
    validate_setpoint,
)
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, END_EFFECTOR_NAMES
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

# Same examples on every run (no flaky draws), no per-example deadline on a loaded machine.
PROPERTY = settings(derandomize=True, database=None, deadline=None)

MAX = 150_000.0


def test_full_order_is_accepted_as_is():
    values = [0.0, 1.0, 50_000.0, 100_000.0, 149_999.0, 150_000.0]
    result = validate_setpoint([], values, BELLOWS_NAMES, MAX)
    np.testing.assert_array_equal(result, values)


def test_named_setpoint_is_reordered_to_full_order():
    names = ["s2_b3", "s1_b1", "s2_b1", "s1_b3", "s2_b2", "s1_b2"]
    values = [6.0, 1.0, 4.0, 3.0, 5.0, 2.0]
    result = validate_setpoint(names, values, BELLOWS_NAMES, MAX)
    np.testing.assert_array_equal(result, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


@pytest.mark.parametrize("names, values, reason, message", [
    ([], [0.0] * 5, RejectReason.COUNT, "5 pressures without names; full channel order needs 6 (s1_b1"),
    (list(BELLOWS_NAMES), [0.0] * 5, RejectReason.COUNT, "6 names but 5 pressures"),
    (["s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s3_b1"], [0.0] * 6,
     RejectReason.UNKNOWN_NAME, "unknown channel 's3_b1'"),
    (["s1_b1", "s1_b1", "s1_b3", "s2_b1", "s2_b2", "s2_b3"], [0.0] * 6,
     RejectReason.DUPLICATE_NAME, "'s1_b1' given more than once"),
    (["s1_b1", "s1_b2"], [0.0] * 2, RejectReason.MISSING_NAME, "s1_b3, s2_b1, s2_b2, s2_b3 missing"),
    ([], [0, 0, math.nan, 0, 0, 0], RejectReason.NOT_FINITE, "s1_b3 = nan"),
    ([], [0, 0, 0, math.inf, 0, 0], RejectReason.NOT_FINITE, "s2_b1 = inf"),
    ([], [0, 0, 0, 0, -1.0, 0], RejectReason.NEGATIVE, "s2_b2 = -1 Pa: must be >= 0"),
    ([], [0, 0, 0, 0, 0, 150_000.5], RejectReason.ABOVE_MAX,
     "s2_b3 = 150000.5 Pa: above max_pressure 150000 Pa"),
])
def test_every_bad_setpoint_has_its_reason(names, values, reason, message):
    result = validate_setpoint(names, values, BELLOWS_NAMES, MAX)
    assert isinstance(result, Rejection)
    assert result.reason is reason
    assert message in str(result)


def test_lower_configured_max_applies():
    result = validate_setpoint([], [0, 0, 0, 0, 0, 80_001.0], BELLOWS_NAMES, 80_000.0)
    assert isinstance(result, Rejection) and result.reason is RejectReason.ABOVE_MAX


@pytest.mark.parametrize("limit", [150_000.001, 2e5, math.inf, math.nan, 0.0, -1.0])
def test_max_pressure_above_hardware_or_invalid_is_refused(limit):
    with pytest.raises(LimitError, match="max_pressure"):
        check_max_pressure(limit)
    with pytest.raises(LimitError):
        SetpointValidator(BELLOWS_NAMES, limit)


def test_hardware_limit_is_one_and_a_half_bar():
    assert HARDWARE_MAX_PRESSURE_PA == 1.5 * 1e5
    assert check_max_pressure(150_000.0) == 150_000.0


@PROPERTY
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=6, max_size=6))
def test_accepted_setpoints_are_always_within_limits(values):
    # Invariant: whatever arrives, what passes is finite and within 0..max.
    result = validate_setpoint([], values, BELLOWS_NAMES, MAX)
    if not isinstance(result, Rejection):
        assert np.all(np.isfinite(result)) and np.all(result >= 0) and np.all(result <= MAX)
    else:
        assert any(not math.isfinite(v) or v < 0 or v > MAX for v in values)


def test_validator_counts_outcomes():
    validator = SetpointValidator(BELLOWS_NAMES, MAX)
    validator([], [0.0] * 6)
    validator([], [-1.0] * 6)
    validator([], [0.0] * 3)
    validator([], [-1.0] * 6)
    counters = validator.counters()
    assert counters["accepted"] == 1 and counters["rejected"] == 3
    assert counters["rejected_negative"] == 2 and counters["rejected_count"] == 1
    assert counters["rejected_above_max"] == 0
    assert validator.last_rejection.reason is RejectReason.NEGATIVE


def test_validator_needs_distinct_channels():
    with pytest.raises(LimitError, match="distinct"):
        SetpointValidator(["a", "a"], MAX)


# --- the eight channels: bellows, rotation, gripper -------------------------------------------
CURRENT = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])


def test_eight_values_without_names_are_the_full_channel_order():
    values = [10.0 * (i + 1) for i in range(8)]
    np.testing.assert_array_equal(validate_setpoint([], values, CHANNEL_NAMES, MAX, CURRENT), values)


def test_six_values_without_names_set_the_bellows_and_keep_rotation_and_gripper():
    values = [10.0 * (i + 1) for i in range(6)]
    result = validate_setpoint([], values, CHANNEL_NAMES, MAX, CURRENT)
    np.testing.assert_array_equal(result, values + [7.0, 8.0])


def test_the_six_bellows_by_name_keep_the_end_effector():
    names = list(reversed(BELLOWS_NAMES))
    result = validate_setpoint(names, [60.0, 50.0, 40.0, 30.0, 20.0, 10.0], CHANNEL_NAMES, MAX, CURRENT)
    np.testing.assert_array_equal(result, [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 7.0, 8.0])


@pytest.mark.parametrize("names, values, expected", [
    (["gripper"], [80.0], [1, 2, 3, 4, 5, 6, 7, 80]),
    (["rotation"], [70.0], [1, 2, 3, 4, 5, 6, 70, 8]),
    (["gripper", "rotation"], [80.0, 70.0], [1, 2, 3, 4, 5, 6, 70, 80]),
    (list(BELLOWS_NAMES) + ["gripper"], [0.0] * 6 + [80.0], [0, 0, 0, 0, 0, 0, 7, 80]),
    (["rotation"] + list(BELLOWS_NAMES) + ["gripper"], [70.0] + [0.0] * 6 + [80.0], [0, 0, 0, 0, 0, 0, 70, 80]),
])
def test_end_effector_channels_alone_or_beside_the_bellows(names, values, expected):
    result = validate_setpoint(names, values, CHANNEL_NAMES, MAX, CURRENT)
    np.testing.assert_array_equal(result, expected)


def test_without_a_current_set_point_the_channels_not_given_are_zero():
    result = validate_setpoint(["gripper"], [80.0], CHANNEL_NAMES, MAX)
    np.testing.assert_array_equal(result, [0.0] * 7 + [80.0])


@pytest.mark.parametrize("names, values, reason, message", [
    ([], [0.0] * 7, RejectReason.COUNT,
     "7 pressures without names; bellows order needs 6 (s1_b1, s1_b2, s1_b3, s2_b1, s2_b2, s2_b3), "
     "full channel order needs 8 (s1_b1, s1_b2, s1_b3, s2_b1, s2_b2, s2_b3, rotation, gripper)"),
    ([], [0.0] * 9, RejectReason.COUNT, "9 pressures without names"),
    (["gripper"], [0.0] * 2, RejectReason.COUNT, "1 names but 2 pressures"),
    (["wrist"], [0.0], RejectReason.UNKNOWN_NAME, "unknown channel 'wrist'; known: s1_b1"),
    (["gripper", "gripper"], [0.0, 0.0], RejectReason.DUPLICATE_NAME, "'gripper' given more than once"),
    (["s1_b1", "gripper"], [0.0, 0.0], RejectReason.MISSING_NAME,
     "channel(s) s1_b2, s1_b3, s2_b1, s2_b2, s2_b3 missing; a named set-point gives all 6 bellows or only "
     "rotation/gripper"),
    (["rotation"], [math.nan], RejectReason.NOT_FINITE, "rotation = nan"),
    (["gripper"], [-1.0], RejectReason.NEGATIVE, "gripper = -1 Pa"),
    ([], [0.0] * 7 + [150_000.5], RejectReason.ABOVE_MAX, "gripper = 150000.5 Pa: above max_pressure 150000 Pa"),
])
def test_every_bad_eight_channel_setpoint_has_its_reason(names, values, reason, message):
    result = validate_setpoint(names, values, CHANNEL_NAMES, MAX, CURRENT)
    assert isinstance(result, Rejection)
    assert result.reason is reason
    assert message in str(result)


def test_per_channel_limits_apply_to_their_channel_only():
    limits = {name: MAX for name in BELLOWS_NAMES} | {"rotation": 80_000.0, "gripper": 60_000.0}
    refused = validate_setpoint(["gripper"], [60_001.0], CHANNEL_NAMES, limits)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.ABOVE_MAX
    assert "gripper = 60001 Pa: above max_pressure 60000 Pa" in str(refused)
    accepted = validate_setpoint([], [MAX] * 6 + [80_000.0, 60_000.0], CHANNEL_NAMES, limits)
    np.testing.assert_array_equal(accepted, [MAX] * 6 + [80_000.0, 60_000.0])


@pytest.mark.parametrize("limits, match", [
    ({name: MAX for name in BELLOWS_NAMES}, "no limit for channel\\(s\\) rotation, gripper"),
    ({name: MAX for name in CHANNEL_NAMES} | {"gripper": 2e5}, "gripper: max_pressure = 200000 Pa exceeds"),
])
def test_per_channel_limits_must_be_complete_and_within_the_hardware(limits, match):
    with pytest.raises(LimitError, match=match):
        validate_setpoint([], [0.0] * 8, CHANNEL_NAMES, limits)


def test_an_unwired_channel_takes_zero_only():
    result = validate_setpoint([], [0.0] * 8, CHANNEL_NAMES, MAX, CURRENT, unwired=("gripper",))
    np.testing.assert_array_equal(result, [0.0] * 8)
    refused = validate_setpoint(["gripper"], [1.0], CHANNEL_NAMES, MAX, unwired=("gripper",))
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.UNWIRED
    assert "gripper = 1 Pa: channel 'gripper' is not wired" in str(refused) and "0 Pa only" in str(refused)
    # A set-point giving only the bellows leaves the unwired channel alone.
    kept = validate_setpoint(list(BELLOWS_NAMES), [5.0] * 6, CHANNEL_NAMES, MAX, np.zeros(8), unwired=("gripper",))
    np.testing.assert_array_equal(kept, [5.0] * 6 + [0.0, 0.0])


@PROPERTY
@given(st.lists(st.sampled_from(CHANNEL_NAMES), min_size=1, max_size=8, unique=True),
       st.lists(st.floats(min_value=0.0, max_value=MAX), min_size=8, max_size=8))
def test_what_a_named_set_point_does_not_give_is_kept(names, values):
    # Invariant: an accepted set-point changes exactly the channels it names.
    given_values = values[:len(names)]
    result = validate_setpoint(names, given_values, CHANNEL_NAMES, MAX, CURRENT)
    names_bellows = set(names) & set(BELLOWS_NAMES)
    if names_bellows and names_bellows != set(BELLOWS_NAMES):
        assert isinstance(result, Rejection) and result.reason is RejectReason.MISSING_NAME
        return
    assert not isinstance(result, Rejection)
    by_name = dict(zip(names, given_values))
    for name, value, before in zip(CHANNEL_NAMES, result, CURRENT):
        assert value == by_name.get(name, before)


def test_validator_keeps_the_current_set_point_it_is_given():
    validator = SetpointValidator(CHANNEL_NAMES, MAX, unwired=END_EFFECTOR_NAMES)
    result = validator(list(BELLOWS_NAMES), [3.0] * 6, np.zeros(8))
    np.testing.assert_array_equal(result, [3.0] * 6 + [0.0, 0.0])
    assert isinstance(validator(["rotation"], [3.0]), Rejection)
    assert validator.counters()["rejected_unwired"] == 1


def test_validator_refuses_an_unwired_channel_it_does_not_have():
    with pytest.raises(LimitError, match="unwired channel\\(s\\) wrist"):
        SetpointValidator(CHANNEL_NAMES, MAX, unwired=("wrist",))
