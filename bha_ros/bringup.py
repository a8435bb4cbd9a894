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
        """SIGINT every child, then SIGTERM and SIGKILL those that do not exit in time."""
        running = [n for n in self.nodes if n.process is not None and n.process.poll() is None]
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
        return {n.executable: n.process.returncode for n in self.nodes if n.process is not None}


def installed_node(executable: str, namespace: str, overrides: dict[str, object]) -> NodeProcess:
    """An installed executable with its installed params file (if any) and overrides."""
    params = share_file(f"config/{executable}.yaml")
    return NodeProcess(executable, node_args(namespace, params if params.is_file() else None, overrides))


def suite_nodes(backend: str, model: str, namespace: str, controller: bool,
                record: str | None) -> list[NodeProcess]:
    """The processes `bha bringup` starts, with their installed params files."""
    nodes = []
    if backend == "sim":
        nodes.append(installed_node("simulator", namespace, {"model": model}))
    nodes.append(installed_node("pressure_command", namespace, {"backend": backend}))
    if controller:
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
    add_namespace(p, help="ROS namespace of every node")
    p.add_argument("--no-controller", action="store_true", help="do not start the tip controller")
    p.add_argument("--record", metavar="BAG", help="also record every topic under the namespace to BAG")
    p.add_argument("--log-dir", type=Path, help="write each node's output to DIR/<node>.log")
    p.set_defaults(handler=_bringup)


def _bringup(args) -> int:
    if args.model == "paper" and not args.no_controller:
        raise BhaError("the controller needs the full model (the paper model cannot bend the arm "
                       "with pressure): use --no-controller with --model paper")
    nodes = suite_nodes(args.backend, args.model, args.namespace, not args.no_controller, args.record)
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
