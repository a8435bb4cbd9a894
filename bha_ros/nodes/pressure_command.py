"""pressure_command node: the only gate between set-points and the arm.

Subscribes `pressure_setpoint` (BellowsPressures, by name or in full channel order),
validates it (bha_ros.command.validate), slew-limits it and forwards it to
- backend `sim`: `sim/pressure_command` for the simulator;
- backend `can`: the valve terminal over python-can (closed loop started on activation,
  group set frames for the command, group get polled at `poll_rate`, read-back published on
  `pressure`; on stop: vent, then closed loop off).
A watchdog applies `watchdog_action` (vent by default) when set-points stop for
`watchdog_timeout`. Rejections, trips and CAN link errors are counted on `/diagnostics`.
Private services (one node, one name: /bha/pressure_command/enable is this gateway's
switch, never the controller's): `~/enable` (std_srvs/SetBool: disabled = vented,
set-points refused), `~/vent` (std_srvs/Trigger).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

from bha_msgs.msg import BellowsPressures
from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S, SlewLimiter
from bha_ros.command.validate import HARDWARE_MAX_PRESSURE_PA, Rejection, SetpointValidator
from bha_ros.command.watchdog import Watchdog, WatchdogAction
from bha_ros.errors import BhaError
from bha_ros.log_throttle import LogThrottle
from bha_ros.model.interface import BELLOWS_NAMES
from bha_ros.nodes import DEFAULT_NAMESPACE
from bha_ros.nodes.parameters import ParamSpec, declare_all
from bha_ros.nodes.runner import run_node

PARAMS = (
    ParamSpec("backend", "sim", "Where commands go: sim (the simulator) or can (the valve terminal)",
              read_only=True, choices=("sim", "can")),
    ParamSpec("max_pressure", HARDWARE_MAX_PRESSURE_PA, "Highest accepted set-point, Pa (never above 1.5 bar)",
              minimum=0.0, maximum=HARDWARE_MAX_PRESSURE_PA, read_only=True),
    ParamSpec("slew_rate", DEFAULT_SLEW_RATE_PA_PER_S, "Largest command change per channel, Pa/s "
              "(default 0.5 bar per 50 ms)", minimum=1.0, maximum=1e9, read_only=True),
    ParamSpec("output_rate", 100.0, "Rate at which the slew-limited command is advanced and sent, Hz",
              minimum=1.0, maximum=1000.0, read_only=True),
    ParamSpec("keepalive_rate", 2.0, "Resend an unchanged command at this rate, Hz (sim backend)",
              minimum=0.1, maximum=100.0, read_only=True),
    ParamSpec("watchdog_timeout", 1.0, "No set-point for this long trips the watchdog, s", minimum=0.01,
              maximum=60.0, read_only=True),
    ParamSpec("watchdog_action", "vent", "On a watchdog trip: vent (all 0 Pa) or hold the last command",
              read_only=True, choices=("vent", "hold")),
    ParamSpec("can_config", "", "CAN settings YAML (bus, link, channel map); empty = share/bha_ros/config/can.yaml",
              read_only=True),
    ParamSpec("interface", "", "python-can interface (socketcan, pcan, virtual); empty = from can_config",
              read_only=True),
    ParamSpec("channel", "", "python-can channel (can0, PCAN_USBBUS1, ...); empty = from can_config",
              read_only=True),
    ParamSpec("bitrate", 0, "CAN bit rate, bit/s; 0 = from can_config (1 Mbit/s)", minimum=0,
              maximum=1_000_000, read_only=True),
    ParamSpec("request_id", -1, "Standard id of requests; -1 = from can_config (0x601)", minimum=-1,
              maximum=0x7FF, read_only=True),
    ParamSpec("reply_id", -2, "Standard id of replies; -1 = any id, -2 = from can_config", minimum=-2,
              maximum=0x7FF, read_only=True),
    ParamSpec("poll_rate", 20.0, "Read-back rate of the terminal's pressures, Hz", minimum=0.5, maximum=200.0,
              read_only=True),
)


class PressureCommandNode(Node):
    def __init__(self, can_settings=None, **node_kwargs) -> None:
        """`can_settings` (bha_ros.can.settings.CanSettings) replaces can_config, and
        `node_kwargs` go to rclpy's Node (context, parameter_overrides, namespace): for
        tests and embedding in one process; `ros2 run` passes neither."""
        node_kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__("pressure_command", **node_kwargs)
        self.p = declare_all(self, PARAMS)
        self.names = BELLOWS_NAMES
        self.validator = SetpointValidator(self.names, self.p["max_pressure"])
        self.slew = SlewLimiter(self.p["slew_rate"], channels=len(self.names))
        self.watchdog = Watchdog(self.p["watchdog_timeout"], WatchdogAction.parse(self.p["watchdog_action"]))
        self.target = np.zeros(len(self.names))
        self.sent: np.ndarray | None = None
        self.last_sent_s = -1e9
        self.enabled = True
        self.last_error = ""
        self.rejections = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        qos = QoSProfile(depth=10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        self.terminal = None
        if self.p["backend"] == "can":
            self._open_terminal(can_settings)
            self.pub_readback = self.create_publisher(BellowsPressures, "pressure", qos)
            self.create_timer(1.0 / self.p["poll_rate"], self._poll)
        else:
            self.pub_sim = self.create_publisher(BellowsPressures, "sim/pressure_command", qos)
        self.slew.reset(self.target, self._now())
        self.create_subscription(BellowsPressures, "pressure_setpoint", self._on_setpoint, qos)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.create_service(Trigger, "~/vent", self._on_vent)
        self.create_timer(1.0 / self.p["output_rate"], self._advance)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"backend {self.p['backend']}, max {self.p['max_pressure']:g} Pa, "
                               f"slew {self.p['slew_rate']:g} Pa/s, watchdog {self.p['watchdog_timeout']:g} s "
                               f"-> {self.p['watchdog_action']}")

    # --- CAN backend ----------------------------------------------------------------------
    def _open_terminal(self, settings) -> None:
        from dataclasses import replace

        from bha_ros.can.settings import load_can_settings
        from bha_ros.can.transport import TransportError, ValveTerminalClient
        from bha_ros.nodes.model_files import share_config

        if settings is None:
            settings = load_can_settings(self.p["can_config"] or share_config("can.yaml"))
        changes = {k: self.p[k] for k in ("interface", "channel") if self.p[k]}
        if self.p["bitrate"]:
            changes["bitrate"] = self.p["bitrate"]
        if self.p["request_id"] >= 0:
            changes["request_id"] = self.p["request_id"]
        if self.p["reply_id"] >= -1:
            changes["reply_id"] = None if self.p["reply_id"] == -1 else self.p["reply_id"]
        settings = replace(settings, **changes)
        self.channel_map = settings.channel_map
        try:
            self.terminal = ValveTerminalClient.from_settings(settings)
        except Exception as exc:  # python-can raises many types for a missing adapter
            raise BhaError(f"cannot open CAN bus {settings.interface}:{settings.channel}: {exc}") from None
        try:
            self.terminal.start_closed_loop()
        except TransportError as exc:
            self.terminal.close()
            raise BhaError(f"valve terminal on {settings.interface}:{settings.channel} did not start its "
                           f"closed loop: {exc}") from None
        self.get_logger().info(f"valve terminal closed loop on ({settings.interface}:{settings.channel}, "
                               f"request id 0x{settings.request_id:03X})")

    def _poll(self) -> None:
        from bha_ros.can.transport import TransportError

        try:
            mbar = self.terminal.get_pressures_mbar()
        except TransportError as exc:
            self.last_error = f"read-back failed: {exc}"
            return
        by_name = dict(zip(self.channel_map.names, self.channel_map.from_terminal_mbar(mbar)))
        msg = BellowsPressures(header=Header(stamp=self.get_clock().now().to_msg()), names=list(self.names),
                               pressures=[float(by_name[n]) for n in self.names])
        self.pub_readback.publish(msg)

    # --- command path ---------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_setpoint(self, msg: BellowsPressures) -> None:
        if not self.enabled:
            self.validator.rejected["disabled"] += 1
            self.rejections.warn("disabled", "set-point refused: gateway disabled (call ~/enable)")
            return
        result = self.validator(list(msg.names), list(msg.pressures))
        if isinstance(result, Rejection):
            self.rejections.warn(result.reason.value, f"set-point rejected ({result.reason.value}): "
                                 f"{result.message}; last valid command stays in force")
            return
        now = self._now()
        if self.watchdog.feed(now):
            self.get_logger().info("set-points again: watchdog cleared")
        self.target = result
        self._advance()

    def _advance(self) -> None:
        now = self._now()
        if self.watchdog.check(now) and self.watchdog.action is WatchdogAction.VENT and np.any(self.target):
            self.get_logger().warning(f"no set-point for {self.watchdog.timeout_s:g} s: venting")
            self.target = np.zeros(len(self.names))
        out = self.slew.update(self.target, now)
        changed = self.sent is None or not np.array_equal(out, self.sent)
        keepalive = now - self.last_sent_s >= 1.0 / self.p["keepalive_rate"]
        if changed or (keepalive and self.terminal is None):
            self._forward(out, now)

    def _forward(self, pressures_pa: np.ndarray, now: float) -> None:
        if self.terminal is not None:
            from bha_ros.can.transport import TransportError

            try:
                by_name = dict(zip(self.names, pressures_pa))
                # Mapped channels beyond the bellows (rotation, gripper) stay vented.
                mapped = [by_name.get(n, 0.0) for n in self.channel_map.names]
                self.terminal.set_pressures_mbar(self.channel_map.to_terminal_mbar(mapped))
            except TransportError as exc:
                self.last_error = f"set failed: {exc}"
                return
        else:
            self.pub_sim.publish(BellowsPressures(header=Header(stamp=self.get_clock().now().to_msg()),
                                                  names=list(self.names),
                                                  pressures=[float(v) for v in pressures_pa]))
        self.sent = pressures_pa
        self.last_sent_s = now

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.enabled = bool(request.data)
        if not self.enabled:
            self.target = np.zeros(len(self.names))
            self._advance()
        response.success, response.message = True, "enabled" if self.enabled else "disabled and venting"
        return response

    def _on_vent(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.target = np.zeros(len(self.names))
        self._advance()
        response.success, response.message = True, "venting (slew-limited to 0 Pa)"
        return response

    # --- diagnostics and stop -------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        self.rejections.flush()
        now = self._now()
        values = {**self.validator.counters(), **self.watchdog.counters()}
        values["rejected_disabled"] = self.validator.rejected["disabled"]
        age = self.watchdog.age_s(now)
        values["setpoint_age_s"] = "" if age is None else f"{age:.3f}"
        level, message = DiagnosticStatus.OK, "ok"
        if self.terminal is not None:
            values.update(self.terminal.counters.as_dict())
            if self.last_error:
                level, message = DiagnosticStatus.ERROR, self.last_error
                self.last_error = ""
        if self.watchdog.tripped and level == DiagnosticStatus.OK:
            level, message = DiagnosticStatus.WARN, f"watchdog tripped: {self.watchdog.action.value}"
        if not self.enabled and level == DiagnosticStatus.OK:
            level, message = DiagnosticStatus.WARN, "disabled (vented)"
        st = DiagnosticStatus(level=level, name=f"{self.get_namespace().rstrip('/')}/pressure_command",
                              message=message, hardware_id=self.p["backend"])
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        st.values.append(KeyValue(key="command_pa", value=" ".join(f"{v:.0f}" for v in self.slew.output)))
        self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[st]))

    def close(self) -> None:
        """On every stop: the terminal is vented and its closed loop stopped (CAN backend)."""
        if self.terminal is not None:
            try:
                self.terminal.close()
                self.get_logger().info("valve terminal vented, closed loop off")
            except BhaError as exc:
                self.get_logger().error(f"shutdown of the valve terminal failed: {exc}")
            self.terminal = None


def main(args: Sequence[str] | None = None) -> int:
    return run_node("pressure_command", PressureCommandNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
