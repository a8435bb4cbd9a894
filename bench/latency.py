"""Set-point to arm_state latency over DDS (sim backend, valve lag off), JSON out.

Starts simulator and pressure_command as processes (the installed executables), publishes
1000 set-points from a probe node, each with distinct values, and times how long until an
arm_state carrying exactly those pressures arrives. The gateway's slew limit is set out of
the way and the simulator publishes on command arrival, so this is the transport path:
probe -> pressure_command -> simulator -> probe, three DDS hops.

Usage: python bench/latency.py [--count 1000] [--model paper|full]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from bha_msgs.msg import ArmState, BellowsPressures  # noqa: E402
from ros_harness import NodeProcesses, Probe  # noqa: E402
from waiting import wait_until  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--model", default="paper", choices=("paper", "full"))
    ap.add_argument("--domain", type=int, default=150 + os.getpid() % 50)
    args = ap.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    with tempfile.TemporaryDirectory() as tmp:
        nodes = NodeProcesses(args.domain, Path(tmp))
        nodes.run("simulator", "-p", f"model:={args.model}", "-p", "valve_time_constant:=0.0",
                    "-p", "valve_rate_limit:=0.0", "-p", "publish_on_command:=true")
        nodes.run("pressure_command", "-p", "slew_rate:=1e9", "-p", "watchdog_timeout:=60.0")
        probe = Probe(args.domain)
        arrived: dict[float, float] = {}
        lock = threading.Lock()
        wanted = {"key": None, "event": threading.Event()}

        def on_state(msg: ArmState) -> None:
            now = time.perf_counter()
            key = round(msg.pressures[0], 3) if msg.pressures else None
            with lock:
                arrived.setdefault(key, now)
                if key == wanted["key"]:
                    wanted["event"].set()

        probe.node.create_subscription(ArmState, "/bha/arm_state", on_state, 100)
        pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
        try:
            wait_until(lambda: pub.get_subscription_count() > 0 and arrived, 60, "nodes up")
            latencies = []
            for i in range(args.count + 20):
                value = 1000.0 + i  # distinct first channel identifies the command
                msg = BellowsPressures(pressures=[value] + [500.0] * 5)
                with lock:
                    wanted["key"] = round(value, 3)
                    wanted["event"].clear()
                sent = time.perf_counter()
                pub.publish(msg)
                wanted["event"].wait(1.0)  # set by the subscription callback: no polling
                with lock:
                    got = arrived.get(round(value, 3))
                if i >= 20:  # first 20: warm-up (discovery, caches)
                    latencies.append(np.nan if got is None else got - sent)
                time.sleep(0.005)
        finally:
            probe.close()
            nodes.stop()
    lat = np.array(latencies)
    ok = lat[np.isfinite(lat)] * 1e3
    print(json.dumps({
        "benchmark": "setpoint_to_arm_state_latency",
        "model": args.model,
        "commands": args.count,
        "lost": int(np.sum(~np.isfinite(lat))),
        "median_ms": round(float(np.median(ok)), 3),
        "p99_ms": round(float(np.percentile(ok, 99)), 3),
        "max_ms": round(float(ok.max()), 3),
        "target": {"median_ms": 3.0, "p99_ms": 10.0},
        "python": platform.python_version(),
        "rmw": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
    }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
