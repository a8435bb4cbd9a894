"""Benchmark: sustained set + get cycle rate of the valve-terminal client against the emulator
on python-can's in-process `virtual` bus. One cycle = group set 1-4 and 5-8, then group get
1-4 and 5-8 (four request/reply pairs). Prints JSON.

    python bench/can_cycle.py [--duration S] [--rate HZ]   (rate 0: as fast as possible)
"""
from __future__ import annotations

import argparse
import json
import platform
import time
import uuid

import numpy as np

from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.transport import CanTransport, ValveTerminalClient


def run(duration_s: float, rate_hz: float) -> dict:
    channel = f"bench-{uuid.uuid4().hex}"
    period = 1.0 / rate_hz if rate_hz > 0 else 0.0
    cycle_s: list[float] = []
    with ValveTerminalEmulator(channel, time_constant_s=0.05), \
            ValveTerminalClient(CanTransport("virtual", channel)) as client:
        client.start_closed_loop()
        start = time.perf_counter()
        next_due = start
        i = 0
        while time.perf_counter() - start < duration_s:
            if period:
                while (now := time.perf_counter()) < next_due:
                    time.sleep(min(next_due - now, 0.001))
                next_due += period
            t0 = time.perf_counter()
            client.set_pressures_mbar([(i * 7 + c * 100) % 1500 for c in range(8)])
            client.get_pressures_mbar()
            cycle_s.append(time.perf_counter() - t0)
            i += 1
        elapsed = time.perf_counter() - start
        counters = client.counters.as_dict()
    times_ms = np.array(cycle_s) * 1e3
    return {
        "benchmark": "can_cycle",
        "bus": "python-can virtual (in-process) + ValveTerminalEmulator",
        "requested_rate_hz": rate_hz or None,
        "duration_s": round(elapsed, 3),
        "cycles": len(cycle_s),
        "cycles_per_s": round(len(cycle_s) / elapsed, 1),
        "cycle_ms_p50": round(float(np.percentile(times_ms, 50)), 3),
        "cycle_ms_p99": round(float(np.percentile(times_ms, 99)), 3),
        "cycle_ms_max": round(float(times_ms.max()), 3),
        "timeouts": counters["timeouts"],
        "failed_requests": counters["failed_requests"],
        "python": platform.python_version(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="seconds to run (default 3)")
    parser.add_argument("--rate", type=float, default=0.0,
                        help="paced cycle rate, Hz (default 0: as fast as possible)")
    args = parser.parse_args()
    print(json.dumps(run(args.duration, args.rate), indent=2))


if __name__ == "__main__":
    main()
