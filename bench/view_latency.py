"""Simulator publish to Foxglove client receipt through the viewer, JSON out.

Starts the simulator (publishing tip_pose at --rate Hz, wall-clock stamps) and the viewer
node as processes (the installed executables); a client of the Foxglove WebSocket protocol
(bha_ros.viewer.client) subscribes to tip_pose and, for every message, takes the time of
its receipt (time.time_ns) minus the message's header stamp: same machine, same clock. The
path is simulator -> DDS -> viewer -> WebSocket -> client. Goal: median < 20 ms.

Usage: python bench/view_latency.py [--seconds 20] [--rate 100] [--model paper|full]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from bha_ros.errors import BhaError  # noqa: E402
from bha_ros.viewer.client import FoxgloveClient  # noqa: E402
from ros_harness import NodeProcesses  # noqa: E402

GOAL_MEDIAN_MS = 20.0
WARM_UP_S = 2.0  # discovery and the first subscription's catch-up are not the steady state


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _connect(url: str, timeout_s: float) -> FoxgloveClient:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return FoxgloveClient(url, open_timeout_s=2)
        except BhaError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="measured time after the warm-up, s")
    ap.add_argument("--rate", type=float, default=100.0, help="simulator publish rate, Hz")
    ap.add_argument("--model", default="paper", choices=("paper", "full"))
    ap.add_argument("--domain", type=int, default=150 + os.getpid() % 50)
    args = ap.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    port = _free_port()
    latencies_ms: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        nodes = NodeProcesses(args.domain, Path(tmp))
        nodes.run("simulator", "-p", f"model:={args.model}", "-p", f"publish_rate:={args.rate}")
        nodes.run("viewer", "-p", f"port:={port}")
        try:
            with _connect(f"ws://127.0.0.1:{port}", 60) as client:
                channel = client.wait_for_channels(["/bha/tip_pose"], 30)["/bha/tip_pose"]
                client.subscribe([channel])
                start = time.monotonic()
                while time.monotonic() - start < WARM_UP_S + args.seconds:
                    got = client.receive(5.0)
                    if got is None:
                        raise BhaError("no tip_pose for 5 s: is the simulator running?")
                    if time.monotonic() - start < WARM_UP_S:
                        continue
                    stamp = client.decode(got).header.stamp
                    latencies_ms.append((got.received_ns - (stamp.sec * 1_000_000_000 + stamp.nanosec)) / 1e6)
        finally:
            nodes.stop()
    lat = np.array(latencies_ms)
    print(json.dumps({
        "benchmark": "simulator_to_foxglove_client_latency",
        "topic": "/bha/tip_pose",
        "model": args.model,
        "rate_hz": args.rate,
        "messages": int(lat.size),
        "received_rate_hz": round(lat.size / args.seconds, 1),
        "median_ms": round(float(np.median(lat)), 3),
        "p95_ms": round(float(np.percentile(lat, 95)), 3),
        "max_ms": round(float(lat.max()), 3),
        "goal": {"median_ms": GOAL_MEDIAN_MS},
        "python": platform.python_version(),
        "load_1min": round(os.getloadavg()[0], 2),
    }))
    return 0 if np.median(lat) < GOAL_MEDIAN_MS else 1


if __name__ == "__main__":
    raise SystemExit(main())
