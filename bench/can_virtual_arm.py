"""CAN traffic and latency of the virtual arm's path; prints JSON (never asserted in tests).

A loopback bus (python-can-remote on 127.0.0.1), the virtual arm's terminal with the
simulator's valve model behind it (100 Hz, its default lag and rate limit, the read-back
noise and delay of the simulator's defaults), and a client doing what the gateway does at
its default rates: a group set (two frames) whenever the command changes at up to 100 Hz
(here: a new set-point every 10 ms, the worst case of a moving controller) and a group get
(two frames) at the 20 Hz poll. Every request has a reply frame.

Reports frames/s, bus load at 1 Mbit/s (8-byte standard frames: 111 bits without bit
stuffing, up to 135 with the worst-case stuffing), and the set-point -> measured-pressure
latency: from sending a 0 -> 500 mbar step to the first read-back at >= 50 % of it.

Usage: python bench/can_virtual_arm.py [--seconds 10] [--steps 20]
"""
from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap  # noqa: E402
from bha_ros.can.transport import CanTransport, ValveTerminalClient  # noqa: E402
from bha_ros.can.virtual_arm import PhysicsTerminal, free_loopback_port, loopback_bus_url, start_bus_server  # noqa: E402
from bha_ros.model.valves import ValveModel  # noqa: E402
from bha_ros.names import BELLOWS_NAMES  # noqa: E402
from bha_ros.sensors.pressure_readback import PressureReadback, PressureReadbackSpec  # noqa: E402

BITS_8_BYTE_FRAME = (111, 135)  # standard id, 8 data bytes, with interframe space: no / worst stuffing


def _plant(terminal: PhysicsTerminal, stop: threading.Event) -> None:
    """The simulator's side at 100 Hz: valves towards the terminal's set-points, read-back out."""
    valves = ValveModel(6, 0.05, 1.5e6)
    readback = PressureReadback(PressureReadbackSpec(rate_hz=1e3, resolution_mbar=1e-3, noise_mbar=2.0,
                                                     delay_s=0.02), seed=1)
    t0 = time.monotonic()
    k = 0
    while not stop.is_set():
        k += 1
        p = valves.step(terminal.command_pa(BELLOWS_NAMES, valves.pressure_pa), 0.01)
        out = readback.offer(k * 0.01, p)
        if out is not None:
            terminal.report_pa(BELLOWS_NAMES, np.clip(out, 0, None))
        time.sleep(max(0.0, t0 + k * 0.01 - time.monotonic()))


def _latencies(client: ValveTerminalClient, steps: int, poll_s: float) -> dict:
    """Send a 0 -> 500 mbar step; time to the first read-back at >= 50 % of it, polled every poll_s."""
    out = []
    for _ in range(steps):
        client.set_pressures_mbar([0] * 8)
        deadline = time.monotonic() + 2.0
        while max(client.get_pressures_mbar()[:6]) > 5 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        t_step = time.monotonic()
        client.set_pressures_mbar([500] * 6 + [0, 0])
        while time.monotonic() < t_step + 2.0:
            if min(client.get_pressures_mbar()[:6]) >= 250:
                out.append(time.monotonic() - t_step)
                break
            time.sleep(max(0.0, poll_s - (time.monotonic() - t_step) % poll_s))
    lat = np.array(out) * 1e3
    if not lat.size:
        return {"steps": 0}
    return {"median_ms": round(float(np.median(lat)), 1), "p95_ms": round(float(np.percentile(lat, 95)), 1),
            "min_ms": round(float(lat.min()), 1), "max_ms": round(float(lat.max()), 1), "steps": int(lat.size)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="traffic measurement length, s")
    ap.add_argument("--steps", type=int, default=20, help="latency steps")
    args = ap.parse_args()
    port = free_loopback_port()
    server = start_bus_server(port)
    url = loopback_bus_url(port)
    stop = threading.Event()
    try:
        with PhysicsTerminal(url, ChannelMap(DEFAULT_CHANNEL_MAP), interface="remote") as terminal:
            plant = threading.Thread(target=_plant, args=(terminal, stop), daemon=True)
            plant.start()
            client = ValveTerminalClient(CanTransport("remote", url), reply_timeout_s=0.05)
            client.start_closed_loop()
            # traffic at the gateway's default rates
            start, frames0, replies0 = time.monotonic(), client.counters.frames_sent, terminal.replies_sent
            next_set, next_get, k = start, start, 0
            while (now := time.monotonic()) < start + args.seconds:
                if now >= next_set:
                    k += 1
                    client.set_pressures_mbar([200 + (k % 50)] * 6 + [0, 0])
                    next_set += 0.01
                if now >= next_get:
                    client.get_pressures_mbar()
                    next_get += 0.05
                time.sleep(max(0.0, min(next_set, next_get) - time.monotonic()))
            elapsed = time.monotonic() - start
            sent = client.counters.frames_sent - frames0
            replies = terminal.replies_sent - replies0
            fps = (sent + replies) / elapsed
            # set-point -> measured-pressure latency through the CAN path: polled at the
            # gateway's 20 Hz, and at 200 Hz to see the terminal's own share
            latencies = {f"poll_{1 / period:g}_hz": _latencies(client, args.steps, period) for period in (0.05, 0.005)}
            client.close()
    finally:
        stop.set()
        server.terminate()
        server.wait(10)
    print(json.dumps({
        "bus": "python-can-remote on 127.0.0.1 (virtual bus), 1 Mbit/s assumed for the load",
        "rates": {"set_hz": 100.0, "poll_hz": 20.0},
        "seconds": round(elapsed, 2), "requests_sent": sent, "replies": replies,
        "frames_per_s": round(fps, 1),
        "bus_load_percent_at_1mbit": [round(fps * b / 1e6 * 100, 2) for b in BITS_8_BYTE_FRAME],
        "latency_to_50pct_of_a_500_mbar_step": latencies,
        "timeouts": client.counters.timeouts,
    }, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
