"""Picking the six bellows out of a pressure message with six or eight channels (pure)."""
import numpy as np
import pytest

from bha_ros.channels import bellows_values
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES


def test_named_in_any_order_with_or_without_the_end_effector():
    values = np.arange(8.0)
    assert np.array_equal(bellows_values(CHANNEL_NAMES, values), np.arange(6.0))
    shuffled = [CHANNEL_NAMES[i] for i in (7, 2, 0, 6, 5, 1, 4, 3)]
    assert np.array_equal(bellows_values(shuffled, [7, 2, 0, 6, 5, 1, 4, 3]), np.arange(6.0))
    assert np.array_equal(bellows_values(BELLOWS_NAMES[::-1], np.arange(6.0)[::-1]), np.arange(6.0))


def test_unnamed_six_or_eight_in_channel_order():
    assert np.array_equal(bellows_values([], np.arange(8.0)), np.arange(6.0))
    assert np.array_equal(bellows_values([], np.arange(6.0)), np.arange(6.0))


@pytest.mark.parametrize("names, values, match", [
    ([], [0.0] * 7, "7 values without names"),
    (list(BELLOWS_NAMES[:5]) + ["rotation"], [0.0] * 6, "need each of"),
    (list(BELLOWS_NAMES) + ["elbow"], [0.0] * 7, "need each of"),
    (list(BELLOWS_NAMES) + ["s1_b1"], [0.0] * 7, "need each of"),
    (list(BELLOWS_NAMES), [0.0] * 5, "6 names but 5 values"),
])
def test_bad_messages_are_refused_in_one_line(names, values, match):
    with pytest.raises(ValueError, match=match):
        bellows_values(names, values)
