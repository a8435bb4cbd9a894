"""The simulator's sensor outputs: what the arm's own sensors would report.

Publishes `pressure_readback` (BellowsPressures: the valve terminal's read-back of every
channel, whole mbar, at its polling rate, noisy and delayed), `string_pots`
(StringPotReadings: raw 10-bit counts and calibrated lengths, as a pot driver publishes them)
and `board_sensors` (BoardSensors: the foil pot, raw and calibrated, and the supply-pressure
switch, at the pots' rate: the board streams them together). The models are in
bha_ros.sensors; this only declares the `sensors.*` parameters and wires them to topics.
Ground truth stays on the simulator's other topics (arm_state, tip_pose, pressure).
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Header

from bha_msgs.msg import BellowsPressures, BoardSensors, StringPotReadings
from bha_ros.errors import BhaError
from bha_ros.model.air_supply import AirSupply
from bha_ros.names import BELLOWS_NAMES
from bha_ros.nodes.parameters import ParamSpec
from bha_ros.sensors.calibration_file import load_foil_pot_calibration, load_pot_calibration
from bha_ros.sensors.foil_pot import FoilPot, FoilPotSpec
from bha_ros.sensors.pressure_readback import PressureReadback, PressureReadbackSpec
from bha_ros.sensors.string_pots import PotSensorSpec, StringPots
from bha_ros.share import share_config
from bha_ros.snapshot import ArmSnapshot

SENSOR_PARAMS = (
    ParamSpec("sensors.pressure.enabled", True, "Publish the terminal-like read-back on pressure_readback",
              read_only=True),
    ParamSpec("sensors.pressure.rate", 20.0, "Read-back rate, Hz (default: the vendor daemon polls every 50 ms)",
              minimum=0.1, maximum=1000.0, read_only=True),
    ParamSpec("sensors.pressure.resolution", 1.0, "Read-back resolution, mbar (default: integer mbar on the wire)",
              minimum=0.001, maximum=1000.0, read_only=True),
    ParamSpec("sensors.pressure.noise", 2.0, "Read-back noise standard deviation, mbar (estimate)",
              minimum=0.0, maximum=1000.0, read_only=True),
    ParamSpec("sensors.pressure.delay", 0.02, "Age of the reported pressure, s (estimate)",
              minimum=0.0, maximum=2.0, read_only=True),
    ParamSpec("sensors.pots.enabled", True, "Publish the string pots on string_pots", read_only=True),
    ParamSpec("sensors.pots.rate", 20.0, "Pot reading rate, Hz (default: the LPC board streams every 50 ms)",
              minimum=0.1, maximum=1000.0, read_only=True),
    ParamSpec("sensors.pots.noise", 0.5, "Pot noise standard deviation, ADC counts (estimate)",
              minimum=0.0, maximum=100.0, read_only=True),
    ParamSpec("sensors.pots.delay", 0.0, "Age of the pot reading, s (estimate)", minimum=0.0, maximum=2.0,
              read_only=True),
    ParamSpec("sensors.pots.saturate", True, "Clip counts at the ADC's ends (0 and 1023)", read_only=True),
    ParamSpec("sensors.pots.calibration", "", "Pot calibration YAML; empty = share/bha_ros/config/string_pots.yaml",
              read_only=True),
    ParamSpec("sensors.board.enabled", True, "Publish the foil pot and the supply switch on board_sensors "
              "(at sensors.pots.rate)", read_only=True),
    ParamSpec("sensors.board.foil_pot_noise", 0.5, "Foil pot noise standard deviation, ADC counts (estimate)",
              minimum=0.0, maximum=100.0, read_only=True),
    ParamSpec("sensors.board.foil_pot_calibration", "", "Foil pot calibration YAML; empty = "
              "share/bha_ros/config/foil_pot.yaml (assumed: a flex sensor along a finger)", read_only=True),
    ParamSpec("sensors.seed", 0, "Seed of the sensor noise (reproducible runs)", minimum=0, maximum=2**31 - 1,
              read_only=True),
)


class SimulatedSensors:
    """Offer every published snapshot; publishes whenever a sensor's reading is due."""

    def __init__(self, node: Node, p: dict, names: tuple[str, ...]) -> None:
        """`names`: the channels of the pressure read-back (the model's, bellows first)."""
        self.names = names
        seed = int(p["sensors.seed"])
        qos = QoSProfile(depth=10)
        self.readback: PressureReadback | None = None
        self.pots: StringPots | None = None
        self.foil_pot: FoilPot | None = None
        self._foil_pot_counts: int | None = None
        self._last_time: float | None = None
        try:
            if p["sensors.pressure.enabled"]:
                readback_spec = PressureReadbackSpec(p["sensors.pressure.rate"], p["sensors.pressure.resolution"],
                                                     p["sensors.pressure.noise"], p["sensors.pressure.delay"])
                self.readback = PressureReadback(readback_spec, seed=seed)
                self.pub_readback = node.create_publisher(BellowsPressures, "pressure_readback", qos)
            if p["sensors.pots.enabled"]:
                path = p["sensors.pots.calibration"] or share_config("string_pots.yaml")
                calibration = load_pot_calibration(path)
                if calibration.names != BELLOWS_NAMES:
                    raise BhaError(f"sensors.pots.calibration {path}: pots {calibration.names} do not match "
                                   f"the bellows {BELLOWS_NAMES}")
                pot_spec = PotSensorSpec(p["sensors.pots.rate"], p["sensors.pots.noise"], p["sensors.pots.delay"],
                                         p["sensors.pots.saturate"])
                self.pots = StringPots(calibration, pot_spec, seed=seed + 1)
                self.pub_pots = node.create_publisher(StringPotReadings, "string_pots", qos)
            if p["sensors.board.enabled"]:
                path = p["sensors.board.foil_pot_calibration"] or share_config("foil_pot.yaml")
                foil_spec = FoilPotSpec(p["sensors.pots.rate"], p["sensors.board.foil_pot_noise"],
                                        p["sensors.pots.delay"])
                self.foil_pot = FoilPot(load_foil_pot_calibration(path), foil_spec, seed=seed + 2)
                self.pub_board = node.create_publisher(BoardSensors, "board_sensors", qos)
        except ValueError as exc:
            raise BhaError(f"sensors: {exc}") from None

    def offer(self, header: Header, snap: ArmSnapshot, pressures_pa: np.ndarray, gripper_opening_m: float,
              supply: AirSupply) -> None:
        """The state just published: the channels' pressures (Pa, `names` order), the true
        gripper opening (m) and the supply."""
        t = snap.time_s
        if self._last_time is not None and t < self._last_time:
            # The simulation was reset: the sensors start over with it.
            for sensor in (self.readback, self.pots, self.foil_pot):
                if sensor is not None:
                    sensor.reset()
        self._last_time = t
        if self.foil_pot is not None:
            foil_counts = self.foil_pot.offer(t, gripper_opening_m)
            if foil_counts is not None:
                self._foil_pot_counts = foil_counts
                self.publish_board(header, supply)
        if self.readback is not None:
            reading = self.readback.offer(t, pressures_pa)
            if reading is not None:
                self.pub_readback.publish(BellowsPressures(header=header, names=list(self.names),
                                                           pressures=[float(v) for v in reading]))
        if self.pots is not None:
            counts = self.pots.offer(t, snap.bellows_lengths_m)
            if counts is not None:
                lengths = self.pots.calibration.lengths_m(counts)
                self.pub_pots.publish(StringPotReadings(header=header, names=list(self.pots.calibration.names),
                                                        raw_counts=[int(c) for c in counts],
                                                        lengths=[float(v) for v in lengths]))

    def publish_board(self, header: Header, supply: AirSupply) -> None:
        """board_sensors now: the latest foil pot reading with the supply's present state."""
        if self.foil_pot is None or self._foil_pot_counts is None:
            return
        calibration = self.foil_pot.calibration
        counts = self._foil_pot_counts
        self.pub_board.publish(BoardSensors(
            header=header, foil_pot_raw_count=counts, foil_pot_voltage=calibration.volts(counts),
            gripper_opening=calibration.opening_m(counts), supply_pressure_low=supply.supply_pressure_low,
            compressors_enabled=supply.compressors_enabled))
