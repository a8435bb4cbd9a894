"""Start the node suite as child processes (what `ros2 launch` does in a ROS install).

ros2cli and launch are not on PyPI; this finds each executable the way `ros2 run` does
(the ament index: <prefix of bha_ros>/lib/bha_ros/<name>), starts it with a namespace and
its params file, and stops every child cleanly: SIGINT, then SIGTERM, then SIGKILL.
No rclpy here.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from bha_ros.cli_args import add_namespace
from bha_ros.errors import BhaError

PACKAGE = "bha_ros"


def find_executable(name: str, package: str = PACKAGE) -> Path:
    """The file `ros2 run <package> <name>` would start.

    Raises:
        BhaError: the package is not in the ament index or has no such executable.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise BhaError(f"package {package!r} not found in the ament index (AMENT_PREFIX_PATH); "
                       "run `make setup` and `. scripts/env.sh`") from None
    exe = prefix / "lib" / package / name
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        lib = prefix / "lib" / package
        available = sorted(p.name for p in lib.glob("*")) if lib.is_dir() else []
        raise BhaError(f"no executable {name!r} in package {package!r} (found: {', '.join(available) or 'none'})")
    return exe


def share_file(relative: str, package: str = PACKAGE) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package)) / relative


@dataclass
class NodeProcess:
    """One node to start: executable name, ROS arguments, log name and its process once started."""

    executable: str
    ros_args: list[str] = field(default_factory=list)
    process: subprocess.Popen | None = None
    name: str = ""  # log file and lookup name; empty = the executable's
    # Called with the started process; returns once the node is ready for the next ones.
    ready: Callable[[subprocess.Popen], None] | None = None
    stop_last: bool = False  # stopped after the others (the virtual arm: the gateway vents through it)

    def __post_init__(self) -> None:
        self.name = self.name or self.executable

    def command(self) -> list[str]:
        return [str(find_executable(self.executable)), "--ros-args", *self.ros_args]


def node_args(namespace: str | None, params_file: Path | None, overrides: Mapping[str, object],
              remaps: dict[str, str] | None = None) -> list[str]:
    """ROS arguments: namespace (None keeps the node's own), params file, -p overrides, -r remaps."""
    args = [] if namespace is None else ["-r", f"__ns:=/{namespace.strip('/')}"]
    for source, target in (remaps or {}).items():
        args += ["-r", f"{source}:={target}"]
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    for key, value in overrides.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        args += ["-p", f"{key}:={text}"]
    return args


class Suite:
    """Node processes started together or one by one (bringup, demo, tests, benchmarks);
    a context manager that always stops them all.

    Args:
        nodes: started on `__enter__`; `start` adds more later.
        env: environment of every child (None: ours).
        log_dir: each child's output goes to log_dir/<name>.log (None: our stdout/stderr).
    """

    def __init__(self, nodes: list[NodeProcess] | None = None, env: dict[str, str] | None = None,
                 log_dir: Path | None = None) -> None:
        self.nodes: list[NodeProcess] = []
        self._pending = list(nodes or [])
        self.env = env
        self.log_dir = log_dir

    def __enter__(self) -> Suite:
        try:
            for node in self._pending:
                self.start(node)
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self, node: NodeProcess) -> subprocess.Popen:
        """Start one node now."""
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = open(self.log_dir / f"{node.name}.log", "w")
        # Own session: a terminal's Ctrl-C reaches only us, and we forward exactly one
        # SIGINT to each child (a second one would cut short a node's clean stop).
        node.process = subprocess.Popen(node.command(), env=self.env, stdout=out,
                                        stderr=subprocess.STDOUT if out else None,
                                        start_new_session=True)
        if out is not None:
            out.close()  # the child holds its own copy
        self.nodes.append(node)
        if node.ready is not None:
            node.ready(node.process)
        return node.process

    def node(self, name: str) -> NodeProcess:
        """The node last started under `name`."""
        for n in reversed(self.nodes):
            if n.name == name:
                return n
        raise KeyError(f"no started node named {name!r}")

    def log(self, name: str) -> str:
        """The output of node `name` so far (needs log_dir)."""
        assert self.log_dir is not None, "Suite started without log_dir"
        return (self.log_dir / f"{name}.log").read_text()

    def failed(self) -> list[tuple[str, int]]:
        """Children that have exited, with their exit codes."""
        return [(n.name, n.process.returncode) for n in self.nodes
                if n.process is not None and n.process.poll() is not None]

    def stop_node(self, name: str, grace_s: float = 10.0) -> int:
        """Stop one node like `stop`; its exit code."""
        node = self.node(name)
        self._stop([node], grace_s)
        assert node.process is not None
        return node.process.returncode

    def stop(self, grace_s: float = 5.0) -> dict[str, int]:
        """SIGINT every child, then SIGTERM and SIGKILL those that do not exit in time; nodes
        marked `stop_last` after the others."""
        for last in (False, True):
            self._stop([n for n in self.nodes if n.stop_last == last], grace_s)
        return {n.name: n.process.returncode for n in self.nodes if n.process is not None}

    @staticmethod
    def _stop(nodes: list[NodeProcess], grace_s: float) -> None:
        running = [(n.name, n.process) for n in nodes if n.process is not None and n.process.poll() is None]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            for _, process in running:
                if process.poll() is None:
                    process.send_signal(sig)
            deadline = time.monotonic() + grace_s
            while time.monotonic() < deadline and any(process.poll() is None for _, process in running):
                time.sleep(0.02)
            running = [(name, process) for name, process in running if process.poll() is None]
            if not running:
                break
            print(f"bha: {', '.join(name for name, _ in running)} did not stop on {sig.name}",
                  file=sys.stderr)


def installed_node(executable: str, namespace: str, overrides: Mapping[str, object],
                   remaps: dict[str, str] | None = None) -> NodeProcess:
    """An installed executable with its installed params file (if any), overrides and remaps."""
    params = share_file(f"config/{executable}.yaml")
    return NodeProcess(executable, node_args(namespace, params if params.is_file() else None, overrides, remaps))


@dataclass(frozen=True)
class CanBus:
    """Which terminal the CAN backend talks to: the gateway's can_config/interface/channel
    parameters, also used by the failsafe vent (empty: the installed config/can.yaml's)."""

    can_config: str = ""
    interface: str = ""
    channel: str = ""

    def overrides(self) -> dict[str, object]:
        return {k: v for k, v in (("can_config", self.can_config), ("interface", self.interface),
                                  ("channel", self.channel)) if v}


def virtual_arm_node(namespace: str, overrides: dict[str, object], bus_url: str) -> NodeProcess:
    """The simulator as the valve terminal on the loopback bus; the nodes after it start once
    its terminal answers (the gateway's start-up would otherwise find no terminal)."""
    from bha_ros.can.virtual_arm import wait_for_terminal

    node = installed_node("simulator", namespace, {**overrides, "can_terminal": f"remote:{bus_url}"})
    node.ready = lambda process: wait_for_terminal(bus_url, 120.0, process)
    node.stop_last = True
    return node


def suite_nodes(backend: str, model: str, namespace: str, controller: bool, record: str | None,
                tip_pose: str = "", can_bus: CanBus | None = None,
                bus_url: str | None = None) -> list[NodeProcess]:
    """The processes `bha bringup` starts, with their installed params files.

    tip_pose: topic the controller reads the measured tip from (e.g. motion capture);
    empty = the estimator's `tip_estimate` (from the pots and the measured pressures).
    bus_url (backend can): the loopback CAN bus of a virtual arm; the simulator is then the
    valve terminal on it and the gateway talks to it as to the real one.
    """
    nodes = []
    if backend == "sim":
        nodes.append(installed_node("simulator", namespace, {"model": model}))
    elif bus_url is not None:
        nodes.append(virtual_arm_node(namespace, {"model": model}, bus_url))
        can_bus = CanBus(interface="remote", channel=bus_url)
    gateway: dict[str, object] = {"backend": backend}
    if backend == "can":
        gateway.update((can_bus or CanBus()).overrides())
    if bus_url is not None:
        gateway["autostart"] = True  # the virtual arm is a simulation: no manual activation step
    nodes.append(installed_node("pressure_command", namespace, gateway))
    if controller:
        # The estimator works from the pots and the measured pressures: in simulation the
        # terminal-like read-back, over CAN the gateway's read-back (as on hardware).
        pressures = "pressure_readback" if backend == "sim" else "pressure"
        nodes.append(installed_node("estimator", namespace, {"pressure_topic": pressures}))
        nodes.append(installed_node("controller", namespace, {"model": "full", "feedback": tip_pose or "estimate"}))
    if record:
        nodes.append(installed_node("recorder", namespace, {"output": record}))
    return nodes


def register(subparsers) -> None:
    from bha_ros.cli_args import add_bus_options

    p = subparsers.add_parser(
        "bringup", help="start the node suite as processes (Ctrl-C stops them all)",
        description="Start simulator (backend sim), pressure_command, controller and optionally the "
                    "recorder, as `ros2 launch bha_ros bha.launch.py` does in a ROS install. "
                    "Ctrl-C stops every process cleanly. On the CAN backend, if pressure_command "
                    "dies (crash, kill), the terminal is vented and its closed loop stopped by a "
                    "separate CAN client, and bringup exits with status 1.")
    p.add_argument("--backend", choices=("sim", "can"), default="sim",
                   help="sim: the simulator is the arm; can: the real valve terminal over CAN "
                        "(the controller starts too unless --no-controller)")
    p.add_argument("--model", choices=("full", "paper"), default="full",
                   help="simulator model (default full); with paper the controller is not started "
                        "(the paper model does not bend with pressure)")
    add_namespace(p, help="ROS namespace of every node")
    p.add_argument("--no-controller", action="store_true", help="do not start the tip controller")
    p.add_argument("--tip-pose", default="", metavar="TOPIC",
                   help="topic the controller reads the measured tip pose from, e.g. motion capture "
                        "(geometry_msgs/PoseStamped; default: the estimator's tip_estimate, from the "
                        "string pots; tip_pose = the simulator's truth)")
    p.add_argument("--virtual-arm", action="store_true",
                   help="with --backend can: the simulated arm as the valve terminal on a CAN bus shared over "
                        "127.0.0.1 (python-can-remote), instead of hardware")
    p.add_argument("--record", metavar="BAG", help="also record every topic under the namespace to BAG")
    p.add_argument("--log-dir", type=Path, help="write each node's output to DIR/<node>.log")
    add_bus_options(p)
    p.set_defaults(handler=_bringup)


def _bringup(args) -> int:
    if args.virtual_arm and args.backend != "can":
        raise BhaError("--virtual-arm needs --backend can (the sim backend has no CAN bus)")
    if args.virtual_arm and (args.can_config or args.interface or args.channel):
        raise BhaError("--virtual-arm brings its own loopback bus: drop --can-config, --interface and --channel")
    with virtual_bus(args.virtual_arm, args.log_dir) as bus_url:
        return _run_suite(args, bus_url)


@contextmanager
def virtual_bus(enabled: bool, log_dir: Path | None):
    """The loopback CAN bus server of a virtual arm while the block runs (its URL), or None."""
    if not enabled:
        yield None
        return
    from bha_ros.can.virtual_arm import free_loopback_port, loopback_bus_url, start_bus_server

    port = free_loopback_port()
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
    server = start_bus_server(port, log=None if log_dir is None else log_dir / "can_bus_server.log")
    print(f"bha bringup: virtual CAN bus on {loopback_bus_url(port)} (127.0.0.1 only)", file=sys.stderr)
    try:
        yield loopback_bus_url(port)
    finally:
        server.terminate()
        try:
            server.wait(5.0)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


def _run_suite(args, bus_url: str | None) -> int:
    controller = not args.no_controller
    if args.backend == "sim" and args.model == "paper" and controller:
        controller = False
        print("bha bringup: the controller is not started with --model paper (the paper model "
              "does not bend with pressure); send set-points with `bha send`", file=sys.stderr)
    if args.backend == "sim" and (args.can_config or args.interface or args.channel):
        raise BhaError("--can-config, --interface and --channel need --backend can")
    can_bus = CanBus(args.can_config or "", args.interface or "", args.channel or "")
    if bus_url is not None:
        can_bus = CanBus(interface="remote", channel=bus_url)
    if args.backend == "can":
        failsafe_settings(can_bus)  # a bad CAN settings file is refused before anything starts
    nodes = suite_nodes(args.backend, args.model, args.namespace, controller, args.record,
                        args.tip_pose, can_bus, bus_url)
    status = 0
    with Suite(nodes, log_dir=args.log_dir) as suite:
        started = ", ".join(f"{n.name} (pid {n.process.pid})" for n in nodes if n.process is not None)
        print(f"bha bringup: started {started} in /{args.namespace}; Ctrl-C stops them", file=sys.stderr)
        try:
            while True:
                dead = suite.failed()
                if dead:
                    name, code = dead[0]
                    print(f"bha bringup: {name} exited with status {code}; stopping the rest", file=sys.stderr)
                    status = 1
                    break
                time.sleep(0.2)
        except KeyboardInterrupt:
            print("bha bringup: stopping", file=sys.stderr)
        codes = suite.stop()
    gateway_code = codes.get("pressure_command", 0)
    if args.backend == "can" and gateway_code != 0:
        return _failsafe(can_bus, gateway_code)
    return status


def failsafe_settings(can_bus: CanBus):
    """The CanSettings the gateway reads from the same parameters."""
    from bha_ros.can.settings import bus_settings

    return bus_settings(can_bus.can_config, can_bus.interface, can_bus.channel)


def _failsafe(can_bus: CanBus, gateway_code: int) -> int:
    """The gateway ended without its clean stop: vent the terminal from here. Always 1."""
    from bha_ros.can.failsafe import failsafe_vent

    settings = failsafe_settings(can_bus)
    print(f"bha bringup: pressure_command ended with status {gateway_code} on the CAN backend; "
          f"failsafe vent of the terminal on {settings.interface}:{settings.channel}", file=sys.stderr)
    report = failsafe_vent(settings)
    print(f"bha bringup: failsafe vent {'done' if report.ok else 'INCOMPLETE'}: {report.describe()}",
          file=sys.stderr)
    return 1
