"""Template for your own tip controller: copy this file, replace `JacobianIntegralLaw`.

Run it in place of the built-in controller:

    bha bringup --no-controller                    # simulator + pressure_command in /bha
    python examples/own_controller.py --ros-args -r __ns:=/bha
    # in a ROS install: ros2 launch bha_ros bha.launch.py controller:=false

It subscribes `tip_target` (geometry_msgs/PointStamped, base frame, m) and `tip_pose`
(geometry_msgs/PoseStamped; the simulator's, or motion capture remapped onto it) and
publishes `pressure_setpoint` (bha_msgs/BellowsPressures, Pa gauge, by bellows name) at
`rate`. Every set-point passes the pressure_command gateway (range check, slew limit,
watchdog): stop publishing and the arm is vented after 1 s.

The law uses the package's control API: `bha_ros.control.model_adapter.ArmTipModel` gives
a model's static tip and its pressure Jacobian (m/Pa); `bha_ros.control.tip_controller.
TipController` is the built-in law (feedforward by inverse statics plus this feedback) if
you would rather start from it.
"""
from __future__ import annotations

import sys

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped, PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from bha_msgs.msg import BellowsPressures
from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.model.build import build_model
from bha_ros.names import BELLOWS_NAMES
from bha_ros.share import model_config_path


class JacobianIntegralLaw:
    """u <- clip(u + ki dt J(u)+ (target - tip_f), 0, u_max), tip_f the measured tip
    low-pass filtered with time constant filter_s (keeps the ~3 Hz swing out of the loop).
    No rclpy here: test it on the model alone."""

    def __init__(self, model: ArmTipModel, ki_per_s: float = 1.0, start_pa: float = 0.3e5,
                 max_pa: float = 1.2e5, filter_s: float = 0.1) -> None:
        self.model = model
        self.ki_per_s = ki_per_s
        self.max_pa = max_pa
        self.filter_s = filter_s
        self.u = np.full(len(BELLOWS_NAMES), start_pa)
        self.tip_f: np.ndarray | None = None

    def update(self, tip_m: np.ndarray, target_m: np.ndarray, dt_s: float) -> np.ndarray:
        """One control period: the new pressures, Pa, in BELLOWS_NAMES order."""
        alpha = dt_s / (self.filter_s + dt_s)
        self.tip_f = tip_m.copy() if self.tip_f is None else self.tip_f + alpha * (tip_m - self.tip_f)
        jacobian = self.model.tip_jacobian(self.u)
        self.u = np.clip(self.u + self.ki_per_s * dt_s * np.linalg.pinv(jacobian) @ (target_m - self.tip_f),
                         0.0, self.max_pa)
        return self.u


class OwnController(Node):
    def __init__(self) -> None:
        super().__init__("own_controller")
        rate = float(self.declare_parameter("rate", 20.0).value)
        ki = float(self.declare_parameter("ki", 1.0).value)
        self.law = JacobianIntegralLaw(ArmTipModel(build_model(model_config_path("full", ""))), ki_per_s=ki)
        self.dt_s = 1.0 / rate
        self.tip: np.ndarray | None = None
        self.target: np.ndarray | None = None
        self.pub = self.create_publisher(BellowsPressures, "pressure_setpoint", 10)
        self.create_subscription(PointStamped, "tip_target", self._on_target, 10)
        self.create_subscription(PoseStamped, "tip_pose", self._on_tip, 10)
        self.create_timer(self.dt_s, self._control)

    def _on_target(self, msg: PointStamped) -> None:
        self.target = np.array([msg.point.x, msg.point.y, msg.point.z])

    def _on_tip(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self.tip = np.array([p.x, p.y, p.z])

    def _control(self) -> None:
        if self.tip is None or self.target is None:
            return  # nothing to do before a target and a measurement arrived
        u = self.law.update(self.tip, self.target, self.dt_s)
        self.pub.publish(BellowsPressures(names=list(BELLOWS_NAMES), pressures=[float(v) for v in u]))


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = OwnController()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
