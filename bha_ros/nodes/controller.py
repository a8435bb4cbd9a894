"""controller node: closes the loop on the tip position.

Subscribes `tip_target` (PointStamped: streamed targets; latched publishers' last target is
taken too) and the measured tip named by `feedback` (bha_ros.nodes.feedback: the estimator's
`tip_estimate` by default, the simulator's truth `tip_pose`, or any PoseStamped topic such as
motion capture); publishes
`pressure_setpoint` (BellowsPressures, by name, source "controller") at `rate`, `tracking_markers` (current target,
the tip's recent path) and `/diagnostics`; private service
`~/enable` (std_srvs/SetBool); action `move_tip` (bha_msgs/action/MoveTip). Targets are taken in the
arm's base frame (<frame_prefix>base), in other frames only through tf2_ros where it is
installed. The law is in bha_ros.control.tip_controller and the action's logic in
bha_ros.control.move_tip; this node only wires them to topics. Actions `gripper_cmd`
(control_msgs/action/GripperCommand) and `rotate` (bha_msgs/action/Rotate): the end effector's
goals (bha_ros.nodes.end_effector_server), whose held channels it publishes as end-effector-only
set-points (same source) every period, tip target or not. It reads the gateway's verdicts
(`setpoint_status`): when another source takes the arm over it pauses (log, /diagnostics) until
enabled again, then takes the arm back (bha_ros.command.ownership.YieldToOwner).

With `policy` (a policy file, bha_ros.learn.policy) the control law is that policy instead:
it also subscribes `string_pots` and the measured pressures (`pressure_topic`), builds the
observation it was trained on (bha_ros.learn.policy_inputs) and publishes its set-point every
control period of the file (`control_period_s`; `rate` does not apply), on the same topic,
as the same source, under the same ownership rules; `move_tip` goals are refused then.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, PoseWithCovarianceStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.time import Time
from std_msgs.msg import Header
from std_srvs.srv import SetBool
from visualization_msgs.msg import MarkerArray

from bha_msgs.msg import BellowsPressures, SetpointStatus, StringPotReadings
from bha_ros.command.ownership import CONTROLLER, YieldToOwner
from bha_ros.control.end_effector_goal import Settling
from bha_ros.control.laws import CONTROL_LAWS
from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.control.move_tip import MoveTipGoal
from bha_ros.control.tip_controller import ESTIMATE_FILTER_S, ControllerGains, Feedforward, TipController
from bha_ros.errors import BhaError
from bha_ros.frames import ArmFrames
from bha_ros.learn.policy import PolicyLaw, load_policy
from bha_ros.learn.policy_inputs import PolicyInputs
from bha_ros.log_throttle import LogThrottle
from bha_ros.model.build import MODEL_KINDS, build_model
from bha_ros.model.end_effector import load_end_effector
from bha_ros.names import CHANNEL_NAMES, DEFAULT_NAMESPACE
from bha_ros.nodes.end_effector_server import EndEffectorServer, EndEffectorSettings
from bha_ros.nodes.feedback import feedback_topic, position_of
from bha_ros.nodes.move_tip_server import MoveTipServer
from bha_ros.nodes.parameters import ParamSpec, declare_all, on_change
from bha_ros.nodes.runner import run_node
from bha_ros.nodes.target_frames import TIP_TARGET_QOS, TargetFrames
from bha_ros.nodes.viewer_topics import tracking_markers
from bha_ros.share import model_config_path
from bha_ros.tip_path import TipPath
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

# Rate of the tracking markers (target, recent tip path), Hz: enough for a viewer.
_TRACKING_MARKERS_HZ = 10.0
# Why the parameters that cannot change at run time are read-only (shown by `ros2 param describe`).
_FIXED_MODEL = "read-only: the controller's model is built once at start"
_FIXED_SOLVE = "read-only: the current target's feedforward was solved with it; restart to change"

PARAMS = (
    ParamSpec("model", "full", f"Controller's own model (may differ from the plant on purpose); {_FIXED_MODEL}",
              read_only=True, choices=MODEL_KINDS),
    ParamSpec("model_config", "", f"Model config YAML; empty = share/bha_ros/config/arm.yaml; {_FIXED_MODEL}",
              read_only=True),
    ParamSpec("rate", 50.0, "Control and publish rate, Hz; read-only: the control timer is made at start",
              minimum=1.0, maximum=500.0, read_only=True),
    ParamSpec("kp", 0.0, "Proportional gain (fraction of the tip error corrected at once), 1", minimum=0.0,
              maximum=5.0),
    ParamSpec("ki", 2.0, "Integral gain, 1/s (mpc: its offset observer's bandwidth)", minimum=0.0, maximum=50.0),
    ParamSpec("transition", 1.5, "Time over which a new target is approached along the straight line (minimum "
              "jerk), s; a change applies from the next target", minimum=0.0, maximum=10.0),
    ParamSpec("control_law", "integral", "Feedback law: integral (Jacobian integral law) or mpc (QP over the coming "
              "pressures with the valve lag, pressure and slew limits); read-only: chosen at start",
              read_only=True, choices=CONTROL_LAWS),
    ParamSpec("feedback_delay", 0.15, "How much later than a command the measured tip shows it (valves, sensors, "
              "estimator, transport), s: the feedback compares with the reference that old; read-only: the mpc's "
              "history is sized with it", minimum=0.0, maximum=1.0, read_only=True),
    ParamSpec("feedback_filter", 0.1, "Time constant of the low-pass filter on a measured pose (truth, motion "
              "capture), s", minimum=0.0, maximum=2.0),
    ParamSpec("estimate_filter", ESTIMATE_FILTER_S, "Time constant of the low-pass filter on tip_estimate "
              "(feedback estimate), s; the estimator filters the pots already, more lag here rings the loop",
              minimum=0.0, maximum=2.0),
    ParamSpec("max_pressure", 1.2e5, f"Largest pressure the controller asks for, Pa (<= 1.5 bar); {_FIXED_SOLVE}",
              minimum=0.0, maximum=HARDWARE_MAX_PRESSURE_PA, read_only=True),
    ParamSpec("nominal_pressure", 0.3e5, f"Pressure the redundant inputs are pulled towards, Pa; {_FIXED_SOLVE}",
              minimum=0.0, maximum=HARDWARE_MAX_PRESSURE_PA, read_only=True),
    ParamSpec("reach_tolerance", 1e-3, "A target farther than this from the model's best tip is unreachable, m; "
              f"{_FIXED_SOLVE}", minimum=0.0, maximum=0.1, read_only=True),
    ParamSpec("settle_time", 0.3, "move_tip succeeds once the tip has stayed within tolerance this long, s",
              minimum=0.0, maximum=60.0),
    ParamSpec("settle_timeout", 10.0, "move_tip is aborted if not settled this long after the move, s",
              minimum=0.1, maximum=600.0),
    ParamSpec("gripper_tolerance", 1e-3, "gripper_cmd succeeds once the opening has stayed this close to the "
              "command (settle_time), m", minimum=1e-5, maximum=0.05),
    ParamSpec("rotation_tolerance", 0.0175, "rotate succeeds once the angle has stayed this close to the target "
              "(settle_time), rad; a goal's own tolerance wins", minimum=1e-4, maximum=0.5),
    ParamSpec("end_effector_timeout", 15.0, "gripper_cmd and rotate are aborted if neither reached nor (gripper) "
              "stalled this long after the goal, s", minimum=0.5, maximum=600.0),
    ParamSpec("frame_prefix", "bha_", "Prefix of the arm's frames (as the simulator's): targets are in "
              "<prefix>base; read-only: the frames are fixed at start", read_only=True),
    ParamSpec("feedback", "estimate", "Measured tip: estimate (tip_estimate), truth (tip_pose, simulation) "
              "or a PoseStamped topic name; read-only: the subscription is made at start", read_only=True),
    ParamSpec("feedback_timeout", 0.5, "No feedback for this long stops the output, s", minimum=0.01,
              maximum=10.0),
    ParamSpec("policy", "", "Policy file (.npz, bha_ros.learn.policy) run as the control law instead of the "
              "tip controller, at the file's control period; empty = the tip controller; read-only: loaded at "
              "start", read_only=True),
    ParamSpec("pressure_topic", "pressure_readback", "With a policy: the measured pressures of its observation "
              "(pressure_readback in simulation, pressure on the CAN backend); read-only", read_only=True),
    ParamSpec("start_enabled", True, "Start enabled (output only once a target has arrived); read-only: "
              "only the start state (use the enable service after)", read_only=True),
)


# Longest time one control update accounts for, in control periods.
_MAX_PERIODS_PER_UPDATE = 2.0


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("controller", namespace=DEFAULT_NAMESPACE)
        self.p = declare_all(self, PARAMS)
        model = build_model(model_config_path(self.p["model"], self.p["model_config"]))
        self.names = tuple(model.bellows_names)
        gains = ControllerGains(kp=self.p["kp"], ki=self.p["ki"], max_pressure_pa=self.p["max_pressure"],
                                nominal_pressure_pa=self.p["nominal_pressure"],
                                reach_tolerance_m=self.p["reach_tolerance"], transition_s=self.p["transition"],
                                filter_s=self.p[self._filter_parameter()], law=self.p["control_law"],
                                feedback_delay_s=self.p["feedback_delay"])
        self.law = TipController(ArmTipModel(model), len(self.names), gains)
        # MoveTip goals are solved off the control thread, on a model of their own (a model
        # keeps warm-start state: one instance per thread); the gains are shared, read-only there.
        self.goal_law = TipController(ArmTipModel(build_model(model_config_path(self.p["model"],
                                                                                 self.p["model_config"]))),
                                      len(self.names), gains)
        self.enabled = bool(self.p["start_enabled"])
        self.policy: PolicyInputs | None = None
        if self.p["policy"]:
            # A PolicyFileError (one line naming the file) refuses the start.
            self.policy = PolicyInputs(PolicyLaw(load_policy(self.p["policy"]), "sensors"), len(self.names),
                                       self.p["feedback_timeout"])
        self.tip: np.ndarray | None = None
        self.tip_time: Time | None = None
        self.feedback_age_max_s = 0.0  # since the last diagnostics
        self.last_update: Time | None = None
        self.status = (DiagnosticStatus.OK, "waiting for a target")
        self.warnings = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        self.targets = {"targets_rejected": 0, "targets_unreachable": 0}
        qos = QoSProfile(depth=10)
        self.pub = self.create_publisher(BellowsPressures, "pressure_setpoint", qos)
        self.owner = YieldToOwner(CONTROLLER)
        self.create_subscription(SetpointStatus, "setpoint_status", self._on_setpoint_status, QoSProfile(depth=20))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        topic = feedback_topic(self.p["feedback"])
        if topic is None:
            self.feedback_topic = "tip_estimate"
            self.create_subscription(PoseWithCovarianceStamped, "tip_estimate",
                                     lambda m: self._on_tip(position_of(m.pose.pose), m.header.stamp), qos)
        else:
            self.feedback_topic = topic
            self.create_subscription(PoseStamped, topic, lambda m: self._on_tip(position_of(m.pose), m.header.stamp),
                                     qos)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self._start_targets()
        self._start_end_effector()
        self._start_tracking_markers()
        on_change(self, PARAMS, self.p, self._apply_parameters)
        if self.policy is None:
            period_s, law = 1.0 / self.p["rate"], f"model {self.p['model']}"
        else:
            self._start_policy_inputs()
            period_s = self.policy.law.policy.control_period_s
            law = f"policy {self.p['policy']} on {self.p['pressure_topic']}"
        self.create_timer(period_s, self._control)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"{law}, {1.0 / period_s:g} Hz, "
                               f"{'enabled' if self.enabled else 'disabled'}: waiting for tip_target")

    # --- a policy's inputs beside the feedback and the target --------------------------------
    def _start_policy_inputs(self) -> None:
        newest = QoSProfile(depth=1)
        self.create_subscription(StringPotReadings, "string_pots", self._on_pots, newest)
        self.create_subscription(BellowsPressures, self.p["pressure_topic"], self._on_pressures, newest)

    def _in_channel_order(self, topic: str, names: Sequence[str], values: Sequence[float]) -> np.ndarray | None:
        """The bellows' values of a per-channel message, in bellows order; other channels
        (the end effector's) are not part of a policy's observation and are left out."""
        names = list(names) or list(CHANNEL_NAMES[:len(values)])  # empty: the full channel order
        if len(values) != len(names) or len(set(names)) != len(names) or not set(self.names) <= set(names):
            self.status = (DiagnosticStatus.WARN, f"{topic} refused: need one value for each of {list(self.names)} "
                                                  f"(others are left out), got names {names} with {len(values)} values")
            self.warnings.warn(f"{topic} refused", self.status[1])
            return None
        by_name = dict(zip(names, values))
        return np.array([by_name[n] for n in self.names], float)

    def _on_pots(self, msg: StringPotReadings) -> None:
        if self.policy is None:
            return
        if not msg.lengths:
            self.status = (DiagnosticStatus.WARN, "string_pots without lengths: the policy needs the pot "
                                                  "driver's calibrated lengths")
            self.warnings.warn("string_pots without lengths", self.status[1])
            return
        lengths = self._in_channel_order("string_pots", msg.names, msg.lengths)
        if lengths is not None:
            self.policy.offer("string_pots", self._now_s(), lengths)

    def _on_pressures(self, msg: BellowsPressures) -> None:
        pressures = self._in_channel_order(self.p["pressure_topic"], msg.names, msg.pressures)
        if pressures is not None and self.policy is not None:
            self.policy.offer("pressures", self._now_s(), pressures)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- targets: the tip_target topic and the move_tip action ------------------------------
    def _start_targets(self) -> None:
        self.frames = TargetFrames(self, ArmFrames(self.p["frame_prefix"]).base)
        self._last_target: PointStamped | None = None
        # Two subscriptions: a transient_local one gets a latched publisher's last target
        # (ros2 topic pub's default QoS), even one sent before this node was discovered; a
        # volatile one also matches volatile publishers (rclpy's default, streaming nodes),
        # which the first cannot. A target that arrives on both is taken once. The latched
        # one's incompatible-QoS notices about volatile publishers are expected: not logged.
        self.create_subscription(PointStamped, "tip_target", self._on_target_msg, QoSProfile(depth=10))
        self.create_subscription(PointStamped, "tip_target", self._on_target_msg,
                                 TIP_TARGET_QOS,
                                 event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda _: None))
        self.move_tip = MoveTipServer(self, self.frames.to_base, self._ready_for_goal, self._solve_goal,
                                      self._begin_move, self.law.hold,
                                      lambda: (self.p["transition"], self.p["settle_time"], self.p["settle_timeout"]))

    def _start_end_effector(self) -> None:
        self.last_ee_update: Time | None = None
        config = model_config_path(self.p["model"], self.p["model_config"])
        try:
            params = load_end_effector(config)
        except BhaError as exc:
            self.end_effector: EndEffectorServer | None = None
            self.get_logger().warning(f"no end effector in {config} ({exc}): gripper_cmd and rotate not served")
            return
        self.end_effector = EndEffectorServer(self, params, self._ready_for_goal, lambda: EndEffectorSettings(
            self.p["gripper_tolerance"], self.p["rotation_tolerance"],
            Settling(settle_s=self.p["settle_time"], timeout_s=self.p["end_effector_timeout"])))

    def _hold_end_effector(self, now: Time) -> None:
        """Control thread: advance the end-effector goals and send the held channels."""
        if self.end_effector is None:
            return
        dt = 1.0 / self.p["rate"] if self.last_ee_update is None else (now - self.last_ee_update).nanoseconds * 1e-9
        self.last_ee_update = now
        self.end_effector.step(min(dt, _MAX_PERIODS_PER_UPDATE / self.p["rate"]))
        held = self.end_effector.setpoint()
        if held:
            self.pub.publish(BellowsPressures(header=Header(stamp=now.to_msg()), names=list(held),
                                              pressures=[float(v) for v in held.values()], source=CONTROLLER,
                                              take_over=self.owner.take_over))

    def _stop_end_effector(self, why: str) -> None:
        self.last_ee_update = None
        if self.end_effector is not None:
            self.end_effector.preempt(why)

    def _start_tracking_markers(self) -> None:
        self.target_m: np.ndarray | None = None
        self.tip_path = TipPath()
        self.pub_tracking = self.create_publisher(MarkerArray, "tracking_markers", 10)
        self.create_timer(1.0 / _TRACKING_MARKERS_HZ, self._publish_tracking_markers)

    def _publish_tracking_markers(self) -> None:
        now = self.get_clock().now()
        if self.tip is not None:
            self.tip_path.add(now.nanoseconds * 1e-9, self.tip)
        header = Header(stamp=now.to_msg(), frame_id=self.frames.base_frame)
        self.pub_tracking.publish(tracking_markers(header, self.target_m, self.tip_path.points()))

    def _on_target_msg(self, msg: PointStamped) -> None:
        if msg == self._last_target:
            return
        self._last_target = msg
        try:
            target = self.frames.to_base(msg)
        except BhaError as exc:
            self.status = (DiagnosticStatus.WARN, f"tip_target refused: {exc}")
            self.warnings.warn("tip_target refused", self.status[1])
            return
        self.move_tip.preempt("preempted by a target on tip_target")
        self.target_m = target
        if self.policy is not None:
            self.policy.offer("target", self._now_s(), target)
            self.status = (DiagnosticStatus.OK, f"policy: target {np.round(target, 4).tolist()} m")
            return
        self._on_target(target)

    def _ready_for_goal(self) -> None:
        """Server thread: refuse a goal the controller cannot run now."""
        if not self.enabled:
            raise BhaError("the controller is disabled (call its enable service)")
        if self.policy is not None:
            raise BhaError(f"the controller runs the policy {self.p['policy']}: send targets on tip_target")

    def _solve_goal(self, goal: MoveTipGoal) -> tuple[Feedforward, np.ndarray]:
        """Solver thread: the goal's feedforward and the Jacobian there, on goal_law's model."""
        current = self.law.ff  # read once: the control thread replaces it, never changes it
        ff = self.goal_law.inverse_statics(goal.target_m, None if current is None else current.pressures_pa)
        if not ff.reachable:
            raise BhaError(f"target {np.round(goal.target_m, 4).tolist()} m is unreachable: "
                           f"{ff.distance_m * 1e3:.1f} mm beyond the model's reach")
        return ff, self.goal_law.model.tip_jacobian(ff.pressures_pa)

    def _begin_move(self, goal: MoveTipGoal, plan: tuple[Feedforward, np.ndarray]) -> None:
        """Control thread: start the move with the solved plan."""
        self._ready_for_goal()  # disabled while the goal was solved
        ff, jacobian = plan
        self.law.set_target(goal.target_m, transition_s=goal.duration_s, feedforward=ff, jacobian=jacobian)
        self.target_m = goal.target_m
        self._last_target = None  # the same streamed target sent again must take over again
        self.status = (DiagnosticStatus.OK, f"move_tip to {np.round(goal.target_m, 4).tolist()} m")

    def _filter_parameter(self) -> str:
        """The parameter of the low-pass on this node's feedback."""
        return "estimate_filter" if self.p["feedback"] == "estimate" else "feedback_filter"

    def _apply_parameters(self, changed: dict) -> None:
        fields = {"kp": "kp", "ki": "ki", "transition": "transition_s", self._filter_parameter(): "filter_s"}
        for name, value in changed.items():
            if name in fields:
                setattr(self.law.gains, fields[name], float(value))

    def _on_target(self, target: np.ndarray) -> None:
        try:
            ff = self.law.set_target(target)
        except BhaError as exc:
            self.status = (DiagnosticStatus.WARN, f"target rejected: {exc}")
            self.targets["targets_rejected"] += 1
            self.warnings.warn("rejected", self.status[1])
            return
        if ff.reachable:
            self.status = (DiagnosticStatus.OK, f"tracking target {np.round(target, 4).tolist()} m")
        else:
            self.status = (DiagnosticStatus.WARN,
                           f"target unreachable ({ff.distance_m * 1e3:.1f} mm beyond the model's reach): "
                           f"going to the nearest reachable point {np.round(ff.reference_m, 4).tolist()} m")
            self.targets["targets_unreachable"] += 1
            self.warnings.warn("unreachable", self.status[1])

    def _on_tip(self, position_m: np.ndarray, stamp) -> None:
        self.tip = position_m
        self.tip_time = self.get_clock().now()
        if self.policy is not None:
            self.policy.offer("tip", self.tip_time.nanoseconds * 1e-9, position_m)
        # How old the measurement is when it arrives: sensor, estimator and transport delay
        # (loop latency; docs/validation.md). Unstamped feedback (stamp 0) is not counted.
        if stamp.sec or stamp.nanosec:
            age = (self.tip_time - Time.from_msg(stamp, clock_type=self.tip_time.clock_type)).nanoseconds * 1e-9
            self.feedback_age_max_s = max(self.feedback_age_max_s, age)

    def _on_setpoint_status(self, msg: SetpointStatus) -> None:
        paused = self.owner.on_status(msg.source, Time.from_msg(msg.header.stamp).nanoseconds * 1e-9,
                                      msg.accepted, msg.reason, msg.owner)
        if msg.source == CONTROLLER and not msg.accepted and self.end_effector is not None:
            self.end_effector.refused(msg.reason, msg.message)
        if paused is not None:
            self.get_logger().warning(paused)

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.enabled = bool(request.data)
        if self.enabled:
            self.owner.enable(self.get_clock().now().nanoseconds * 1e-9)
        self.law.reset()
        if self.policy is not None:
            self.policy.reset()
        self.last_update = None
        response.success, response.message = True, "enabled" if self.enabled else "disabled"
        return response

    def _control(self) -> None:
        self.move_tip.poll()
        now = self.get_clock().now()
        if not self.enabled:
            self._stop_end_effector("the controller was disabled")
        elif self.owner.paused_by is not None:
            self._stop_end_effector(f"paused: {self.owner.paused_by} took the arm over")
        else:
            self._hold_end_effector(now)
        if self.policy is not None:
            return self._control_by_policy(self.policy, now)
        if not self.enabled or self.law.ff is None:
            self.move_tip.preempt("the controller was disabled")
            return
        if self.owner.paused_by is not None:
            self.move_tip.preempt(f"paused: {self.owner.paused_by} took the arm over")
            self.last_update = None
            return
        stale = self.tip_time is None or (now - self.tip_time).nanoseconds * 1e-9 > self.p["feedback_timeout"]
        if self.tip is None or stale:
            self.status = (DiagnosticStatus.ERROR, f"no feedback on {self.feedback_topic}: output stopped")
            self.last_update = None
            self.move_tip.preempt(f"no feedback on {self.feedback_topic}: output stopped")
            return
        dt = 1.0 / self.p["rate"] if self.last_update is None else (now - self.last_update).nanoseconds * 1e-9
        # A stalled period (a long inverse-statics solve, a loaded machine) must not advance
        # the target blend and the integral by its whole length in one step: that kicks the
        # trunk like a pressure step.
        dt = min(dt, _MAX_PERIODS_PER_UPDATE / self.p["rate"])
        self.last_update = now
        if dt <= 0:
            return
        u = self.law.update(self.tip, dt)
        self.move_tip.step(dt, self.tip)
        self._publish_setpoint(now, u)

    def _control_by_policy(self, policy: PolicyInputs, now: Time) -> None:
        if not self.enabled or self.target_m is None:
            return
        if self.owner.paused_by is not None:
            policy.reset()  # the owner's set-point is in force now, not ours
            return
        why = policy.missing(now.nanoseconds * 1e-9)
        if why is not None:
            self.status = (DiagnosticStatus.ERROR, f"policy: {why}: output stopped")
            return
        if self.status[0] == DiagnosticStatus.ERROR:
            self.status = (DiagnosticStatus.OK, f"policy: target {np.round(self.target_m, 4).tolist()} m")
        self._publish_setpoint(now, policy.setpoint())

    def _publish_setpoint(self, now: Time, pressures_pa: np.ndarray) -> None:
        self.pub.publish(BellowsPressures(header=Header(stamp=now.to_msg()), names=list(self.names),
                                          pressures=[float(v) for v in pressures_pa], source=CONTROLLER,
                                          take_over=self.owner.take_over))

    def close(self) -> None:
        self.move_tip.close()
        if self.end_effector is not None:
            self.end_effector.close()

    def _publish_diagnostics(self) -> None:
        self.warnings.flush()
        level, message = self.status
        if self.owner.paused_by is not None and self.enabled:
            level = DiagnosticStatus.WARN
            message = f"paused: {self.owner.paused_by} took the arm over (enable to resume)"
        st = DiagnosticStatus(level=level, name=f"{self.get_namespace().rstrip('/')}/controller", message=message)
        reference = self.target_m if self.policy is not None else (
            None if self.law.ff is None else self.law.ff.reference_m)
        err = None if self.tip is None or reference is None else np.linalg.norm(reference - self.tip)
        st.values = [KeyValue(key="enabled", value=str(self.enabled)),
                     KeyValue(key="control_law",
                              value=f"policy {self.p['policy']}" if self.policy else "tip_controller"),
                     KeyValue(key="paused_by", value=self.owner.paused_by or ""),
                     KeyValue(key="tip_error_m", value="" if err is None else f"{err:.5f}"),
                     KeyValue(key="saturated_channels", value=" ".join(
                         n for n, s in zip(self.names, self.law.saturated) if s))]
        st.values.append(KeyValue(key="feedback_age_max_s", value=f"{self.feedback_age_max_s:.4f}"))
        self.feedback_age_max_s = 0.0
        st.values += [KeyValue(key=k, value=str(v)) for k, v in self.targets.items()]
        self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[st]))


def main(args: Sequence[str] | None = None) -> int:
    return run_node("controller", ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
