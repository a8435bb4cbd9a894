"""The vendor's Compact BHA interface (robotino_msgs) in bha_ros terms (pure: no rclpy).

The vendor's driver (robotino-ros-pkg's CompactBHAROS) speaks bar and fixed-length arrays:
`SetBHAPressures.pressures` holds 8 values in channel order (bha_ros.names.CHANNEL_NAMES:
the six bellows, rotation, gripper), `BHAReadings` the 8 measured pressures, the pressure
switch, the 6 string pots and the foil pot, published at every string pot reading. The
vendor's node ignores a command of another length without a word; `command_from_vendor`
refuses it with a one-line error instead. The range of each value is the gateway's to judge
(every pressure passes it), so only the count and the unit are handled here.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.units import PA_PER_BAR

# The set-point source name of the bridge (the gateway's one-owner rule, docs/safety.md).
BRIDGE_SOURCE = "robotino_bridge"
# Where the vendor's node serves its interface: it is not namespaced, so neither are these.
VENDOR_READINGS_TOPIC = "/bha_readings"
VENDOR_PRESSURES_TOPIC = "/set_bha_pressures"
VENDOR_COMPRESSOR_SERVICE = "/set_compressor_enabled"


@dataclass(frozen=True)
class VendorReadings:
    """One BHAReadings message's fields: pressures bar (CHANNEL_NAMES order, empty until the
    first complete pressure reading), pressure switch, raw pot counts (BELLOWS_NAMES order),
    raw foil pot count."""

    pressures_bar: tuple[float, ...]
    pressure_sensor: bool
    string_pots: tuple[float, ...]
    foil_pot: float


def command_from_vendor(pressures_bar: Sequence[float]) -> tuple[tuple[str, ...], list[float]]:
    """A SetBHAPressures command as a named set-point: (CHANNEL_NAMES, pressures Pa).

    Raises:
        BhaError: not exactly one value per channel (the message names the count and the order).
    """
    if len(pressures_bar) != len(CHANNEL_NAMES):
        raise BhaError(f"set_bha_pressures: pressures has {len(pressures_bar)} values; exactly "
                       f"{len(CHANNEL_NAMES)} needed, bar, in channel order ({', '.join(CHANNEL_NAMES)}): "
                       "nothing sent")
    return CHANNEL_NAMES, [float(v) * PA_PER_BAR for v in pressures_bar]


def pressures_to_vendor(names: Sequence[str], pressures_pa: Sequence[float]) -> tuple[float, ...]:
    """Measured pressures by name (Pa) as the vendor's 8 values in channel order, bar.

    `names` empty means the values are in full channel order already (bha_msgs/BellowsPressures).

    Raises:
        BhaError: a channel is missing, or the counts do not match.
    """
    if not names:
        names = CHANNEL_NAMES[:len(pressures_pa)]
    if len(names) != len(pressures_pa):
        raise BhaError(f"pressure reading: {len(names)} names but {len(pressures_pa)} pressures")
    by_name = dict(zip(names, pressures_pa))
    missing = [n for n in CHANNEL_NAMES if n not in by_name]
    if missing:
        raise BhaError(f"pressure reading: channel(s) {', '.join(missing)} missing; the vendor's readings "
                       f"hold all {len(CHANNEL_NAMES)} ({', '.join(CHANNEL_NAMES)})")
    return tuple(float(by_name[n]) / PA_PER_BAR for n in CHANNEL_NAMES)


def pots_to_vendor(names: Sequence[str], raw_counts: Sequence[int]) -> tuple[float, ...]:
    """The pot driver's raw counts by name as the vendor's 6 string pot readings (BELLOWS_NAMES order).

    Raises:
        BhaError: a bellows' pot is missing, or the counts do not match.
    """
    if len(names) != len(raw_counts):
        raise BhaError(f"string_pots: {len(names)} names but {len(raw_counts)} raw counts")
    by_name = dict(zip(names, raw_counts))
    missing = [n for n in BELLOWS_NAMES if n not in by_name]
    if missing:
        raise BhaError(f"string_pots: pot(s) {', '.join(missing)} missing; the vendor's readings hold "
                       f"all {len(BELLOWS_NAMES)} ({', '.join(BELLOWS_NAMES)})")
    return tuple(float(by_name[n]) for n in BELLOWS_NAMES)


class ReadingsAssembly:
    """Collects the latest pressures and board signals; every pot reading makes one VendorReadings.

    As the vendor's node: the pots' event publishes, with whatever else has arrived by then
    (pressures empty, switch False and foil pot 0 until their first reading).
    """

    def __init__(self) -> None:
        self.pressures_bar: tuple[float, ...] = ()
        self.pressure_sensor = False
        self.foil_pot = 0.0

    def on_pressures(self, names: Sequence[str], pressures_pa: Sequence[float]) -> None:
        """A measured pressure reading (raises BhaError if it lacks a channel; the last one stays)."""
        self.pressures_bar = pressures_to_vendor(names, pressures_pa)

    def on_board(self, supply_pressure_low: bool, foil_pot_raw_count: float) -> None:
        """The board's signals: the pressure switch and the foil pot's raw reading."""
        if not math.isfinite(foil_pot_raw_count):
            raise BhaError(f"board_sensors: foil_pot_raw_count = {foil_pot_raw_count}: must be finite")
        self.pressure_sensor = bool(supply_pressure_low)
        self.foil_pot = float(foil_pot_raw_count)

    def on_pots(self, names: Sequence[str], raw_counts: Sequence[int]) -> VendorReadings:
        """A string pot reading: the readings to publish now (raises BhaError if it lacks a pot)."""
        return VendorReadings(self.pressures_bar, self.pressure_sensor, pots_to_vendor(names, raw_counts),
                              self.foil_pot)


def compressor_refusal(backend: str) -> str | None:
    """Why `set_compressor_enabled` cannot act on `backend` (None: it can).

    The compressors are outputs of the Robotino's LPC board, not of the CAN valve terminal:
    on the CAN backend no path reaches them. The simulator has them (its
    set_compressors_enabled service).
    """
    if backend == "can":
        return ("set_compressor_enabled: the compressors are outputs of the Robotino's LPC board, not of the "
                "CAN valve terminal: the CAN backend has no path to them (request ignored; the vendor's reply "
                "is empty, so the caller cannot be told)")
    return None
