"""Node processes: find an executable the way `ros2 run` does, start it with a namespace,
its params file and overrides, and stop every child cleanly (SIGINT, then SIGTERM, then
SIGKILL). What `ros2 launch` does in a ROS install; `bha bringup`, `bha demo`, `bha excite`,
the tests and the benchmarks start their nodes with it. No rclpy here.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from bha_ros.errors import BhaError
from bha_ros.share import PACKAGE, share_file
from bha_ros.suite import NodeSpec, Role, SuiteOptions, suite_table
from bha_ros.supervision.supervisor import supervisor_environment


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


@dataclass
class NodeProcess:
    """One node to start: executable name, ROS arguments, log name and its process once started."""

    executable: str
    ros_args: list[str] = field(default_factory=list)  # a process that is not a ROS node: its arguments
    process: subprocess.Popen | None = None
    name: str = ""  # log file and lookup name; empty = the executable's
    # Called with the started process; returns once the node is ready for the next ones.
    ready: Callable[[subprocess.Popen], None] | None = None
    stop_order: int = 0  # higher stops later (the watchdog after the gateway, the virtual arm last)
    exit_wait_s: float = 0.0  # on stop, first wait this long for it to exit by itself (the watchdog)
    ros: bool = True

    def __post_init__(self) -> None:
        self.name = self.name or self.executable

    def command(self) -> list[str]:
        exe = str(find_executable(self.executable))
        return [exe, "--ros-args", *self.ros_args] if self.ros else [exe, *self.ros_args]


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
        # SIGINT to each child (a second one would cut short a node's clean stop). Each
        # child is told who supervises it, and stops (the gateway vents) once we are gone.
        env = {**(self.env if self.env is not None else os.environ), **supervisor_environment()}
        node.process = subprocess.Popen(node.command(), env=env, stdout=out,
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
        """SIGINT every child, then SIGTERM and SIGKILL those that do not exit in time, in
        `stop_order` (the watchdog once the gateway has gone, the virtual arm last)."""
        for order in sorted({n.stop_order for n in self.nodes}):
            self._stop([n for n in self.nodes if n.stop_order == order], grace_s)
        return {n.name: n.process.returncode for n in self.nodes if n.process is not None}

    def wait(self, name: str, timeout_s: float) -> int | None:
        """Wait up to `timeout_s` for node `name` to exit by itself; its exit code, or None."""
        process = self.node(name).process
        assert process is not None
        try:
            return process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    @staticmethod
    def _stop(nodes: list[NodeProcess], grace_s: float) -> None:
        own_exit = time.monotonic() + max((n.exit_wait_s for n in nodes), default=0.0)
        while time.monotonic() < own_exit and any(n.process is not None and n.process.poll() is None for n in nodes):
            time.sleep(0.02)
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


def node_process(spec: NodeSpec, namespace: str) -> NodeProcess:
    """The process of one row of the table. The nodes after the virtual arm's terminal wait
    until it answers, and those after the watchdog until it listens (the gateway's start-up
    would otherwise find neither)."""
    if not spec.ros:
        node = NodeProcess(spec.executable, spec.options(), ros=False)
    else:
        node = installed_node(spec.executable, namespace, spec.parameters)
    node.stop_order = int(spec.role)
    if spec.role is Role.TERMINAL:
        from bha_ros.can.virtual_arm import wait_for_terminal

        url = str(spec.parameters["can_terminal"]).removeprefix("remote:")
        node.ready = lambda process: wait_for_terminal(url, 120.0, process)
    elif spec.role is Role.WATCHDOG:
        from bha_ros.supervision.deadman import DEFAULT_TIMEOUT_S

        node.ready = lambda process: _wait_for_watchdog(int(str(spec.parameters["port"])), 30.0, process)
        # A gateway that stopped cleanly says so and the watchdog exits; one that could not
        # vent did not, and the watchdog vents after its time-out: wait for either.
        node.exit_wait_s = DEFAULT_TIMEOUT_S + 5.0
    return node


def _wait_for_watchdog(port: int, timeout_s: float, process: subprocess.Popen) -> None:
    from bha_ros.supervision.heartbeat import LOOPBACK, ping

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise BhaError(f"gateway_watchdog exited with status {process.returncode} before it listened")
        if ping(port, 0.5):
            return
    raise BhaError(f"gateway_watchdog not answering on {LOOPBACK}:{port} after {timeout_s:g} s")


def suite_nodes(options: SuiteOptions) -> list[NodeProcess]:
    """The processes of the suite for `options` (bringup, the demo), with their installed params files."""
    return [node_process(spec, options.namespace) for spec in suite_table(options)]
