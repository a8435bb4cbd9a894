"""The node suite in one table: which nodes run for a set of options, with which parameters.

`bha bringup`, the launch file (launch/bha.launch.py) and `bha demo` all build their
processes from `suite_table`, so the three start the same graph.

Pure: no rclpy, no processes (bha_ros.processes starts what this describes).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum

from bha_ros.errors import BhaError
from bha_ros.names import DEFAULT_NAMESPACE

BACKENDS = ("sim", "can")
MODELS = ("full", "paper")
# The controller's measured tip: the estimator's, the simulator's truth, or any PoseStamped topic.
FEEDBACK_KINDS = ("estimate", "truth")


@dataclass(frozen=True)
class SuiteOptions:
    """What a user chooses when bringing the suite up (bringup's options, the launch arguments).

    Attributes:
        backend: sim (the simulator is the arm) or can (the valve terminal over CAN).
        model: the simulator's model, full or paper (the paper model does not bend with
            pressure: no controller or estimator then).
        namespace: of every node.
        controller: start the estimator and the tip controller.
        record: bag folder for the recorder; empty = no recorder.
        feedback: the controller's measured tip: estimate, truth or a PoseStamped topic.
        can_config, interface, channel: which terminal (backend can); empty = config/can.yaml's.
        virtual_arm_bus: backend can: URL of a loopback CAN bus on which the simulator is the
            valve terminal (a rehearsal without hardware); empty = real hardware.
        watchdog_port: backend can: UDP port on 127.0.0.1 of the gateway's independent watchdog
            (gateway_watchdog, the dead man's switch); every CAN suite has one.
        sim_time: the simulator publishes /clock and the gateway, estimator and controller run
            on it (the demo: simulated time stays true when the model is slower than real
            time); the recorder keeps the wall clock for its receive times.
        view: also start the viewer (a Foxglove WebSocket server on the suite's topics,
            127.0.0.1:8765 by its params file; `bha view` starts one on its own).
        robotino_bridge: also start the robotino_bridge, the vendor's interface
            (robotino_msgs on /bha_readings, /set_bha_pressures, /set_compressor_enabled).
        policy: a policy file (bha_ros.learn.policy) the controller runs as its control law
            instead of the tip controller; empty = the tip controller. Needs the controller.
        overrides: per executable, parameters over the table's (a scenario's tuning); they
            may not change what the table decides (backend, model, topics).
    """

    backend: str = "sim"
    model: str = "full"
    namespace: str = DEFAULT_NAMESPACE
    controller: bool = True
    record: str = ""
    feedback: str = "estimate"
    can_config: str = ""
    interface: str = ""
    channel: str = ""
    virtual_arm_bus: str = ""
    watchdog_port: int = 0
    sim_time: bool = False
    view: bool = False
    robotino_bridge: bool = False
    policy: str = ""
    overrides: Mapping[str, Mapping[str, object]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise BhaError(f"backend {self.backend!r} not allowed; allowed: {', '.join(BACKENDS)}")
        if self.model not in MODELS:
            raise BhaError(f"model {self.model!r} not allowed; allowed: {', '.join(MODELS)}")
        if not self.feedback:
            raise BhaError(f"feedback must be {', '.join(FEEDBACK_KINDS)} or a PoseStamped topic, not empty")
        bus = any((self.can_config, self.interface, self.channel))
        if self.backend == "sim" and bus:
            raise BhaError("--can-config, --interface and --channel need --backend can")
        if self.backend == "sim" and self.virtual_arm_bus:
            raise BhaError("--virtual-arm needs --backend can (the sim backend has no CAN bus)")
        if self.virtual_arm_bus and bus:
            raise BhaError("--virtual-arm brings its own loopback bus: drop --can-config, --interface and "
                           "--channel")
        if self.backend == "can" and not 1 <= self.watchdog_port <= 65535:
            raise BhaError(f"watchdog_port {self.watchdog_port}: the CAN backend runs with an independent "
                           "watchdog on a UDP port 1..65535 of 127.0.0.1")
        if self.backend == "sim" and self.watchdog_port:
            raise BhaError("watchdog_port: the independent watchdog guards the CAN backend's terminal only")
        if self.policy and not self.runs_controller:
            raise BhaError("--policy runs on the controller: it needs the controller (not --no-controller, "
                           "not --model paper)")
        unknown = sorted(set(self.overrides) - set(EXECUTABLES))
        if unknown:
            raise BhaError(f"overrides for {', '.join(unknown)}: not a node of the suite "
                           f"({', '.join(EXECUTABLES)})")

    @property
    def runs_controller(self) -> bool:
        """The controller (and its estimator) run: asked for, and the arm bends with pressure
        (the simulator's paper model does not; on the CAN backend the real arm does)."""
        return self.controller and not (self.backend == "sim" and self.model == "paper")


class Role(IntEnum):
    """What a process is to the suite; the value is its stop order (higher stops later)."""

    NODE = 0
    WATCHDOG = 1
    TERMINAL = 2


@dataclass(frozen=True)
class NodeSpec:
    """One node of the suite.

    Attributes:
        executable: the bha_ros executable (`ros2 run bha_ros <executable>`).
        parameters: over its installed params file config/<executable>.yaml; for a process
            that is not a ROS node (`ros` false), its command-line options (--name value).
        role: NODE; WATCHDOG: the gateway's dead man's switch, up (answering) before the
            gateway starts, stopped after it, left running if the supervisor dies; TERMINAL:
            the simulator as the valve terminal of a virtual arm: the nodes after it wait
            until its terminal answers, and it stops last (everything vents through it).
        ros: a ROS node (started with --ros-args and its params file).
    """

    executable: str
    parameters: dict[str, object] = field(default_factory=dict)
    role: Role = Role.NODE
    ros: bool = True

    def options(self) -> list[str]:
        """A process that is not a ROS node: its parameters as command-line options."""
        return [item for key, value in self.parameters.items() for item in (f"--{key.replace('_', '-')}", str(value))]

    @property
    def params_file(self) -> str:
        """The installed params file, relative to share/bha_ros (it may not exist)."""
        return f"config/{self.executable}.yaml"


EXECUTABLES = ("simulator", "gateway_watchdog", "pressure_command", "estimator", "controller", "robotino_bridge",
               "recorder", "viewer")
# What the table sets from the options: a scenario's overrides may not replace these.
_DECIDED = {"simulator": ("model", "can_terminal"), "gateway_watchdog": ("port", "interface", "channel", "can_config"),
            "pressure_command": ("backend", "interface", "channel", "can_config", "watchdog_port"),
            "estimator": ("pressure_topic",), "controller": ("feedback", "policy", "pressure_topic"),
            "robotino_bridge": ("backend", "pressure_topic"), "recorder": ("output",), "viewer": ()}


def suite_table(options: SuiteOptions) -> list[NodeSpec]:
    """The nodes to start for `options`, in start order."""
    o = options
    clock = {"use_sim_time": True} if o.sim_time else {}
    nodes: list[NodeSpec] = []
    if o.backend == "sim" or o.virtual_arm_bus:
        simulator: dict[str, object] = {"model": o.model}
        if o.sim_time:
            simulator["publish_clock"] = True
        if o.virtual_arm_bus:
            simulator["can_terminal"] = f"remote:{o.virtual_arm_bus}"
        nodes.append(NodeSpec("simulator", simulator, Role.TERMINAL if o.virtual_arm_bus else Role.NODE))
    gateway: dict[str, object] = {"backend": o.backend, **clock}
    if o.backend == "can":
        # Which terminal: the virtual arm's loopback bus, or the user's (empty = can.yaml's).
        bus = ({"interface": "remote", "channel": o.virtual_arm_bus} if o.virtual_arm_bus else
               {k: v for k, v in (("can_config", o.can_config), ("interface", o.interface),
                                  ("channel", o.channel)) if v})
        nodes.append(NodeSpec("gateway_watchdog", {"port": o.watchdog_port, **bus}, Role.WATCHDOG, ros=False))
        gateway.update(bus, watchdog_port=o.watchdog_port)
        if o.virtual_arm_bus:
            gateway["autostart"] = True  # a simulation: no manual activation step
    nodes.append(NodeSpec("pressure_command", gateway))
    # The estimator and the bridge read the measured pressures: in simulation the
    # terminal-like read-back, over CAN the gateway's read-back (as on hardware).
    pressures = "pressure_readback" if o.backend == "sim" else "pressure"
    if o.runs_controller:
        nodes.append(NodeSpec("estimator", {"pressure_topic": pressures, **clock}))
        controller: dict[str, object] = {"model": "full", "feedback": o.feedback, **clock}
        if o.policy:
            controller.update(policy=o.policy, pressure_topic=pressures)  # its observation's pressures
        nodes.append(NodeSpec("controller", controller))
    if o.robotino_bridge:
        nodes.append(NodeSpec("robotino_bridge", {"backend": o.backend, "pressure_topic": pressures, **clock}))
    if o.record:
        nodes.append(NodeSpec("recorder", {"output": o.record}))
    if o.view:
        nodes.append(NodeSpec("viewer"))
    return [_with_overrides(node, o.overrides.get(node.executable, {})) for node in nodes]


def _with_overrides(node: NodeSpec, overrides: Mapping[str, object]) -> NodeSpec:
    decided = sorted(set(overrides) & set(_DECIDED[node.executable]))
    if decided:
        raise BhaError(f"{node.executable}: {', '.join(decided)}: set by the suite's options, not by "
                       "overrides")
    return NodeSpec(node.executable, {**node.parameters, **overrides}, node.role, node.ros)
