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
from contextlib import contextmanager
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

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
        available = sorted(p.name for p in (prefix / "lib" / package).glob("*")) if (prefix / "lib" / package).is_dir() else []
        raise BhaError(f"no executable {name!r} in package {package!r} (found: {', '.join(available) or 'none'})")
    return exe


def share_file(relative: str, package: str = PACKAGE) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package)) / relative


@dataclass
class NodeProcess:
    """One node to start: executable name, ROS arguments and its process once started."""

    executable: str
    ros_args: list[str] = field(default_factory=list)
    process: subprocess.Popen | None = None
    # Called with the started process; returns once the node is ready for the next ones.
    ready: Callable[[subprocess.Popen], None] | None = None
    stop_last: bool = False

    def command(self) -> list[str]:
        return [str(find_executable(self.executable)), "--ros-args", *self.ros_args]


def node_args(namespace: str, params_file: Path | None, overrides: dict[str, object]) -> list[str]:
    args = ["-r", f"__ns:=/{namespace.strip('/')}"]
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    for key, value in overrides.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        args += ["-p", f"{key}:={text}"]
    return args


class Suite:
    """The started processes; a context manager that always stops them all."""

    def __init__(self, nodes: list[NodeProcess], env: dict[str, str] | None = None,
                 log_dir: Path | None = None) -> None:
        self.nodes = nodes
        self.env = env
        self.log_dir = log_dir

    def __enter__(self) -> "Suite":
        try:
            for node in self.nodes:
                out = None
                if self.log_dir is not None:
                    self.log_dir.mkdir(parents=True, exist_ok=True)
                    out = open(self.log_dir / f"{node.executable}.log", "w")
                # Own session: a terminal's Ctrl-C reaches only us, and we forward exactly one
                # SIGINT to each child (a second one would cut short a node's clean stop).
                node.process = subprocess.Popen(node.command(), env=self.env, stdout=out,
                                                stderr=subprocess.STDOUT if out else None,
                                                start_new_session=True)
                if node.ready is not None:
                    node.ready(node.process)
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def failed(self) -> list[tuple[str, int]]:
        """Children that have exited, with their exit codes."""
        return [(n.executable, n.process.returncode) for n in self.nodes
                if n.process is not None and n.process.poll() is not None]

    def stop(self, grace_s: float = 5.0) -> dict[str, int]:
        """SIGINT every child, then SIGTERM and SIGKILL those that do not exit in time.
        Nodes marked `stop_last` (the virtual arm: the gateway vents through it) go after
        the others."""
        for last in (False, True):
            self._stop([n for n in self.nodes if n.stop_last == last], grace_s)
        return {n.executable: n.process.returncode for n in self.nodes if n.process is not None}

    @staticmethod
    def _stop(nodes: list[NodeProcess], grace_s: float) -> None:
        running = [n for n in nodes if n.process is not None and n.process.poll() is None]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            for n in running:
                if n.process.poll() is None:
                    n.process.send_signal(sig)
            deadline = time.monotonic() + grace_s
            while time.monotonic() < deadline and any(n.process.poll() is None for n in running):
                time.sleep(0.02)
            running = [n for n in running if n.process.poll() is None]
            if not running:
                break
            print(f"bha bringup: {', '.join(n.executable for n in running)} did not stop on {sig.name}",
                  file=sys.stderr)


def installed_node(executable: str, namespace: str, overrides: dict[str, object]) -> NodeProcess:
    """An installed executable with its installed params file (if any) and overrides."""
    params = share_file(f"config/{executable}.yaml")
    return NodeProcess(executable, node_args(namespace, params if params.is_file() else None, overrides))


def virtual_arm_node(namespace: str, overrides: dict[str, object], bus_url: str) -> NodeProcess:
    """The simulator as the valve terminal on the loopback bus; the nodes after it start once
    its terminal answers (the gateway's start-up would otherwise find no terminal)."""
    from bha_ros.can.virtual_arm import wait_for_terminal

    node = installed_node("simulator", namespace, {**overrides, "can_terminal": f"remote:{bus_url}"})
    node.ready = lambda process: wait_for_terminal(bus_url, 120.0, process)
    node.stop_last = True
    return node


def suite_nodes(backend: str, model: str, namespace: str, controller: bool,
                record: str | None, bus_url: str | None = None) -> list[NodeProcess]:
    """The processes `bha bringup` starts, with their installed params files.

    `bus_url` (backend can only): the loopback CAN bus of a virtual arm; the simulator is
    then the valve terminal on it and the gateway talks to it as to the real one.
    """
    nodes = []
    if backend == "sim":
        nodes.append(installed_node("simulator", namespace, {"model": model}))
    elif bus_url is not None:
        nodes.append(virtual_arm_node(namespace, {"model": model}, bus_url))
    gateway = {"backend": backend}
    if bus_url is not None:
        gateway.update(interface="remote", channel=bus_url)
    nodes.append(installed_node("pressure_command", namespace, gateway))
    if controller:
        # The controller closes the loop on the estimate (string pots + measured pressures):
        # in simulation on the terminal-like read-back, over CAN on the gateway's read-back.
        pressures = "pressure_readback" if backend == "sim" else "pressure"
        nodes.append(installed_node("estimator", namespace, {"pressure_topic": pressures}))
        nodes.append(installed_node("controller", namespace, {"model": "full"}))
    if record:
        nodes.append(installed_node("recorder", namespace, {"output": record}))
    return nodes


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bringup", help="start the node suite as processes (Ctrl-C stops them all)",
        description="Start simulator (backend sim), pressure_command, controller and optionally the "
                    "recorder, as `ros2 launch bha_ros bha.launch.py` does in a ROS install. "
                    "Ctrl-C stops every process cleanly.")
    p.add_argument("--backend", choices=("sim", "can"), default="sim",
                   help="sim: the simulator is the arm; can: the real valve terminal over CAN")
    p.add_argument("--model", choices=("full", "paper"), default="full", help="simulator model (default full)")
    p.add_argument("--namespace", default="bha", help="ROS namespace of every node (default bha)")
    p.add_argument("--no-controller", action="store_true", help="do not start the tip controller")
    p.add_argument("--virtual-arm", action="store_true",
                   help="with --backend can: the simulated arm as the valve terminal on a CAN bus shared over "
                        "127.0.0.1 (python-can-remote), instead of hardware")
    p.add_argument("--record", metavar="BAG", help="also record every topic under the namespace to BAG")
    p.add_argument("--log-dir", type=Path, help="write each node's output to DIR/<node>.log")
    p.set_defaults(handler=_bringup)


def _bringup(args) -> int:
    if args.model == "paper" and not args.no_controller:
        raise BhaError("the controller needs the full model (the paper model cannot bend the arm "
                       "with pressure): use --no-controller with --model paper")
    if args.virtual_arm and args.backend != "can":
        raise BhaError("--virtual-arm needs --backend can (the sim backend has no CAN bus)")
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
    nodes = suite_nodes(args.backend, args.model, args.namespace, not args.no_controller, args.record, bus_url)
    with Suite(nodes, log_dir=args.log_dir) as suite:
        print(f"bha bringup: started {', '.join(n.executable for n in nodes)} in /{args.namespace}; "
              "Ctrl-C stops them", file=sys.stderr)
        try:
            while True:
                dead = suite.failed()
                if dead:
                    name, code = dead[0]
                    print(f"bha bringup: {name} exited with status {code}; stopping the rest", file=sys.stderr)
                    return 1
                time.sleep(0.2)
        except KeyboardInterrupt:
            print("bha bringup: stopping", file=sys.stderr)
    return 0
