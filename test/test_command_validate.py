"""Set-point validation: by name or in full order, every way a set-point can be wrong is
refused with its own reason, and max_pressure can never exceed the hardware's 1.5 bar."""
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
from bha_ros.names import BELLOWS_NAMES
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
    ([], [0.0] * 5, RejectReason.COUNT, "5 pressures without names; full channel order needs 6"),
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
