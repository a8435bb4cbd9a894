"""config/can.yaml and the channel map: the shipped file loads, bad maps and settings are
refused with the file, key and what is allowed."""
from pathlib import Path

import numpy as np
import pytest

from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap, ChannelMapError
from bha_ros.can.settings import load_can_settings
from bha_ros.config_file import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = (ROOT / "config" / "can.yaml").read_text()


def write(tmp_path, text):
    path = tmp_path / "can.yaml"
    path.write_text(text)
    return path


def test_shipped_file_loads_with_documented_defaults():
    settings = load_can_settings(ROOT / "config" / "can.yaml")
    assert (settings.interface, settings.channel) == ("socketcan", "can0")
    assert settings.bitrate == 1_000_000
    assert settings.request_id == 0x601 and settings.reply_id is None
    assert (settings.reply_timeout_s, settings.start_timeout_s, settings.retries) == (0.05, 0.5, 2)
    assert settings.channel_map.as_dict() == DEFAULT_CHANNEL_MAP


def test_default_map_is_the_known_installation():
    assert DEFAULT_CHANNEL_MAP == {"s1_b1": 1, "s1_b2": 2, "s1_b3": 3, "s2_b1": 4, "s2_b2": 5,
                                   "s2_b3": 6, "rotation": 7, "gripper": 8}


def test_permuted_map_routes_pressures():
    # s1_b1 on 8, s2_b3 on 1 (swapped), rotation/gripper unmapped: channel 7 stays at 0 mbar.
    mapping = ChannelMap({"s1_b1": 8, "s1_b2": 2, "s1_b3": 3, "s2_b1": 4, "s2_b2": 5, "s2_b3": 1})
    assert mapping.names == ("s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3")
    terminal = mapping.to_terminal_mbar([150_000, 20_000, 30_000, 40_000, 50_000, 60_000])
    assert terminal == [600, 200, 300, 400, 500, 0, 0, 1500]
    back = mapping.from_terminal_mbar([600, 200, 300, 400, 500, 0, 7, 1500])
    np.testing.assert_array_equal(back, [150_000, 20_000, 30_000, 40_000, 50_000, 60_000])


def test_channel_of_and_unmapped_names():
    mapping = ChannelMap({"s1_b1": 8, "s1_b2": 2, "s1_b3": 3, "s2_b1": 4, "s2_b2": 5, "s2_b3": 1})
    assert mapping.channel_of("s1_b1") == 8
    with pytest.raises(ChannelMapError, match="'gripper' is not mapped"):
        mapping.channel_of("gripper")


def test_pa_rounds_to_the_nearest_mbar():
    mapping = ChannelMap(DEFAULT_CHANNEL_MAP)
    assert mapping.to_terminal_mbar([149, 151, 0, 0, 0, 0, 0, 0])[:2] == [1, 2]


@pytest.mark.parametrize("mapping, message", [
    ({**DEFAULT_CHANNEL_MAP, "gripper": 1}, "s1_b1 and gripper both map to channel 1"),
    ({**DEFAULT_CHANNEL_MAP, "s2_b2": 9}, "channel 9 outside 1..8"),
    ({**DEFAULT_CHANNEL_MAP, "elbow": 8}, "unknown channel name 'elbow'"),
    ({k: v for k, v in DEFAULT_CHANNEL_MAP.items() if k != "s1_b3"}, "bellows s1_b3 not mapped"),
])
def test_bad_maps_are_refused(mapping, message):
    with pytest.raises(ChannelMapError, match=message):
        ChannelMap(mapping)


@pytest.mark.parametrize("old, new, key, message", [
    ("  gripper: 8", "  gripper: 1", "channel_map", "both map to channel 1"),
    ("  s2_b2: 5", "  s2_b2: 0", "channel_map.s2_b2", "must be >= 1"),
    ("  gripper: 8", "  grippr: 8", "channel_map.grippr", "unknown channel name"),
    ("  s1_b1: 1\n", "", "channel_map", "bellows s1_b1 not mapped"),
    ("  reply_id: null", "  reply_id: 0x601", "bus.reply_id", "equals request_id"),
    ("  request_id: 0x601", "  request_id: 0x1601", "bus.request_id", "must be <= 2047"),
    ("unit: bit/s", "unit: kbit/s", "bus.bitrate.unit", "must be given in 'bit/s'"),
    ("  retries: 2", "  retries: 2\n  retry: 3", "link.retry", "unknown key"),
    ("  closed_loop_on: 0x01", "  closed_loop_on: 0x02", "status_bits", "distinct"),
])
def test_bad_settings_name_file_and_key(tmp_path, old, new, key, message):
    assert old in SHIPPED
    path = write(tmp_path, SHIPPED.replace(old, new, 1))
    with pytest.raises(ConfigError, match=message) as info:
        load_can_settings(path)
    assert info.value.key == key
    assert info.value.path == str(path)
