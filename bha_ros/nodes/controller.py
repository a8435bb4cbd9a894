"""controller node: closes the loop on the tip position.

Subscribes `tip_target` (PointStamped, base frame) and the measured tip named by `feedback`
(bha_ros.nodes.feedback: the estimator's `tip_estimate` by default, the simulator's truth
`tip_pose`, or any PoseStamped topic such as motion capture); publishes
`pressure_setpoint` (BellowsPressures, by name) at
`rate` and `/diagnostics`; private service `~/enable` (std_srvs/SetBool). The law is in
bha_ros.control.tip_controller; this node only wires it to topics.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, PoseWithCovarianceStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.time import Time
from std_msgs.msg import Header
from std_srvs.srv import SetBool

from bha_msgs.msg import BellowsPressures
from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.control.tip_controller import ControllerGains, TipController
from bha_ros.errors import BhaError
from bha_ros.log_throttle import LogThrottle
from bha_ros.model.build import MODEL_KINDS, build_model
from bha_ros.nodes import DEFAULT_NAMESPACE
from bha_ros.nodes.feedback import feedback_topic, position_of
from bha_ros.nodes.model_files import model_config_path
from bha_ros.nodes.parameters import ParamSpec, declare_all
from bha_ros.nodes.runner import run_node
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

PARAMS = (
    ParamSpec("model", "full", "Controller's own model (may differ from the plant on purpose)",
              read_only=True, choices=MODEL_KINDS),
    ParamSpec("model_config", "", "Model config YAML; empty = share/bha_ros/config/arm.yaml", read_only=True),
    ParamSpec("rate", 50.0, "Control and publish rate, Hz", minimum=1.0, maximum=500.0, read_only=True),
    ParamSpec("kp", 0.0, "Proportional gain (fraction of the tip error corrected at once), 1", minimum=0.0,
              maximum=5.0, read_only=True),
    ParamSpec("ki", 2.5, "Integral gain, 1/s", minimum=0.0, maximum=50.0, read_only=True),
    ParamSpec("transition", 1.5, "Time over which a new target's pressures are blended in (minimum jerk), s",
              minimum=0.0, maximum=10.0, read_only=True),
    ParamSpec("feedback_filter", 0.1, "Time constant of the low-pass filter on the measured tip, s",
              minimum=0.0, maximum=2.0, read_only=True),
    ParamSpec("max_pressure", 1.2e5, "Largest pressure the controller asks for, Pa (<= 1.5 bar)",
              minimum=0.0, maximum=HARDWARE_MAX_PRESSURE_PA, read_only=True),
    ParamSpec("nominal_pressure", 0.3e5, "Pressure the redundant inputs are pulled towards, Pa",
              minimum=0.0, maximum=HARDWARE_MAX_PRESSURE_PA, read_only=True),
    ParamSpec("reach_tolerance", 1e-3, "A target farther than this from the model's best tip is unreachable, m",
              minimum=0.0, maximum=0.1, read_only=True),
    ParamSpec("feedback_timeout", 0.5, "No feedback for this long stops the output, s", minimum=0.01,
              maximum=10.0),
    ParamSpec("feedback", "estimate", "Measured tip: estimate (tip_estimate), truth (tip_pose, simulation) "
              "or a PoseStamped topic name", read_only=True),
    ParamSpec("start_enabled", True, "Start enabled (output only once a target has arrived)", read_only=True),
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
                                filter_s=self.p["feedback_filter"])
        self.law = TipController(ArmTipModel(model), len(self.names), gains)
        self.enabled = bool(self.p["start_enabled"])
        self.tip: np.ndarray | None = None
        self.tip_time: Time | None = None
        self.last_update: Time | None = None
        self.status = (DiagnosticStatus.OK, "waiting for a target")
        self.warnings = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        self.targets = {"targets_rejected": 0, "targets_unreachable": 0}
        qos = QoSProfile(depth=10)
        self.pub = self.create_publisher(BellowsPressures, "pressure_setpoint", qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        self.create_subscription(PointStamped, "tip_target", self._on_target, qos)
        topic = feedback_topic(self.p["feedback"])
        if topic is None:
            self.feedback_topic = "tip_estimate"
            self.create_subscription(PoseWithCovarianceStamped, "tip_estimate",
                                     lambda m: self._on_tip(position_of(m.pose.pose)), qos)
        else:
            self.feedback_topic = topic
            self.create_subscription(PoseStamped, topic, lambda m: self._on_tip(position_of(m.pose)), qos)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.create_timer(1.0 / self.p["rate"], self._control)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"model {self.p['model']}, {self.p['rate']:g} Hz, "
                               f"{'enabled' if self.enabled else 'disabled'}: waiting for tip_target")

    def _on_target(self, msg: PointStamped) -> None:
        target = np.array([msg.point.x, msg.point.y, msg.point.z], float)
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

    def _on_tip(self, position_m: np.ndarray) -> None:
        self.tip = position_m
        self.tip_time = self.get_clock().now()

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.enabled = bool(request.data)
        self.law.reset()
        self.last_update = None
        response.success, response.message = True, "enabled" if self.enabled else "disabled"
        return response

    def _control(self) -> None:
        now = self.get_clock().now()
        if not self.enabled or self.law.ff is None:
            return
        stale = self.tip_time is None or (now - self.tip_time).nanoseconds * 1e-9 > self.p["feedback_timeout"]
        if self.tip is None or stale:
            self.status = (DiagnosticStatus.ERROR, f"no feedback on {self.feedback_topic}: output stopped")
            self.last_update = None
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
        msg = BellowsPressures(header=Header(stamp=now.to_msg()), names=list(self.names),
                               pressures=[float(v) for v in u])
        self.pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        self.warnings.flush()
        level, message = self.status
        st = DiagnosticStatus(level=level, name=f"{self.get_namespace().rstrip('/')}/controller", message=message)
        err = None if self.tip is None or self.law.ff is None else np.linalg.norm(self.law.ff.reference_m - self.tip)
        st.values = [KeyValue(key="enabled", value=str(self.enabled)),
                     KeyValue(key="tip_error_m", value="" if err is None else f"{err:.5f}"),
                     KeyValue(key="saturated_channels", value=" ".join(
                         n for n, s in zip(self.names, self.law.saturated) if s))]
        st.values += [KeyValue(key=k, value=str(v)) for k, v in self.targets.items()]
        self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[st]))


def main(args: Sequence[str] | None = None) -> int:
    return run_node("controller", ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
