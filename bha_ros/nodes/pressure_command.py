"""pressure_command node: the only gate between set-points and the arm.

The behaviour is `bha_ros.command.gateway.Gateway` (validation, stamp age, enable/vent,
watchdog, slew limit, when to forward); where its commands go is a backend chosen by the
`backend` parameter (`bha_ros.command.backends`: `sim`, the simulator on
`sim/pressure_command`; `can`, the valve terminal over python-can with its read-back on
`pressure`). This node only wires the two to ROS, as a managed (lifecycle) node (see
`PressureCommandNode`). Rejections, watchdog trips, lifecycle and backend state are on
`/diagnostics`; the verdict on set-points on `setpoint_status` (bha_msgs/SetpointStatus,
thinned: `bha_ros.command.verdicts`), the arm's owner among the set-point sources
(`bha_ros.command.ownership`) there and on /diagnostics. From its start to its stop it claims
the arm on the latched `arm_driver` topic; a second gateway in the namespace does not start
(`bha_ros.nodes.arm_driver`).
Private services (one node, one name: /bha/pressure_command/enable is this gateway's switch,
never the controller's): `~/enable` (std_srvs/SetBool: disabled = vented, set-points
refused; enabling also re-arms a backend that gave up), `~/vent` (std_srvs/Trigger: success
false when the vent cannot reach the arm now, e.g. a failed CAN link; it stays queued),
`~/transition_error` (std_srvs/Trigger: the reason of the last failed lifecycle transition,
empty if the last one succeeded), and the lifecycle services. A lifecycle `shutdown` vents,
closes the backend and ends the process (exit 0); a finalized node's services answer failure.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

from bha_msgs.msg import BellowsPressures, SetpointStatus
from bha_ros.command.backend import BackendWiring, GatewayBackend, HealthLevel
from bha_ros.command.backends import BACKEND_NAMES, backend_class
from bha_ros.command.gateway import DEFAULT_MAX_SETPOINT_AGE_S, Gateway, GatewayConfig, NoticeLevel
from bha_ros.command.ownership import source_name
from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S
from bha_ros.command.validate import FUTURE_TOLERANCE_S, Rejection
from bha_ros.command.verdicts import Verdict, VerdictThrottle
from bha_ros.command.watchdog import WatchdogAction
from bha_ros.errors import BhaError
from bha_ros.log_throttle import LogThrottle
from bha_ros.names import CHANNEL_NAMES, DEFAULT_NAMESPACE, END_EFFECTOR_NAMES
from bha_ros.nodes import arm_driver
from bha_ros.nodes.parameters import ParamSpec, declare_all, on_change
from bha_ros.nodes.runner import run_node
from bha_ros.supervision.heartbeat import LOOPBACK, GatewayHeartbeat
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

SETPOINT_QUEUE_DEPTH = 100  # set-points the reader holds for a stalled node (1 s at 100 Hz)
# With use_sim_time: a simulated clock that has not ticked for this long (steady s) has
# stalled, and the steady timer drives the output again.
SIMULATED_CLOCK_STALL_S = 0.05
DRIVER_TOPIC = "arm_driver"  # latched claim of the gateway that drives this namespace's arm

# Declared after `backend`, whose value decides the default (the table shows the sim one).
AUTOSTART = ParamSpec("autostart", True, "Configure and activate at start (managed node); default true with "
                      "backend sim, false with can (then: bha lifecycle)", read_only=True)

PARAMS = (
    ParamSpec("backend", "sim", "Where commands go: sim (the simulator) or can (the valve terminal)",
              read_only=True, choices=BACKEND_NAMES),
    ParamSpec("max_pressure", HARDWARE_MAX_PRESSURE_PA, "Highest accepted set-point on every channel, Pa (never "
              "above 1.5 bar)", minimum=0.0, maximum=HARDWARE_MAX_PRESSURE_PA, read_only=True),
    *(ParamSpec(f"max_pressure_{name}", HARDWARE_MAX_PRESSURE_PA, f"Highest accepted set-point of the {name} "
                "channel, Pa, if its hardware range is lower (the smaller of this and max_pressure applies)",
                minimum=0.0, maximum=HARDWARE_MAX_PRESSURE_PA, read_only=True) for name in END_EFFECTOR_NAMES),
    ParamSpec("slew_rate", DEFAULT_SLEW_RATE_PA_PER_S, "Largest command change per channel, Pa/s "
              "(default 0.5 bar per 50 ms)", minimum=1.0, maximum=1e9, read_only=True),
    ParamSpec("output_rate", 100.0, "Rate at which the slew-limited command is advanced and sent, Hz",
              minimum=1.0, maximum=1000.0, read_only=True),
    ParamSpec("keepalive_rate", 2.0, "Resend an unchanged command at this rate, Hz (sim backend)",
              minimum=0.1, maximum=100.0, read_only=True),
    ParamSpec("watchdog_timeout", 1.0, "No set-point for this long trips the watchdog, s (changeable at run "
              "time)", minimum=0.01, maximum=60.0),
    ParamSpec("max_setpoint_age", DEFAULT_MAX_SETPOINT_AGE_S,
              "Refuse set-points stamped longer ago than this, s, by ROS time (simulated with "
              f"use_sim_time), or over {FUTURE_TOLERANCE_S:g} s ahead; stamp 0 = now; 0 = off",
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
    ParamSpec("watchdog_port", 0, "UDP port on 127.0.0.1 of the independent watchdog (gateway_watchdog) this "
              "gateway beats to; activation waits for its answer and the gateway vents and exits when it stops "
              "answering; 0 = none (bha bringup and the launch file start one on the CAN backend)",
              minimum=0, maximum=65535, read_only=True),
    ParamSpec("poll_rate", 20.0, "Read-back rate of the terminal's pressures, Hz", minimum=0.5, maximum=200.0,
              read_only=True),
    arm_driver.DRIVER_CHECK,
    AUTOSTART,
)


class PressureCommandNode(LifecycleNode):
    """The gateway as a managed (lifecycle) node.

    unconfigured --configure--> inactive: the backend is opened (CAN: the bus);
    inactive --activate--> active: CAN: closed loop on, vented, link started; set-points are
    taken and forwarded; deactivate: vent at once (CAN: and closed loop off), set-points
    refused (reason inactive); cleanup / shutdown: vented and the backend closed.
    With ``autostart`` the node configures and activates itself at start; a failure then
    ends the node with one line.
    """

    def __init__(self, backend_settings: Any = None, **node_kwargs) -> None:
        """`backend_settings` replaces the backend's configuration file (the CAN backend:
        a bha_ros.can.settings.CanSettings, parameters still applied on top), and
        `node_kwargs` go to rclpy's Node (context, parameter_overrides, namespace): for
        tests and embedding in one process; `ros2 run` passes neither."""
        node_kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__("pressure_command", **node_kwargs)
        self.p = declare_all(self, tuple(spec for spec in PARAMS if spec is not AUTOSTART), later=(AUTOSTART,))
        kind = backend_class(self.p["backend"])
        self.p.update(declare_all(self, (replace(AUTOSTART, default=kind.autostart_default),)))
        self.names = CHANNEL_NAMES  # the eight channels; set-points may give the bellows or the end effector alone
        qos = QoSProfile(depth=10)
        wiring = BackendWiring(self.names, settings=backend_settings)
        if kind.command_topic is not None:
            pub_command = self.create_publisher(BellowsPressures, kind.command_topic, qos)
            wiring = replace(wiring, publish_command=lambda pa: pub_command.publish(
                self._pressures_msg(self.names, pa)))
        self.backend: GatewayBackend = kind.from_parameters(self.p, wiring)
        self.gateway = Gateway(GatewayConfig(
            channel_names=self.names, max_pressure_pa=self.p["max_pressure"],
            channel_max_pressure_pa={name: self.p[f"max_pressure_{name}"] for name in END_EFFECTOR_NAMES},
            unwired=self.backend.unwired_channels,
            slew_rate_pa_per_s=self.p["slew_rate"], watchdog_timeout_s=self.p["watchdog_timeout"],
            watchdog_action=WatchdogAction.parse(self.p["watchdog_action"]),
            keepalive_period_s=self.backend.keepalive_period_s,
            max_setpoint_age_s=self.p["max_setpoint_age"]), self._now(), active=False)
        on_change(self, PARAMS, self.p, self._apply_parameters)
        self._transition_error = ""
        self.finished = False  # after a lifecycle shutdown: bha_ros.nodes.runner ends the process
        # One gateway per arm, claimed from the start (in every lifecycle state) to the stop: a
        # second one, a second suite's, does not start at all (its one line names this one).
        self._driver_claim: Publisher | None = arm_driver.claim(self, DRIVER_TOPIC, self.p["driver_check"])
        self._other_driver = ""  # another gateway's claim heard while we run
        self.verdicts = VerdictThrottle()
        self.pub_status = self.create_publisher(SetpointStatus, "setpoint_status", QoSProfile(depth=20))
        arm_driver.watch(self, DRIVER_TOPIC, self._on_other_driver)
        self.rejections = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        # Every timer that guards the arm runs on the steady clock: a simulated clock that
        # stops (use_sim_time, a paused or dead simulator) must not stop the watchdog, the
        # slew ramp of a vent or the diagnostics.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.add_on_set_parameters_callback(self._refuse_clock_change)
        if kind.readback_topic is not None:
            self.pub_readback = self.create_publisher(BellowsPressures, kind.readback_topic, qos)
            self.create_timer(self.backend.readback_period_s, self._publish_readback, clock=steady)
        # Subscribed in every state: while not active, set-points are refused and counted. The
        # reader keeps 100 (1 s of a 100 Hz sender), so set-points that arrive while the node is
        # stalled wait and are judged by their stamp (max_setpoint_age), not dropped unseen.
        self.create_subscription(BellowsPressures, "pressure_setpoint", self._on_setpoint,
                                 QoSProfile(depth=SETPOINT_QUEUE_DEPTH))
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.create_service(Trigger, "~/vent", self._on_vent)
        self.create_service(Trigger, "~/transition_error", self._on_transition_error)
        # The heartbeat goes from the same timer as the safety logic: a gateway frozen,
        # deadlocked or dead stops beating, and its watchdog vents the terminal.
        self.heartbeat = GatewayHeartbeat(self.p["watchdog_port"]) if self.p["watchdog_port"] else None
        self.failure: str | None = None  # set: the runner stops the node (vented) with this line
        self.create_timer(1.0 / self.p["output_rate"], self._tick, clock=steady)
        # With use_sim_time the output follows the simulated clock while it runs, so that each
        # command is stamped at the tick it belongs to (identification reads those stamps); the
        # steady timer above takes the output over as soon as that clock stalls. The watchdog,
        # slew and vent judge time by the steady clock either way.
        self._ros_tick_at = -float("inf")  # steady time of the last tick of the simulated clock
        if self.get_parameter("use_sim_time").value:
            self.create_timer(1.0 / self.p["output_rate"], self._tick_simulated)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(f"backend {self.p['backend']}: {self.backend.describe()}; max "
                               f"{self.p['max_pressure']:g} Pa, slew {self.p['slew_rate']:g} Pa/s, watchdog "
                               f"{self.p['watchdog_timeout']:g} s -> {self.p['watchdog_action']}")
        if self.backend.unwired_channels:
            self.get_logger().warning(f"{', '.join(self.backend.unwired_channels)} not wired on this backend "
                                      "(no channel_map entry): set-points above 0 Pa on it are refused")
        if self.p["autostart"]:
            for trigger in (self.trigger_configure, self.trigger_activate):
                if trigger() != TransitionCallbackReturn.SUCCESS:
                    self.close()
                    raise BhaError(self._transition_error or "start-up transition failed")
        else:
            self.get_logger().info("waiting to be configured and activated (bha lifecycle)")

    # --- lifecycle ------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._transition_error = ""
        try:
            self.backend.configure()
        except BhaError as exc:
            return self._failed("configure", exc)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._transition_error = ""
        try:
            self._await_watchdog()
            self.backend.activate()
        except BhaError as exc:
            return self._failed("activate", exc)
        self.gateway.activate(self._now())
        self._advance()
        self.get_logger().info(f"active: set-points are forwarded to the {self.backend.describe()}")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._transition_error = ""
        self._stop_forwarding()
        self.get_logger().info("inactive: vented, set-points refused")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._transition_error = ""
        self.close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Vent, close the backend, and end the process: a finalized gateway has no job left."""
        self._transition_error = ""
        self.close()
        self.finished = True
        self.get_logger().info("shut down: vented, backend closed; the process ends")
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close()
        return TransitionCallbackReturn.SUCCESS

    def _await_watchdog(self, timeout_s: float = 3.0) -> None:
        """With an independent watchdog: nothing is forwarded before it has answered."""
        if self.heartbeat is None or self.heartbeat.answered:
            return
        if not self.heartbeat.wait_for_watchdog(timeout_s):
            raise BhaError(f"no independent watchdog answered on {LOOPBACK}:{self.heartbeat.port} within "
                           f"{timeout_s:g} s (start gateway_watchdog --port {self.heartbeat.port}, or set "
                           "watchdog_port 0 to run without one)")

    def _failed(self, transition: str, exc: BhaError) -> TransitionCallbackReturn:
        self._transition_error = f"{transition} failed: {exc}"
        self.get_logger().error(self._transition_error)
        return TransitionCallbackReturn.FAILURE

    def _on_transition_error(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = True, self._transition_error
        return response

    def _stop_forwarding(self) -> bool:
        """Vent now (no ramp), stop forwarding and stop the backend (CAN: closed loop off);
        False if the backend reported an error doing so."""
        if not self.gateway.active:
            return True
        self.gateway.deactivate(self._now())
        self.backend.deactivate()
        self._log_notices()
        return self._log_backend_errors()

    def _release_claim(self) -> None:
        if self._driver_claim is not None:
            self.destroy_publisher(self._driver_claim)
            self._driver_claim = None

    def _on_other_driver(self, claim: str) -> None:
        if self._driver_claim is None or claim == self._other_driver:
            return
        self._other_driver = claim
        if not self.gateway.active or arm_driver.is_newer(arm_driver.claim_text(self), claim):
            # Discovery missed it at our start: we are the newcomer; we step down (vented).
            self.failure = (f"arm {self.get_namespace()} already driven by {claim}: stop that one first "
                            f"(one {self.get_name()} per arm and namespace)")
            return
        self.get_logger().error(f"another gateway drives arm {self.get_namespace()} too: {claim}; stop one")

    def _log_backend_errors(self) -> bool:
        """Log what the backend reported; True if nothing."""
        errors = self.backend.take_errors()
        for error in errors:
            self.get_logger().error(error)
        return not errors

    def _publish_readback(self) -> None:
        pressures_pa = self.backend.take_readback_pa()
        if pressures_pa is not None:
            self.pub_readback.publish(self._pressures_msg(self.backend.readback_names, pressures_pa))

    def _pressures_msg(self, names: Sequence[str], pressures_pa: np.ndarray) -> BellowsPressures:
        return BellowsPressures(header=Header(stamp=self.get_clock().now().to_msg()), names=list(names),
                                pressures=[float(v) for v in pressures_pa])

    # --- command path ---------------------------------------------------------------------
    @staticmethod
    def _now() -> float:
        """The gateway's own clock, s: steady, whatever use_sim_time says."""
        return time.monotonic()

    def _stamp_clock(self) -> float:
        """The clock set-point stamps are judged by, s: ROS time (simulated with use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    @staticmethod
    def _refuse_clock_change(params: list[Parameter]) -> SetParametersResult:
        if any(p.name == "use_sim_time" for p in params):
            return SetParametersResult(successful=False, reason=(
                "use_sim_time cannot change while pressure_command runs (the clock that judges set-point "
                "stamps would jump; its safety timers are steady either way): restart it with the value"))
        return SetParametersResult(successful=True)

    def _on_setpoint(self, msg: BellowsPressures) -> None:
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        stamp_s = stamp_ns * 1e-9
        source, now = source_name(msg.source), self._now()
        result = self.gateway.on_setpoint(list(msg.names), list(msg.pressures), stamp_s, now,
                                          self._stamp_clock(), source=source, take_over=bool(msg.take_over))
        refused = result if isinstance(result, Rejection) else None
        if refused is None:
            self._advance()  # the command first, the verdict after it
        else:
            self.rejections.warn(refused.reason.value, f"set-point rejected ({refused.reason.value}) from {source}: "
                                 f"{refused.message}; last valid command stays in force")
        self._publish_verdicts(self.verdicts.add(Verdict(
            source, stamp_ns, refused is None, "" if refused is None else refused.reason.value,
            "accepted" if refused is None else refused.message, self.gateway.owner or ""), now))

    def _publish_verdicts(self, verdicts: list[Verdict]) -> None:
        for v in verdicts:
            header = Header()
            header.stamp.sec, header.stamp.nanosec = divmod(v.stamp_ns, 1_000_000_000)
            self.pub_status.publish(SetpointStatus(header=header, source=v.source, accepted=v.accepted,
                                                   reason=v.reason, message=v.message, owner=v.owner))

    def _tick(self) -> None:
        """The steady output timer: heartbeat, then the gateway's step (unless a running
        simulated clock drives the step: `_tick_simulated`)."""
        if self.heartbeat is not None and self.failure is None:
            self.heartbeat.beat(self.gateway.active)
            if self.heartbeat.watchdog_lost():
                self.failure = (f"the independent watchdog on {LOOPBACK}:{self.heartbeat.port} stopped answering "
                                f"for {self.heartbeat.ack_timeout_s:g} s: venting and exiting")
                return
        if self._now() - self._ros_tick_at > SIMULATED_CLOCK_STALL_S:
            self._advance()

    def _tick_simulated(self) -> None:
        self._ros_tick_at = self._now()
        self._advance()

    def _advance(self) -> None:
        now = self._now()
        if self.backend.take_restarted():
            # The actuator came back vented: ramp from 0 Pa to the target at the slew rate.
            self.gateway.restart_output(np.zeros(len(self.names)), now)
            self.get_logger().warning(f"{self.backend.describe()} restarted vented: command ramps up from 0 Pa")
        command = self.gateway.tick(now)
        self._log_notices()
        self._publish_verdicts(self.verdicts.due(now))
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
        self.backend.forward(pressures_pa)

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if self.finished:
            response.success, response.message = False, "pressure_command is shut down (finalized)"
            return response
        self.gateway.enable(request.data)
        if self.gateway.enabled:
            self.backend.rearm()  # a backend that gave up tries again
        self._advance()
        enabled = self.gateway.enabled
        response.success, response.message = True, "enabled" if enabled else "disabled and venting"
        return response

    def _on_vent(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.finished:
            response.success, response.message = False, "pressure_command is shut down (finalized): vented on shutdown"
            return response
        self.gateway.vent()
        self._advance()
        blocked = self.backend.vent_blocked() if self.gateway.active else None
        response.success = blocked is None
        response.message = "venting (slew-limited to 0 Pa)" if blocked is None else blocked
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
        health = self.backend.health()
        values.update(health.values)
        level, message = health.level, health.message
        watchdog = self.gateway.watchdog
        if watchdog.tripped and level == HealthLevel.OK:
            level, message = HealthLevel.WARN, f"watchdog tripped: {watchdog.action.value}"
        if not self.gateway.enabled and level == HealthLevel.OK:
            level, message = HealthLevel.WARN, "disabled (vented)"
        if not self.gateway.active and level == HealthLevel.OK:
            level, message = HealthLevel.WARN, "inactive (vented; lifecycle: configure, activate)"
        if self._other_driver and self.gateway.active:
            level, message = HealthLevel.ERROR, f"another gateway drives this arm too: {self._other_driver}"
        values["last_transition_error"] = self._transition_error
        st = DiagnosticStatus(level=bytes([level]), name=f"{self.get_namespace().rstrip('/')}/pressure_command",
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
        """On every stop (idempotent): vented, the backend stopped and closed; the watchdog
        is told only when every step succeeded (else it vents the terminal itself)."""
        vented = self._stop_forwarding()
        self.backend.close()
        closed = self._log_backend_errors()
        self._release_claim()
        if self.heartbeat is not None:
            if vented and closed:
                self.heartbeat.bye()
            self.heartbeat.close()
            self.heartbeat = None


def main(args: Sequence[str] | None = None) -> int:
    return run_node("pressure_command", PressureCommandNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
