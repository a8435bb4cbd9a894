"""channel_values: the bellows (or any wanted channels) out of a message of six or eight
channels, named or in order; anything else is a one-line error naming the topic."""
import pytest

from bha_ros.channel_values import channel_values
from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES

SIX = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


@pytest.mark.parametrize("names, values", [
    ([], SIX),
    ([], SIX + [7.0, 8.0]),
    (list(reversed(BELLOWS_NAMES)), list(reversed(SIX))),
    (["gripper", *BELLOWS_NAMES, "rotation"], [8.0, *SIX, 7.0]),
    ([*BELLOWS_NAMES, "gripper"], SIX + [8.0]),
])
def test_the_bellows_from_six_or_eight_channels(names, values):
    assert channel_values(names, values, "pressure") == SIX


def test_other_wanted_channels_come_in_their_order():
    assert channel_values([], SIX + [7.0, 8.0], "pressure", ("gripper", "rotation")) == [8.0, 7.0]
    assert channel_values([], SIX + [7.0, 8.0], "pressure", CHANNEL_NAMES) == SIX + [7.0, 8.0]


@pytest.mark.parametrize("names, values, message", [
    ([], [0.0] * 7, "pressure: 7 values without names; expected 6 (s1_b1"),
    (list(BELLOWS_NAMES[:5]), [0.0] * 5, "pressure: names ['s1_b1', 's1_b2', 's1_b3', 's2_b1', 's2_b2'] with 5"),
    ([*BELLOWS_NAMES, "wrist"], [0.0] * 7, "expected one value for each of s1_b1"),
    ([*BELLOWS_NAMES, "gripper", "gripper"], [0.0] * 8, "with 8 values"),
    (list(BELLOWS_NAMES), [0.0] * 5, "with 5 values"),
])
def test_anything_else_is_one_line_naming_the_topic(names, values, message):
    with pytest.raises(BhaError) as error:
        channel_values(names, values, "pressure")
    assert message in str(error.value) and "\n" not in str(error.value)
