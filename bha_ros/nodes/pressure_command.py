"""pressure_command node: the only gate between set-points and the arm.

The behaviour is `bha_ros.command.gateway.Gateway` (validation, stamp age, enable/vent,
watchdog, slew limit, when to forward); this node wires it to ROS and to a backend, as a
managed (lifecycle) node (see `PressureCommandNode`):
- backend `sim`: commands go to `sim/pressure_command` for the simulator (with keep-alive);
- backend `can`: the valve terminal over python-can. On activation the closed loop is switched
  on and the terminal vented before any set-point is forwarded; all bus I/O then runs in
  `bha_ros.can.link.TerminalLink`'s worker thread (never in a callback here), which also
  restarts a terminal whose closed loop went off; read-back is published on `pressure`; on
  deactivation and every stop: vent, then closed loop off.
Rejections, watchdog trips, lifecycle and link state and CAN errors are on `/diagnostics`.
Private services (one node, one name: /bha/pressure_command/enable is this gateway's switch,
never the controller's): `~/enable` (std_srvs/SetBool: disabled = vented, set-points
refused; enabling also re-arms a CAN link that gave up), `~/vent` (std_srvs/Trigger), and
the lifecycle services.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import QoSProfile
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

from bha_msgs.msg import BellowsPressures
from bha_ros.command.gateway import DEFAULT_MAX_SETPOINT_AGE_S, Gateway, GatewayConfig, NoticeLevel
from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S
from bha_ros.command.validate import FUTURE_TOLERANCE_S, Rejection
from bha_ros.command.watchdog import WatchdogAction
from bha_ros.errors import BhaError
from bha_ros.log_throttle import LogThrottle
from bha_ros.names import BELLOWS_NAMES, DEFAULT_NAMESPACE
from bha_ros.nodes.parameters import ParamSpec, declare_all, on_change
from bha_ros.nodes.runner import run_node
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

if TYPE_CHECKING:  # imported when the CAN backend is configured: python-can is optional
    from bha_ros.can.channel_map import ChannelMap
    from bha_ros.can.link import TerminalLink
    from bha_ros.can.transport import ValveTerminalClient

SETPOINT_QUEUE_DEPTH = 100  # set-points the reader holds for a stalled node (1 s at 100 Hz)

# Declared after `backend`, whose value decides the default (the table shows the sim one).
AUTOSTART = ParamSpec("autostart", True, "Configure and activate at start (managed node); default true with "
                      "backend sim, false with can (then: bha lifecycle)", read_only=True)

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
    ParamSpec("watchdog_timeout", 1.0, "No set-point for this long trips the watchdog, s (changeable at run "
              "time)", minimum=0.01, maximum=60.0),
    ParamSpec("max_setpoint_age", DEFAULT_MAX_SETPOINT_AGE_S,
              "Refuse set-points stamped longer ago than this, s, by this node's clock (simulated "
              f"with use_sim_time), or over {FUTURE_TOLERANCE_S:g} s ahead; stamp 0 = now; 0 = off",
              minimum=0.0, maximum=3600.0, read_only=True),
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
    AUTOSTART,
)


def _link_level(state) -> int:
    from bha_ros.can.link import LinkState

    return {LinkState.RUNNING: DiagnosticStatus.OK, LinkState.FAILED: DiagnosticStatus.ERROR,
            LinkState.CLOSED: DiagnosticStatus.ERROR}.get(state, DiagnosticStatus.WARN)


class PressureCommandNode(LifecycleNode):
    """The gateway as a managed (lifecycle) node.

    unconfigured --configure--> inactive: the backend is opened (CAN: the bus);
    inactive --activate--> active: CAN: closed loop on, vented, link started; set-points are
    taken and forwarded; deactivate: vent at once (CAN: and closed loop off), set-points
    refused (reason inactive); cleanup / shutdown: vented and the backend closed.
    With ``autostart`` the node configures and activates itself at start; a failure then
    ends the node with one line.
    """

    def __init__(self, can_settings=None, **node_kwargs) -> None:
        """`can_settings` (bha_ros.can.settings.CanSettings) replaces can_config, and
        `node_kwargs` go to rclpy's Node (context, parameter_overrides, namespace): for
        tests and embedding in one process; `ros2 run` passes neither."""
        node_kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__("pressure_command", **node_kwargs)
        self.p = declare_all(self, tuple(spec for spec in PARAMS if spec is not AUTOSTART), later=(AUTOSTART,))
        backend_can = self.p["backend"] == "can"
        self.p.update(declare_all(self, (replace(AUTOSTART, default=not backend_can),)))
        self.names = BELLOWS_NAMES
        self._can_settings = can_settings
        self.gateway = Gateway(GatewayConfig(
            channel_names=self.names, max_pressure_pa=self.p["max_pressure"],
            slew_rate_pa_per_s=self.p["slew_rate"], watchdog_timeout_s=self.p["watchdog_timeout"],
            watchdog_action=WatchdogAction.parse(self.p["watchdog_action"]),
            # The CAN terminal holds its set-point; the simulator is kept alive by resends.
            keepalive_period_s=None if backend_can else 1.0 / self.p["keepalive_rate"],
            max_setpoint_age_s=self.p["max_setpoint_age"]), self._now(), active=False)
        on_change(self, PARAMS, self.p, self._apply_parameters)
        self.terminal: ValveTerminalClient | None = None
        self.link: TerminalLink | None = None
        self.channel_map: ChannelMap | None = None
        self._transition_error = ""
        self.rejections = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        qos = QoSProfile(depth=10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        if backend_can:
            self.pub_readback = self.create_publisher(BellowsPressures, "pressure", qos)
            self.create_timer(1.0 / self.p["poll_rate"], self._publish_readback)
        else:
            self.pub_sim = self.create_publisher(BellowsPressures, "sim/pressure_command", qos)
        # Subscribed in every state: while not active, set-points are refused and counted. The
        # reader keeps 100 (1 s of a 100 Hz sender), so set-points that arrive while the node is
        # stalled wait and are judged by their stamp (max_setpoint_age), not dropped unseen.
        self.create_subscription(BellowsPressures, "pressure_setpoint", self._on_setpoint,
                                 QoSProfile(depth=SETPOINT_QUEUE_DEPTH))
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.create_service(Trigger, "~/vent", self._on_vent)
        self.create_timer(1.0 / self.p["output_rate"], self._advance)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"backend {self.p['backend']}, max {self.p['max_pressure']:g} Pa, "
                               f"slew {self.p['slew_rate']:g} Pa/s, watchdog {self.p['watchdog_timeout']:g} s "
                               f"-> {self.p['watchdog_action']}")
        if self.p["autostart"]:
            for trigger in (self.trigger_configure, self.trigger_activate):
                if trigger() != TransitionCallbackReturn.SUCCESS:
                    self.close()
                    raise BhaError(self._transition_error or "start-up transition failed")
        else:
            self.get_logger().info("waiting to be configured and activated (bha lifecycle)")

    # --- lifecycle ------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.p["backend"] == "can":
            try:
                self._open_terminal(self._can_settings)
            except BhaError as exc:
                return self._failed("configure", exc)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.terminal is not None:
            try:
                self._start_terminal()
            except BhaError as exc:
                return self._failed("activate", exc)
        self.gateway.activate(self._now())
        self._advance()
        self.get_logger().info("active: set-points are forwarded")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_forwarding()
        self.get_logger().info("inactive: vented, set-points refused")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close()
        return TransitionCallbackReturn.SUCCESS

    def _failed(self, transition: str, exc: BhaError) -> TransitionCallbackReturn:
        self._transition_error = str(exc)
        self.get_logger().error(f"{transition} failed: {exc}")
        return TransitionCallbackReturn.FAILURE

    def _stop_forwarding(self) -> None:
        """Vent now (no ramp) and stop forwarding; CAN: also switch the closed loop off."""
        if not self.gateway.active:
            return
        vent = self.gateway.deactivate(self._now())
        if self.link is not None:
            self.link.stop()
            self.link = None
            try:
                self._can()[0].vent_and_stop()
            except BhaError as exc:
                self.get_logger().error(f"venting the valve terminal failed: {exc}")
        elif self.terminal is None:
            self._forward(vent, self._now())

    # --- CAN backend ----------------------------------------------------------------------
    def _open_terminal(self, settings) -> None:
        from bha_ros.can.settings import load_can_settings
        from bha_ros.can.transport import TransportError, ValveTerminalClient
        from bha_ros.share import share_config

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
        self._where = f"{settings.interface}:{settings.channel}, request id 0x{settings.request_id:03X}"
        try:
            self.terminal = ValveTerminalClient.from_settings(settings)
        except TransportError as exc:  # open_bus turns python-can's many error types into this
            raise BhaError(f"cannot open CAN bus {settings.interface}:{settings.channel}: {exc}") from None

    def _can(self) -> tuple[ValveTerminalClient, ChannelMap]:
        """The CAN backend's terminal client and channel map (both set while the link runs)."""
        if self.terminal is None or self.channel_map is None:
            raise BhaError("the CAN backend is not configured")
        return self.terminal, self.channel_map

    def _start_terminal(self) -> None:
        """Closed loop on and vented, before any set-point is forwarded; then the link runs."""
        from bha_ros.can.link import TerminalLink
        from bha_ros.can.transport import TransportError

        terminal, _ = self._can()
        try:
            terminal.start_closed_loop()
            terminal.vent()
        except TransportError as exc:
            if terminal.closed_loop_started:  # started but not vented: leave it off
                try:
                    terminal.vent_and_stop()
                except TransportError:
                    pass  # the activation fails anyway, with the first error
            raise BhaError(f"valve terminal ({self._where}) did not start its closed loop and vent: "
                           f"{exc}") from None
        self.link = TerminalLink(terminal, poll_period_s=1.0 / self.p["poll_rate"]).start()
        self.get_logger().info(f"valve terminal closed loop on, vented ({self._where})")

    def _publish_readback(self) -> None:
        mbar = self.link.take_readback() if self.link is not None else None
        if mbar is None:
            return
        channel_map = self._can()[1]
        by_name = dict(zip(channel_map.names, channel_map.from_terminal_mbar(mbar)))
        msg = BellowsPressures(header=Header(stamp=self.get_clock().now().to_msg()), names=list(self.names),
                               pressures=[float(by_name[n]) for n in self.names])
        self.pub_readback.publish(msg)

    # --- command path ---------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_setpoint(self, msg: BellowsPressures) -> None:
        stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        result = self.gateway.on_setpoint(list(msg.names), list(msg.pressures), stamp_s, self._now())
        if isinstance(result, Rejection):
            self.rejections.warn(result.reason.value, f"set-point rejected ({result.reason.value}): "
                                 f"{result.message}; last valid command stays in force")
            return
        self._advance()

    def _advance(self) -> None:
        now = self._now()
        if self.link is not None and self.link.take_restarted():
            # The terminal came back vented: ramp from 0 Pa to the target at the slew rate.
            self.gateway.restart_output(np.zeros(len(self.names)), now)
            self.get_logger().warning("valve terminal closed loop restarted: command ramps up from 0 Pa")
        command = self.gateway.tick(now)
        self._log_notices()
        if command is not None:
            self._forward(command, now)

    def _log_notices(self) -> None:
        # One call site per severity: rclpy refuses a logging call whose severity differs
        # from that call site's first (it raised here, in a callback, and killed the node).
        for notice in self.gateway.take_notices():
            if notice.level is NoticeLevel.WARNING:
                self.get_logger().warning(notice.text)
            else:
                self.get_logger().info(notice.text)

    def _forward(self, pressures_pa: np.ndarray, now: float) -> None:
        if self.link is not None:
            by_name = dict(zip(self.names, pressures_pa))
            # Mapped channels beyond the bellows (rotation, gripper) stay vented.
            channel_map = self._can()[1]
            mapped = [by_name.get(n, 0.0) for n in channel_map.names]
            self.link.submit(channel_map.to_terminal_mbar(mapped))
        else:
            self.pub_sim.publish(BellowsPressures(header=Header(stamp=self.get_clock().now().to_msg()),
                                                  names=list(self.names),
                                                  pressures=[float(v) for v in pressures_pa]))

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.gateway.enable(request.data)
        if self.gateway.enabled and self.link is not None:
            self.link.rearm()  # a link that gave up tries again
        self._advance()
        enabled = self.gateway.enabled
        response.success, response.message = True, "enabled" if enabled else "disabled and venting"
        return response

    def _on_vent(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.gateway.vent()
        self._advance()
        response.success, response.message = True, "venting (slew-limited to 0 Pa)"
        return response

    def _apply_parameters(self, changed: dict) -> None:
        # Only watchdog_timeout is writable (the others are read-only descriptors, refused by
        # rclpy, its range too); parameters.on_change has checked the whole batch already.
        if "watchdog_timeout" in changed:
            self.gateway.set_watchdog_timeout(self.p["watchdog_timeout"])
            self.get_logger().info(f"watchdog_timeout now {self.p['watchdog_timeout']:g} s")

    # --- diagnostics and stop -------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        self.rejections.flush()
        values = self.gateway.counters(self._now())
        level, message = DiagnosticStatus.OK, "ok"
        if self.link is not None:
            link = self.link.status()
            values.update(self._can()[0].counters.as_dict())
            values.update(link_state=link.state.value, link_restarts=link.restarts, link_attempt=link.attempt)
            level = _link_level(link.state)
            if level != DiagnosticStatus.OK:
                message = f"CAN link {link.state.value}: {link.message}"
        watchdog = self.gateway.watchdog
        if watchdog.tripped and level == DiagnosticStatus.OK:
            level, message = DiagnosticStatus.WARN, f"watchdog tripped: {watchdog.action.value}"
        if not self.gateway.enabled and level == DiagnosticStatus.OK:
            level, message = DiagnosticStatus.WARN, "disabled (vented)"
        if not self.gateway.active and level == DiagnosticStatus.OK:
            level, message = DiagnosticStatus.WARN, "inactive (vented; lifecycle: configure, activate)"
        st = DiagnosticStatus(level=level, name=f"{self.get_namespace().rstrip('/')}/pressure_command",
                              message=message, hardware_id=self.p["backend"])
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        st.values.append(KeyValue(key="command_pa", value=" ".join(f"{v:.0f}" for v in self.gateway.command_pa)))
        self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[st]))

    def destroy_node(self) -> None:
        super().destroy_node()
        # rclpy's LifecycleNode keeps its state machine, which holds the node and its
        # participant (transition_event stays in the graph) until released here.
        self._state_machine.destroy_when_not_in_use()

    def close(self) -> None:
        """On every stop (idempotent): vented; CAN: closed loop off and the bus closed."""
        self._stop_forwarding()
        if self.terminal is not None:
            try:
                self.terminal.close()
                self.get_logger().info("valve terminal vented, closed loop off, bus closed")
            except BhaError as exc:
                self.get_logger().error(f"shutdown of the valve terminal failed: {exc}")
            self.terminal = None


def main(args: Sequence[str] | None = None) -> int:
    return run_node("pressure_command", PressureCommandNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
