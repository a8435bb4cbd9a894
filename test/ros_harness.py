"""Helpers for integration tests: nodes as separate processes (bringup's Suite), a probe node in the test.

Executables are found exactly as `ros2 run` finds them (bha_ros.processes.find_executable:
the ament index), and every test gets its own ROS domain so runs never cross-talk.
"""
from __future__ import annotations

import contextlib
import os
import subprocess
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor

from bha_ros.bag import BagError, BagReader
from bha_ros.can.virtual_arm import free_loopback_port, loopback_bus_url, start_bus_server
from bha_ros.processes import NodeProcess, Suite, node_args
from waiting import wait_until


def node_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


class NodeProcesses(Suite):
    """bringup's Suite in one test domain with its logs in `log_dir`, nodes started one by
    one with `run`; `stop_node(name)` and `stop()` as in Suite."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        super().__init__(env=node_env(domain_id), log_dir=log_dir)
        self.domain_id = domain_id

    def run(self, executable: str, *ros_args: str, namespace: str | None = "bha",
            name: str | None = None) -> subprocess.Popen:
        """Start `executable` now; namespace None leaves it at the node's own default."""
        return self.start(NodeProcess(executable, [*node_args(namespace, None, {}), *ros_args],
                                      name=name or executable))


class Probe:
    """An rclpy node inside the test, spun in a background thread, in the test's domain."""

    def __init__(self, domain_id: int, name: str = "probe") -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.received: dict[str, list] = {}
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.02)

    def subscribe(self, msg_type, topic: str, depth: int = 200) -> None:
        self.received[topic] = []

        def cb(msg, topic=topic):
            with self.lock:
                self.received[topic].append((time.monotonic(), msg))

        self.node.create_subscription(msg_type, topic, cb, depth)

    def messages(self, topic: str) -> list:
        with self.lock:
            return [m for _, m in self.received[topic]]

    def last(self, topic: str):
        with self.lock:
            return self.received[topic][-1][1] if self.received[topic] else None

    def clear(self, topic: str) -> None:
        with self.lock:
            self.received[topic].clear()

    def call(self, srv_type, name: str, request, timeout_s: float = 10.0):
        client = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise AssertionError(f"service {name} not available within {timeout_s} s")
        future = client.call_async(request)
        wait_until(future.done, timeout_s, f"reply from {name}")
        return future.result()

    def close(self) -> None:
        self._stop = True
        self.thread.join(2.0)
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)


def on_disk_counts(bag: Path) -> dict[str, int]:
    """Messages per topic already in the bag's closed chunks (read as after a crash)."""
    try:
        with BagReader(bag, recover=True) as reader:
            return {t.name: t.message_count for t in reader.topics.values()}
    except BagError:
        return {}


@contextlib.contextmanager
def shared_can_bus(log_dir: Path) -> Iterator[str]:
    """A CAN bus that separate processes share: the virtual arm's python-can-remote server on
    127.0.0.1 bridging one python-can `virtual` bus. Yields its address; every process opens
    it as can.Bus(interface="remote", channel=<address>)."""
    port = free_loopback_port()
    server = start_bus_server(port, f"bha-{uuid.uuid4().hex[:8]}", log_dir / "can_remote.log")
    try:
        yield loopback_bus_url(port)
    finally:
        server.terminate()
        server.wait(10)
