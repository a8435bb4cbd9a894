"""Which valve-terminal channel (1..8) drives which bellows of the arm.

The wiring differs between installations (the vendor's own software permutes channels twice),
so the map is configuration: it is read from config/can.yaml and checked here. The six bending
bellows must all be mapped; ``rotation`` and ``gripper`` (the end effector's two channels) are
optional. Terminal channels that no name maps to are always commanded to 0 mbar (vented).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from bha_ros.can.codec import TERMINAL_CHANNELS
from bha_ros.config_file import Section
from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, END_EFFECTOR_NAMES
from bha_ros.units import PA_PER_MBAR

OPTIONAL_NAMES: tuple[str, ...] = END_EFFECTOR_NAMES
KNOWN_NAMES: tuple[str, ...] = CHANNEL_NAMES

# One known installation (installation-specific): section 1 on channels 1-3, section 2 on
# 4-6, rotation on 7, gripper rotation on 8. Check yours before connecting the arm.
DEFAULT_CHANNEL_MAP: dict[str, int] = {name: i + 1 for i, name in enumerate(KNOWN_NAMES)}


class ChannelMapError(BhaError):
    """A channel map that is not a one-to-one map of known names onto channels 1..8."""


class ChannelMap:
    """A validated one-to-one map from channel names to terminal channels 1..8.

    ``names`` lists the mapped names in the arm's full channel order (the six bellows, then
    the optional channels present); arrays passed in or returned follow that order.
    """

    def __init__(self, mapping: Mapping[str, int]) -> None:
        problem = _problem(mapping)
        if problem:
            raise ChannelMapError(f"channel map: {problem}")
        self.names: tuple[str, ...] = tuple(n for n in KNOWN_NAMES if n in mapping)
        self._channel = {n: int(mapping[n]) for n in self.names}

    @classmethod
    def from_config(cls, parent: Section, key: str = "channel_map") -> ChannelMap:
        """Read the ``name: channel`` mapping under ``key`` of a config section.

        Raises:
            ConfigError: naming the file and key of the first bad entry.
        """
        section = parent.section(key)
        data = parent.raw(key)
        mapping: dict[str, int] = {}
        for name in data:
            if name not in KNOWN_NAMES:
                raise section.error(str(name), f"unknown channel name; known: {', '.join(KNOWN_NAMES)}")
            mapping[name] = section.integer(name, minimum=1, maximum=TERMINAL_CHANNELS)
        problem = _problem(mapping)
        if problem:
            raise section.error(None, problem)
        return cls(mapping)

    def channel_of(self, name: str) -> int:
        """Terminal channel (1..8) of a mapped name."""
        if name not in self._channel:
            raise ChannelMapError(f"channel {name!r} is not mapped; mapped: {', '.join(self.names)}")
        return self._channel[name]

    def as_dict(self) -> dict[str, int]:
        return dict(self._channel)

    def to_terminal_mbar(self, pressures_pa: Sequence[float]) -> list[int]:
        """Eight integer mbar set-points in terminal order 1..8 from pressures (Pa) in
        ``names`` order; unmapped terminal channels get 0. Rounds to the nearest mbar (the
        wire's resolution)."""
        values = np.asarray(pressures_pa, dtype=float)
        if values.shape != (len(self.names),):
            raise ChannelMapError(f"expected {len(self.names)} pressures ({', '.join(self.names)}), "
                                  f"got shape {values.shape}")
        out = [0] * TERMINAL_CHANNELS
        for name, pa in zip(self.names, values):
            out[self._channel[name] - 1] = int(round(pa / PA_PER_MBAR))
        return out

    def from_terminal_mbar(self, terminal_mbar: Sequence[int]) -> np.ndarray:
        """Pressures (Pa) in ``names`` order from eight read-back values (mbar, order 1..8)."""
        if len(terminal_mbar) != TERMINAL_CHANNELS:
            raise ChannelMapError(f"expected {TERMINAL_CHANNELS} terminal values, "
                                  f"got {len(terminal_mbar)}")
        return np.array([terminal_mbar[self._channel[n] - 1] * PA_PER_MBAR for n in self.names])


def _problem(mapping: Mapping[str, int]) -> str | None:
    unknown = [n for n in mapping if n not in KNOWN_NAMES]
    if unknown:
        return f"unknown channel name {unknown[0]!r}; known: {', '.join(KNOWN_NAMES)}"
    missing = [n for n in BELLOWS_NAMES if n not in mapping]
    if missing:
        return f"bellows {', '.join(missing)} not mapped; all of {', '.join(BELLOWS_NAMES)} must be"
    owner: dict[int, str] = {}
    for name, channel in mapping.items():
        if isinstance(channel, bool) or not isinstance(channel, (int, np.integer)):
            return f"{name}: channel {channel!r} is not an integer"
        if not 1 <= channel <= TERMINAL_CHANNELS:
            return f"{name}: channel {channel} outside 1..{TERMINAL_CHANNELS}"
        if channel in owner:
            return (f"{owner[channel]} and {name} both map to channel {channel}; "
                    f"each channel drives one bellows")
        owner[channel] = name
    return None
