"""robotino_bridge node: the vendor's Compact BHA interface (robotino_msgs) over the suite.

A client written for the vendor's driver (robotino-ros-pkg) runs unchanged against the
simulator or the real terminal. Where the vendor's node serves them (it is not namespaced:
absolute names by default, parameters to move them):
- subscribes `/set_bha_pressures` (robotino_msgs/SetBHAPressures: 8 values, bar, channel
  order) and publishes each as one named set-point on `pressure_setpoint` (source
  "robotino_bridge"): every pressure passes the gateway, which may still refuse it (range,
  owner; its verdict is logged). Another count is refused here with a logged one-line
  error and nothing is sent (the vendor's node drops it silently). As the vendor's daemon
  keeps a command until its client goes away, the bridge repeats the last one (`resend_rate`,
  fresh stamp) while a publisher on `/set_bha_pressures` is still there: a client that
  publishes once holds the arm, and the gateway's watchdog vents once it is gone;
- publishes `/bha_readings` (robotino_msgs/BHAReadings, latched as the vendor's) at every
  `string_pots` reading, with the newest measured pressures (`pressure_topic`) and the
  board's pressure switch and foil pot (`board_sensors`);
- serves `/set_compressor_enabled` (robotino_msgs/SetCompressorsEnabled): on the sim backend
  it calls the simulator's `set_compressors_enabled`; on the CAN backend there is no path to
  the compressors (LPC board outputs, not on the valve terminal): an error is logged, and
  the reply, empty as the vendor's, cannot say so.
The conversions and checks are in bha_ros.robotino_interface.
"""
from __future__ import annotations

from collections.abc import Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.client import Client
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from robotino_msgs.msg import BHAReadings, SetBHAPressures
from robotino_msgs.srv import SetCompressorsEnabled
from std_msgs.msg import Header
from std_srvs.srv import SetBool

from bha_msgs.msg import BellowsPressures, BoardSensors, SetpointStatus, StringPotReadings
from bha_ros.errors import BhaError
from bha_ros.log_throttle import LogThrottle
from bha_ros.names import DEFAULT_NAMESPACE
from bha_ros.nodes.parameters import ParamSpec, declare_all, on_change
from bha_ros.nodes.runner import run_node
from bha_ros.robotino_interface import (
    BRIDGE_SOURCE,
    VENDOR_COMPRESSOR_SERVICE,
    VENDOR_PRESSURES_TOPIC,
    VENDOR_READINGS_TOPIC,
    ReadingsAssembly,
    command_from_vendor,
    compressor_refusal,
)

_FIXED = "read-only: the topics are made at start"

PARAMS = (
    ParamSpec("backend", "sim", "The gateway's backend: sim (compressors in the simulator) or can (no path to "
              "the compressors); read-only", read_only=True, choices=("sim", "can")),
    ParamSpec("pressure_topic", "pressure_readback", "Measured pressures for bha_readings (BellowsPressures, "
              f"all 8 channels); {_FIXED}", read_only=True),
    ParamSpec("readings_topic", VENDOR_READINGS_TOPIC, f"Where the vendor's readings go (BHAReadings); {_FIXED}",
              read_only=True),
    ParamSpec("pressures_topic", VENDOR_PRESSURES_TOPIC, "Where the vendor's commands come from "
              f"(SetBHAPressures); {_FIXED}", read_only=True),
    ParamSpec("compressor_service", VENDOR_COMPRESSOR_SERVICE, "The vendor's compressor service "
              f"(SetCompressorsEnabled); {_FIXED}", read_only=True),
    ParamSpec("simulator_compressor_service", "set_compressors_enabled", "backend sim: the simulator's "
              f"compressor switch (std_srvs/SetBool); {_FIXED}", read_only=True),
    ParamSpec("resend_rate", 10.0, "Rate at which the last vendor command is sent again while its publisher is "
              "still there (the gateway's watchdog needs a stream), Hz; read-only", minimum=2.0, maximum=100.0,
              read_only=True),
    ParamSpec("take_over", False, "Send the vendor's commands with take_over (take the arm from its owner, "
              "e.g. the controller); false: refused by the gateway while another source owns the arm"),
)

# bha_readings as the vendor's ROS 1 node latches it: a late subscriber gets the last one.
_LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class RobotinoBridgeNode(Node):
    def __init__(self) -> None:
        super().__init__("robotino_bridge", namespace=DEFAULT_NAMESPACE)
        self.p = declare_all(self, PARAMS)
        on_change(self, PARAMS, self.p, lambda _changed: None)  # take_over: read at every command
        self.assembly = ReadingsAssembly()
        self.warnings = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        self.counts = {"commands_forwarded": 0, "commands_refused_count": 0, "commands_refused_gateway": 0,
                       "readings_published": 0}
        self.status = (DiagnosticStatus.OK, "waiting for string_pots")
        qos = QoSProfile(depth=10)
        self.pub_setpoint = self.create_publisher(BellowsPressures, "pressure_setpoint", qos)
        self.pub_readings = self.create_publisher(BHAReadings, self.p["readings_topic"], _LATCHED)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        # The vendor's node keeps one command (ROS 1 queue 1): the newest counts.
        self.sub_command = self.create_subscription(SetBHAPressures, self.p["pressures_topic"], self._on_command,
                                                    QoSProfile(depth=1))
        self.last_command: tuple[list[str], list[float]] | None = None
        self.create_timer(1.0 / self.p["resend_rate"], self._resend)
        self.create_subscription(SetpointStatus, "setpoint_status", self._on_status, QoSProfile(depth=20))
        self.create_subscription(BellowsPressures, self.p["pressure_topic"], self._on_pressures, QoSProfile(depth=1))
        self.create_subscription(BoardSensors, "board_sensors", self._on_board, QoSProfile(depth=1))
        self.create_subscription(StringPotReadings, "string_pots", self._on_pots, QoSProfile(depth=1))
        self.create_service(SetCompressorsEnabled, self.p["compressor_service"], self._on_compressors)
        self.sim_compressors: Client | None = None
        if self.p["backend"] == "sim":
            self.sim_compressors = self.create_client(SetBool, self.p["simulator_compressor_service"])
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"vendor interface: {self.pub_readings.topic_name}, "
                               f"{self.p['pressures_topic']}, {self.p['compressor_service']}")

    # --- the vendor's command -> the gateway -------------------------------------------------
    def _on_command(self, msg: SetBHAPressures) -> None:
        try:
            names, pressures_pa = command_from_vendor(list(msg.pressures))
        except BhaError as exc:
            self.counts["commands_refused_count"] += 1
            self._warn("count", str(exc))
            return
        self.last_command = (list(names), pressures_pa)
        self._send(*self.last_command)
        self.counts["commands_forwarded"] += 1

    def _resend(self) -> None:
        if self.last_command is None:
            return
        if self.count_publishers(self.sub_command.topic_name) == 0:
            self.last_command = None  # the client is gone: the watchdog takes over
            return
        self._send(*self.last_command)

    def _send(self, names: list[str], pressures_pa: list[float]) -> None:
        self.pub_setpoint.publish(BellowsPressures(header=Header(stamp=self.get_clock().now().to_msg()),
                                                   names=names, pressures=pressures_pa, source=BRIDGE_SOURCE,
                                                   take_over=bool(self.p["take_over"])))

    def _on_status(self, msg: SetpointStatus) -> None:
        if msg.source == BRIDGE_SOURCE and not msg.accepted:
            self.counts["commands_refused_gateway"] += 1
            self._warn(f"gateway {msg.reason}", f"set_bha_pressures refused by the gateway ({msg.reason}): "
                                                f"{msg.message}")

    # --- the arm's readings -> the vendor's ----------------------------------------------------
    def _on_pressures(self, msg: BellowsPressures) -> None:
        try:
            self.assembly.on_pressures(list(msg.names), list(msg.pressures))
        except BhaError as exc:
            self._warn("pressures", f"{self.p['pressure_topic']}: {exc}")

    def _on_board(self, msg: BoardSensors) -> None:
        try:
            self.assembly.on_board(msg.supply_pressure_low, float(msg.foil_pot_raw_count))
        except BhaError as exc:
            self._warn("board", str(exc))

    def _on_pots(self, msg: StringPotReadings) -> None:
        try:
            r = self.assembly.on_pots(list(msg.names), list(msg.raw_counts))
        except BhaError as exc:
            self._warn("pots", str(exc))
            return
        out = BHAReadings(stamp=msg.header.stamp, pressures=list(r.pressures_bar), pressureSensor=r.pressure_sensor,
                          stringPots=list(r.string_pots), foilPot=r.foil_pot)
        self.pub_readings.publish(out)
        self.counts["readings_published"] += 1
        self.status = ((DiagnosticStatus.OK, "bridging") if r.pressures_bar else
                       (DiagnosticStatus.WARN, f"no complete pressure reading on {self.p['pressure_topic']} yet"))

    # --- the compressors ---------------------------------------------------------------------
    def _on_compressors(self, request: SetCompressorsEnabled.Request,
                        response: SetCompressorsEnabled.Response) -> SetCompressorsEnabled.Response:
        refusal = compressor_refusal(self.p["backend"])
        if refusal is not None or self.sim_compressors is None:
            self.get_logger().error(str(refusal))
            return response
        if not self.sim_compressors.service_is_ready():
            self.get_logger().error(f"set_compressor_enabled: the simulator's "
                                    f"{self.sim_compressors.srv_name} is not available (request ignored)")
            return response
        enable = bool(request.enable)
        future = self.sim_compressors.call_async(SetBool.Request(data=enable))
        future.add_done_callback(lambda f: self._compressors_done(enable, f))
        return response

    def _compressors_done(self, enable: bool, future) -> None:
        reply = future.result()
        if reply is None or not reply.success:
            why = "no reply" if reply is None else reply.message
            self.get_logger().error(f"set_compressor_enabled {enable}: the simulator refused: {why}")
        else:
            self.get_logger().info(f"compressors {'enabled' if enable else 'disabled'}")

    # --- logging, diagnostics ----------------------------------------------------------------
    def _warn(self, reason: str, message: str) -> None:
        self.warnings.warn(reason, message)

    def _publish_diagnostics(self) -> None:
        self.warnings.flush()
        level, message = self.status
        st = DiagnosticStatus(level=level, name=f"{self.get_namespace().rstrip('/')}/robotino_bridge",
                              message=message, values=[KeyValue(key=k, value=str(v)) for k, v in self.counts.items()])
        self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[st]))


def main(args: Sequence[str] | None = None) -> int:
    return run_node("robotino_bridge", RobotinoBridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
