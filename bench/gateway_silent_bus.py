"""Benchmark: set-point handling of the CAN gateway while the terminal is silent.

pressure_command (CAN backend) and a publisher run in one process against the emulator on
python-can's `virtual` bus. The emulator goes silent (every request times out); set-points
are published at --rate for --duration; the gateway must take every one at that rate (its
callbacks never wait on the bus). Prints JSON: set-points published and taken, the rate
taken, the link state at the end.

    python bench/gateway_silent_bus.py [--duration S] [--rate HZ]
"""
from __future__ import annotations

import argparse
import json
import time
import uuid

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from bha_msgs.msg import BellowsPressures
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.nodes.pressure_command import PressureCommandNode

REPLY_ID = 0x581


def run(duration_s: float, rate_hz: float) -> dict:
    channel = f"bench-{uuid.uuid4().hex[:8]}"
    context = rclpy.Context()
    rclpy.init(context=context)
    with ValveTerminalEmulator(channel, reply_id=REPLY_ID) as emulator:
        overrides = [Parameter("backend", value="can"), Parameter("interface", value="virtual"),
                     Parameter("channel", value=channel), Parameter("reply_id", value=REPLY_ID),
                     Parameter("watchdog_timeout", value=30.0), Parameter("autostart", value=True)]
        gateway = PressureCommandNode(context=context, namespace="bench", parameter_overrides=overrides)
        source = rclpy.create_node("bench_source", context=context)
        pub = source.create_publisher(BellowsPressures, "/bench/pressure_setpoint", 100)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(gateway)
        executor.add_node(source)
        while pub.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.05)
        emulator.silent = True
        before = gateway.gateway.validator.accepted
        published = 0
        start = time.monotonic()
        next_due = start
        while (now := time.monotonic()) - start < duration_s:
            if now >= next_due:
                pub.publish(BellowsPressures(pressures=[1000.0 * (published % 100)] * 6))
                published += 1
                next_due += 1.0 / rate_hz
            executor.spin_once(timeout_sec=max(0.0, min(0.01, next_due - time.monotonic())))
        end = time.monotonic() + 1.0  # let the last ones arrive
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        taken = gateway.gateway.validator.accepted - before
        link = gateway.backend.link.status()
        failed_requests = gateway.backend.terminal.counters.failed_requests
        emulator.silent = False
        executor.shutdown()
        gateway.close()
        gateway.destroy_node()
        source.destroy_node()
    rclpy.shutdown(context=context)
    return {
        "benchmark": "gateway_silent_bus",
        "duration_s": duration_s,
        "published": published,
        "taken": taken,
        "taken_per_s": round(taken / duration_s, 1),
        "requested_rate_hz": rate_hz,
        "link_state_at_end": link.state.value,
        "failed_requests_during_silence": failed_requests,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="seconds of silence (default 5)")
    parser.add_argument("--rate", type=float, default=20.0, help="set-points per second (default 20)")
    args = parser.parse_args()
    print(json.dumps(run(args.duration, args.rate), indent=2))


if __name__ == "__main__":
    main()
