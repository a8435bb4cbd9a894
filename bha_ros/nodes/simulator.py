"""simulator node: steps an arm model at a fixed dt, paced to the wall clock.

Subscribes `sim/pressure_command` (BellowsPressures: the six bellows or all eight channels,
bha_ros.sim_command) and `tip_wrench` (WrenchStamped); publishes `pressure` (measured, after
the valve model, every channel the model has: eight for the full model, six for the paper
model), `arm_state` (with the rotation and gripper joints), `tip_pose`, `joint_states`,
`markers` (with the scene object), `/tf` (base -> plates -> tip -> rotation body -> gripper ->
fingers, and the scene object, at the arm_state rate and stamps), `/tf_static` (mount ->
base), `robot_description` (latched URDF), optionally `/clock`, and `/diagnostics` (all of
them ground truth), the latched claim `sim/arm_driver` (a second simulator in the namespace
refuses to start), and the arm's own sensors as the hardware reports them,
`pressure_readback`, `string_pots` and `board_sensors` (bha_ros.nodes.simulated_sensors);
serves `set_compressors_enabled` (std_srvs/SetBool: the simulated compressors, bha_ros.model.
air_supply) and its own (private) services `~/reset` (std_srvs/Trigger) and `~/pause`
(std_srvs/SetBool).

Commands above the model's or the hardware's pressure range and wrenches the model cannot
take are refused (the previous input stays). When a model step fails (no convergence, a
state that is not finite or outside the model's bounds) the node stops integrating and
publishes no state at all (neither from the failed step nor the last good one, which would
look fresh), reports ERROR with the cause on /diagnostics, and carries on from rest after
`~/reset`.
"""
from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from bha_msgs.msg import ArmState, BellowsPressures
from bha_ros.command.validate import Rejection
from bha_ros.errors import BhaError
from bha_ros.frames import ArmFrames, EndEffectorGeometry, mount_transform
from bha_ros.log_throttle import LogThrottle
from bha_ros.model.air_supply import AirSupply
from bha_ros.model.build import MODEL_KINDS, build_model
from bha_ros.model.end_effector import EndEffectorParams
from bha_ros.model.interface import ArmModel
from bha_ros.model.valves import ValveModel
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, DEFAULT_NAMESPACE, END_EFFECTOR_NAMES
from bha_ros.nodes import arm_driver, convert
from bha_ros.nodes.parameters import ParamSpec, declare_all, on_change
from bha_ros.nodes.runner import run_node
from bha_ros.nodes.simulated_sensors import SENSOR_PARAMS, SimulatedSensors
from bha_ros.nodes.tf_broadcast import ArmTfBroadcaster
from bha_ros.nodes.viewer_topics import publish_robot_description
from bha_ros.nodes.virtual_terminal import TERMINAL_PARAMS, VirtualTerminal
from bha_ros.pacer import RealTimePacer
from bha_ros.robot_model import EndEffectorDrawing, rest_geometry, urdf
from bha_ros.scene_object import Grasp, GraspOutput, SceneObject
from bha_ros.share import model_config_path
from bha_ros.sim_command import apply_command
from bha_ros.snapshot import ArmSnapshot
from bha_ros.snapshot_msgs import NO_JOINTS, JointValues
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

PARAMS = (
    ParamSpec("model", "full", "Arm model: full (3-D, pressure-driven) or paper (the seed's planar model)",
              read_only=True, choices=MODEL_KINDS),
    ParamSpec("model_config", "", "Model config YAML; empty = share/bha_ros/config/arm.yaml or paper.yaml",
              read_only=True),
    ParamSpec("dt", 0.0, "Integration step, s; 0 = the model config's default", minimum=0.0, maximum=0.05,
              read_only=True),
    ParamSpec("real_time_factor", 1.0, "Simulated seconds per wall second; 0 = as fast as possible",
              minimum=0.0, maximum=1000.0),
    ParamSpec("publish_rate", 100.0, "Rate of arm_state, tip_pose, pressure, joint_states, Hz (simulated time)",
              minimum=1.0, maximum=1000.0, read_only=True),
    ParamSpec("markers_rate", 20.0, "Rate of the RViz/Foxglove markers, Hz (0 = off)", minimum=0.0,
              maximum=1000.0, read_only=True),
    ParamSpec("publish_clock", False, "Publish simulated time on /clock", read_only=True),
    ParamSpec("publish_on_command", False,
              "Also publish pressure and arm_state as soon as a command arrives (lowest latency)"),
    ParamSpec("valve_time_constant", 0.05, "Valve terminal pressure lag, s (0 = none; estimate)",
              minimum=0.0, maximum=5.0),
    ParamSpec("valve_rate_limit", 1.5e6, "Largest pressure slope of the valve terminal, Pa/s (0 = none; estimate)",
              minimum=0.0, maximum=1e9),
    ParamSpec("frame_prefix", "bha_", "Prefix of the arm's frame ids: <prefix>base (every pose and point "
              "is in it), <prefix>section1_plate, <prefix>section2_plate, <prefix>tip", read_only=True),
    ParamSpec("mount_frame", "world", "Parent of <prefix>base on /tf_static (e.g. the robot's base_link)",
              read_only=True),
    ParamSpec("mount_xyz", [0.0, 0.0, 0.0], "Position of <prefix>base in mount_frame, m", read_only=True),
    ParamSpec("mount_rpy", [0.0, 0.0, 0.0], "Orientation of <prefix>base in mount_frame: roll, pitch, yaw, rad",
              read_only=True),
    ParamSpec("start_paused", False, "Start with the simulation paused", read_only=True),
    ParamSpec("compressors_enabled", True, "Compressors on at start (service set_compressors_enabled "
              "switches them)", read_only=True),
    ParamSpec("object.enabled", False, "Put one object in the scene for the gripper (full model only)",
              read_only=True),
    ParamSpec("object.position", [0.0, 0.0, 0.3], "The object's centre at start, in <prefix>base, m",
              read_only=True),
    ParamSpec("object.mass", 0.1, "The object's mass, kg (the payload while held)", minimum=1e-6,
              maximum=10.0, read_only=True),
    ParamSpec("object.width", 0.03, "The object's width across the fingers, m (the gripper stalls there)",
              minimum=1e-4, maximum=1.0, read_only=True),
    ParamSpec("object.capture_distance", 0.01, "How near the gripper's tool centre the object's centre must "
              "be to be caught when the gripper closes, m", minimum=1e-4, maximum=1.0, read_only=True),
    arm_driver.DRIVER_CHECK,
) + SENSOR_PARAMS + TERMINAL_PARAMS

# Marker sizes, for drawing only: the bellows' mean radius (Behl et al. 2012, Table 1) and
# the plate radius estimated in config/arm.yaml.
_DRAWN_BELLOWS_RADIUS_M = 0.0341
_DRAWN_PLATE_RADIUS_M = 0.075
# While paused the frozen state is repeated this often, s.
_FROZEN_REPEAT_S = 1.0


def end_effector_of(model: ArmModel) -> EndEffectorParams | None:
    """The model's end effector (the full model's rotation section and gripper; it then takes
    all eight channels and has `set_payload`), None without one (the paper model)."""
    return getattr(model, "end_effector", None)


class SimulatorNode(Node):
    def __init__(self) -> None:
        super().__init__("simulator", namespace=DEFAULT_NAMESPACE)
        self.p = declare_all(self, PARAMS)
        # One simulated arm per namespace: a second simulator would publish a second arm's state
        # on the same topics (latched sim/arm_driver; bha_ros.nodes.arm_driver).
        self._driver_claim = arm_driver.claim(self, "sim/arm_driver", self.p["driver_check"], what="simulated")
        arm_driver.step_down_if_newer(self, "sim/arm_driver", what="simulated")
        config = model_config_path(self.p["model"], self.p["model_config"])
        overrides = {"dt_s": self.p["dt"]} if self.p["dt"] > 0 else {}
        self.model = build_model(config, **overrides)
        self.end_effector = end_effector_of(self.model)
        # Every channel the model takes: the bellows, then rotation and gripper if it has them.
        self.names = tuple(CHANNEL_NAMES if self.end_effector is not None else self.model.bellows_names)
        self.bellows_names = self.names[:len(BELLOWS_NAMES)]
        self.dt = float(self.model.dt_s)
        self.valves = ValveModel(len(self.names), self.p["valve_time_constant"], self.p["valve_rate_limit"])
        self.supply = AirSupply(self.p["compressors_enabled"])
        # the highest command both the hardware and the model take
        self.max_command_pa = min(HARDWARE_MAX_PRESSURE_PA, self.model.pressure_range_pa[1])
        self.command_pa = np.zeros(len(self.names))
        self.grasp = self._scene_object()
        self._grasp_out = GraspOutput(False, 0.0, None)
        self.wrench = np.zeros(6)
        self.paused = bool(self.p["start_paused"])
        self.failed: str | None = None
        self.counts = {"commands": 0, "rejected": 0, "rejected_wrenches": 0, "steps": 0, "overruns": 0,
                       "grasps": 0}
        self.warnings = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        self.snap: ArmSnapshot = self.model.reset()
        self._warned_ignored = False
        self._state_msg: ArmState | None = None
        self._last_frozen_publish = -1e9
        on_change(self, PARAMS, self.p, self._apply_parameters, self._check_parameters)
        self.sensors = SimulatedSensors(self, self.p, self.names)
        self.terminal = VirtualTerminal(self, self.p, self.names) if self.p["can_terminal"] else None

        qos = QoSProfile(depth=10)
        # As the virtual arm the gateway publishes `pressure` (its CAN read-back, as on
        # hardware); the valves' true output then goes to sim/true_pressure.
        self.pub_pressure = self.create_publisher(BellowsPressures, "sim/true_pressure" if self.p["can_terminal"]
                                                  else "pressure", qos)
        self.pub_state = self.create_publisher(ArmState, "arm_state", qos)
        self.pub_tip = self.create_publisher(PoseStamped, "tip_pose", qos)
        self.pub_joints = self.create_publisher(JointState, "joint_states", qos)
        self.pub_markers = self.create_publisher(MarkerArray, "markers", qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        self.pub_clock = self.create_publisher(Clock, "/clock", qos) if self.p["publish_clock"] else None
        self.create_subscription(BellowsPressures, "sim/pressure_command", self._on_command, qos)
        self.create_subscription(WrenchStamped, "tip_wrench", self._on_wrench, qos)
        self.create_service(SetBool, "set_compressors_enabled", self._on_compressors)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)

        self.publish_period = 1.0 / self.p["publish_rate"]
        self.steps_per_publish = max(1, int(round(self.publish_period / self.dt)))
        mr = self.p["markers_rate"]
        self.steps_per_markers = max(1, int(round(1.0 / (mr * self.dt)))) if mr > 0 else 0
        self._start_frames()
        rtf = self.p["real_time_factor"]
        self.pacer = RealTimePacer(self.dt, self.steps_per_publish, rtf)
        self._anchor()
        self.timer = self.create_timer(self.publish_period / rtf if rtf > 0 else 0.0, self._tick)
        self.create_timer(1.0, self._publish_diagnostics)
        self._publish_all(markers=True)
        self.get_logger().info(
            f"model {self.p['model']} from {config}, dt {self.dt * 1e3:g} ms, "
            f"real-time factor {rtf:g}, publishing at {self.p['publish_rate']:g} Hz")

    def _scene_object(self) -> Grasp | None:
        if not self.p["object.enabled"]:
            return None
        if self.end_effector is None:
            raise BhaError(f"parameter object.enabled: the {self.p['model']} model has no gripper; "
                           f"a scene object needs model:=full")
        obj = SceneObject.from_parameters(list(self.p["object.position"]), self.p["object.mass"],
                                          self.p["object.width"], self.p["object.capture_distance"])
        lo, hi = self.end_effector.gripper_limits_m
        if not lo < obj.width_m < hi:
            raise BhaError(f"parameter object.width = {obj.width_m:g} m: the gripper opens {lo:g} to {hi:g} m; "
                           f"allowed: strictly between")
        return Grasp(obj)

    def _start_frames(self) -> None:
        """/tf, /tf_static and the latched robot_description (URDF of the rest geometry)."""
        self.frames = ArmFrames(self.p["frame_prefix"], sections=len(self.snap.plate_poses))
        mount = mount_transform(self.frames, self.p["mount_frame"], list(self.p["mount_xyz"]),
                                list(self.p["mount_rpy"]))
        ee = self.end_effector
        self.ee_geometry = None if ee is None else EndEffectorGeometry(gripper_centre_m=ee.gripper_centre_m)
        self.tf = ArmTfBroadcaster(self, self.frames, mount, self._header().stamp, self.ee_geometry)
        geometry = rest_geometry(_DRAWN_PLATE_RADIUS_M, self.snap.plate_poses)
        drawing = None if ee is None or self.ee_geometry is None else EndEffectorDrawing(
            self.ee_geometry, ee.rotation_limits_rad, ee.gripper_limits_m)
        self.pub_description = publish_robot_description(self, urdf(self.frames, geometry, end_effector=drawing))

    # --- time keeping -----------------------------------------------------------------
    def _anchor(self) -> None:
        self.pacer.anchor(time.monotonic(), self.snap.time_s)

    def _tick(self) -> None:
        if self.failed:
            return  # nothing to publish: the last good state is not the arm's state now
        if self.paused:
            # Frozen: the state is repeated once a second only, so a viewer or node that
            # joins now sees the arm, and a bag gets no flood of identical frames.
            now = time.monotonic()
            if now - self._last_frozen_publish >= _FROZEN_REPEAT_S:
                self._last_frozen_publish = now
                self._publish_all(markers=True)
            return
        # At most one publish period per call, so commands are taken in between; a
        # simulation that is behind is called again at once by the timer.
        due = self.pacer.due(time.monotonic(), self.snap.time_s)
        if due.overrun:
            self.counts["overruns"] += 1
            self.warnings.warn("overrun", "simulation cannot keep up with real_time_factor; re-anchoring")
        steps = due.steps
        while steps > 0:
            # up to the next publish point in one model call
            block = min(steps, self.steps_per_publish - self.counts["steps"] % self.steps_per_publish)
            if not self._advance(block):
                break
            steps -= block
            if self.counts["steps"] % self.steps_per_publish == 0:
                markers = bool(self.steps_per_markers) and self.counts["steps"] % self.steps_per_markers == 0
                self._publish_all(markers=markers)

    def _valve_step(self) -> np.ndarray:
        """One step of the valves; without supply no channel rises above what it holds."""
        held = self.valves.pressure_pa.copy()
        self.valves.pressure_pa = self.supply.limit(held, self.valves.step(self.command_pa, self.dt))
        return self.valves.pressure_pa.copy()

    def _advance(self, steps: int) -> bool:
        """`steps` steps, the valve model's pressure changing every step."""
        if self.terminal is not None:
            self.command_pa = self.terminal.command_pa(self.valves.pressure_pa)
        pressures = np.array([self._valve_step() for _ in range(steps)])
        try:
            self.snap = self.model.advance(pressures, self.wrench)
        except BhaError as exc:
            self.failed = str(exc)
            self.get_logger().error(f"model step failed, simulation stopped (call ~/reset): {exc}")
            return False
        self.counts["steps"] += steps
        self._update_grasp()
        if self.terminal is not None:
            self.terminal.report(self.snap.time_s, pressures[-1])
        return True

    # --- the end effector and the scene object -------------------------------------------
    def _end_effector_state(self) -> tuple[float, float, float, float] | None:
        """(angle rad, rate rad/s, opening m, rate m/s) of the model's end effector; None without one."""
        if self.end_effector is None:
            return None
        angle, rate, opening, opening_rate = (float(v) for v in self.snap.end_effector_state)
        return angle, rate, opening, opening_rate

    def _update_grasp(self) -> None:
        """After a model call: catch, carry or let go of the object, and tell the model."""
        state = self._end_effector_state()
        if self.grasp is None or state is None:
            return
        out = self.grasp.update(self.snap.gripper_pose, state[2])
        if out != self._grasp_out:
            if out.held and not self._grasp_out.held:
                self.counts["grasps"] += 1
                self.get_logger().info(f"object held ({self.grasp.obj.mass_kg:g} kg)")
            elif self._grasp_out.held and not out.held:
                self.get_logger().info("object released")
            self._grasp_out = out
            self._apply_grasp(out)

    def _apply_grasp(self, out: GraspOutput) -> None:
        """The held object's mass (kg) on the model, and the width (m) its gripper stalls at."""
        self.model.set_payload(out.payload_kg, out.stall_width_m)  # type: ignore[attr-defined]

    # --- inputs ------------------------------------------------------------------------
    def _on_command(self, msg: BellowsPressures) -> None:
        if self.terminal is not None:
            self.counts["rejected"] += 1
            self.warnings.warn("command ignored", "sim/pressure_command ignored: commands come over CAN (can_terminal)")
            return
        # The gateway validated it already; the same check here keeps a stray publisher on
        # sim/pressure_command from stopping the model with a value it cannot take.
        command = apply_command(list(msg.names), list(msg.pressures), self.command_pa, self.names,
                                self.max_command_pa)
        if isinstance(command, Rejection):
            self.counts["rejected"] += 1
            self.warnings.warn(f"command {command.reason.value}", f"sim/pressure_command rejected: {command}")
            return
        if command.ignored and not self._warned_ignored:
            self._warned_ignored = True
            self.get_logger().warning(f"sim/pressure_command: {', '.join(command.ignored)} commanded, but the "
                                      f"{self.p['model']} model has no end effector; ignored (warned once)")
        self.counts["commands"] += 1
        self.command_pa = command.pressures_pa
        if self.p["publish_on_command"]:
            self._publish_state_now(command.pressures_pa)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        w = np.array([f.x, f.y, f.z, t.x, t.y, t.z], float)
        try:
            self.model.check_tip_wrench(w)
        except BhaError as exc:
            self.counts["rejected_wrenches"] += 1
            self.warnings.warn("tip_wrench", f"tip_wrench rejected, previous one stays: {exc}")
            return
        self.wrench = w

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.snap = self.model.reset()
        self.valves.reset()
        if self.terminal is not None:
            self.terminal.reset()
        self.command_pa = np.zeros(len(self.names))
        self.wrench = np.zeros(6)
        self.failed = None
        self.counts["steps"] = 0
        if self.grasp is not None:
            self.grasp.reset()
            self._grasp_out = GraspOutput(False, 0.0, None)
            self._apply_grasp(self._grasp_out)
        self._anchor()
        self._publish_all(markers=True)
        response.success, response.message = True, "arm at rest, t = 0, pressures and tip wrench zero"
        return response

    def _on_compressors(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        """The simulated supply changes at once (bha_ros.model.air_supply): the reply follows the change."""
        self.supply.compressors_enabled = bool(request.data)
        self.sensors.publish_board(self._header(), self.supply)
        response.success = True
        response.message = ("compressors on: supply at pressure" if request.data else
                            "compressors off: supply pressure low, the valves cannot raise any pressure")
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.paused = bool(request.data)
        if not self.paused:
            self._anchor()
        if not self.failed:
            self._publish_all(markers=True)
        response.success, response.message = True, "paused" if self.paused else "running"
        return response

    def _check_parameters(self, proposed: dict) -> str | None:
        if (proposed["real_time_factor"] > 0) != (self.p["real_time_factor"] > 0):
            return "switching between paced and as-fast-as-possible needs a restart"
        return None

    def _apply_parameters(self, changed: dict) -> None:
        if "real_time_factor" in changed:
            self.pacer.set_real_time_factor(self.p["real_time_factor"])
            self.timer.timer_period_ns = int(self.publish_period / self.p["real_time_factor"] * 1e9)
            self._anchor()
        self.valves.time_constant_s = self.p["valve_time_constant"]
        self.valves.rate_limit_pa_per_s = self.p["valve_rate_limit"]

    # --- outputs -----------------------------------------------------------------------
    def _header(self) -> Header:
        return Header(stamp=convert.stamp(self.snap.time_s) if self.pub_clock else self.get_clock().now().to_msg(),
                      frame_id=self.frames.base)

    def _publish_state_now(self, command_pa: np.ndarray) -> None:
        """The low-latency path of publish_on_command: arm_state, then pressure, now.

        The shape is the last published one (shared with that message, which is not
        changed); the pressure is the command itself when the valve model is off (it then
        passes commands through unchanged), else the valves' current output.
        """
        last = self._state_msg
        if last is None or self.failed:
            return
        lag_off = self.p["valve_time_constant"] == 0 and self.p["valve_rate_limit"] == 0
        pressures = [float(v) for v in (command_pa if lag_off else self.valves.pressure_pa)]
        header = self._header()
        bellows = len(self.bellows_names)
        msg = ArmState(header=header, bellows_names=last.bellows_names, pressures=pressures[:bellows],
                       bellows_lengths=last.bellows_lengths, node_counts=last.node_counts,
                       node_positions=last.node_positions, plate_poses=last.plate_poses,
                       tip_pose=last.tip_pose, tip_velocity=last.tip_velocity, joint_names=last.joint_names,
                       joint_pressures=pressures[bellows:], joint_positions=last.joint_positions,
                       joint_velocities=last.joint_velocities)
        self.pub_state.publish(msg)
        self.pub_pressure.publish(convert.pressures_msg(header, self.names, np.asarray(pressures)))

    def _joints(self) -> JointValues:
        """The end effector's joints now (none without one): rotation, gripper."""
        state = self._end_effector_state()
        if state is None:
            return NO_JOINTS
        bellows = len(self.bellows_names)
        angle, rate, opening, opening_rate = state
        return JointValues(END_EFFECTOR_NAMES, tuple(float(v) for v in self.valves.pressure_pa[bellows:]),
                           (angle, opening), (rate, opening_rate))

    def _publish_all(self, markers: bool) -> None:
        header = self._header()
        snap = self.snap
        snap.pressures_pa = self.valves.pressure_pa.copy()
        joints = self._joints()
        rotation_opening = (joints.positions[0], joints.positions[1]) if joints.names else None
        object_pose = None if self.grasp is None else self.grasp.pose7
        self._state_msg = convert.arm_state_msg(header, self.bellows_names, snap, joints)
        self.pub_state.publish(self._state_msg)
        self.pub_pressure.publish(convert.pressures_msg(header, self.names, snap.pressures_pa))
        self.pub_tip.publish(convert.tip_pose_msg(header, snap))
        self.tf.publish(header.stamp, snap, rotation_opening, object_pose)
        self.pub_joints.publish(convert.joint_state_msg(header, self.bellows_names, snap, rotation_opening))
        # The paper model has no gripper: its foil pot reads a closed one (opening 0 m).
        self.sensors.offer(header, snap, snap.pressures_pa, rotation_opening[1] if rotation_opening else 0.0,
                           self.supply)
        if markers:
            msg = convert.markers_msg(header, self.bellows_names, snap, _DRAWN_BELLOWS_RADIUS_M,
                                      _DRAWN_PLATE_RADIUS_M)
            if self.grasp is not None:
                msg.markers.append(convert.object_marker(header, self.grasp.pose7, self.grasp.obj.width_m,
                                                         self.grasp.held))
            self.pub_markers.publish(msg)
        if self.pub_clock:
            self.pub_clock.publish(Clock(clock=convert.stamp(snap.time_s)))

    def _publish_diagnostics(self) -> None:
        self.warnings.flush()
        level = DiagnosticStatus.ERROR if self.failed else DiagnosticStatus.OK
        message = self.failed or ("paused" if self.paused else "running")
        status = DiagnosticStatus(level=level, name=f"{self.get_namespace().rstrip('/')}/simulator",
                                  message=message, hardware_id="simulation")
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self.counts.items()]
        status.values.append(KeyValue(key="sim_time_s", value=f"{self.snap.time_s:.3f}"))
        status.values.append(KeyValue(key="compressors_enabled", value=str(self.supply.compressors_enabled)))
        status.values.append(KeyValue(key="supply_pressure_low", value=str(self.supply.supply_pressure_low)))
        if self.grasp is not None:
            status.values.append(KeyValue(key="object_held", value=str(self.grasp.held)))
        self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[status]))


    def close(self) -> None:
        if self.terminal is not None:
            self.terminal.close()


def main(args: Sequence[str] | None = None) -> int:
    return run_node("simulator", SimulatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
