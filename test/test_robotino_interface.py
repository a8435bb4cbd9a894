"""The vendor's Compact BHA interface in bha_ros terms: counts, units, channel order, readings."""
from __future__ import annotations

import pytest

from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.robotino_interface import (
    ReadingsAssembly,
    command_from_vendor,
    compressor_refusal,
    pots_to_vendor,
    pressures_to_vendor,
)


def test_a_vendor_command_becomes_a_named_setpoint_in_pa():
    bar = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    names, pa = command_from_vendor(bar)
    assert names == CHANNEL_NAMES
    assert pa == pytest.approx([v * 1e5 for v in bar])


@pytest.mark.parametrize("count", [0, 6, 7, 9])
def test_a_vendor_command_of_another_count_is_refused_in_one_line(count):
    with pytest.raises(BhaError, match=rf"pressures has {count} values; exactly 8 needed.*nothing sent") as err:
        command_from_vendor([0.1] * count)
    assert "\n" not in str(err.value)


def test_measured_pressures_by_name_come_out_in_channel_order_in_bar():
    shuffled = list(reversed(CHANNEL_NAMES))
    values = {n: 1000.0 * (i + 1) for i, n in enumerate(CHANNEL_NAMES)}
    bar = pressures_to_vendor(shuffled, [values[n] for n in shuffled])
    assert bar == pytest.approx([values[n] / 1e5 for n in CHANNEL_NAMES])
    # Unnamed: full channel order already.
    assert pressures_to_vendor([], [values[n] for n in CHANNEL_NAMES]) == pytest.approx(bar)


def test_measured_pressures_without_the_end_effector_channels_are_refused():
    with pytest.raises(BhaError, match=r"channel\(s\) rotation, gripper missing"):
        pressures_to_vendor(list(BELLOWS_NAMES), [0.0] * 6)
    with pytest.raises(BhaError, match=r"2 names but 3 pressures"):
        pressures_to_vendor(["s1_b1", "s1_b2"], [0.0] * 3)


def test_pots_come_out_raw_in_bellows_order():
    names = list(reversed(BELLOWS_NAMES))
    counts = {n: 500 + i for i, n in enumerate(BELLOWS_NAMES)}
    assert pots_to_vendor(names, [counts[n] for n in names]) == tuple(float(counts[n]) for n in BELLOWS_NAMES)
    with pytest.raises(BhaError, match=r"pot\(s\) s2_b3 missing"):
        pots_to_vendor(list(BELLOWS_NAMES[:5]), [1] * 5)


def test_readings_assemble_the_newest_of_each_input_at_each_pot_reading():
    a = ReadingsAssembly()
    first = a.on_pots(list(BELLOWS_NAMES), [100] * 6)
    # As the vendor's node: the pots publish even before the other inputs have arrived.
    assert (first.pressures_bar, first.pressure_sensor, first.foil_pot) == ((), False, 0.0)
    a.on_pressures(list(CHANNEL_NAMES), [1e4] * 8)
    a.on_board(supply_pressure_low=True, foil_pot_raw_count=312.0)
    r = a.on_pots(list(BELLOWS_NAMES), [101] * 6)
    assert r.pressures_bar == pytest.approx([0.1] * 8)
    assert r.pressure_sensor is True and r.foil_pot == 312.0 and r.string_pots == (101.0,) * 6
    # A reading that lacks channels keeps the last complete one.
    with pytest.raises(BhaError):
        a.on_pressures(list(BELLOWS_NAMES), [2e4] * 6)
    assert a.on_pots(list(BELLOWS_NAMES), [102] * 6).pressures_bar == pytest.approx([0.1] * 8)


def test_the_compressors_are_out_of_reach_only_on_the_can_backend():
    assert compressor_refusal("sim") is None
    assert "no path to them" in compressor_refusal("can")
