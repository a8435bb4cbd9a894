"""Start/stop cycles of every node, SIGINT and SIGTERM alternately; JSON out.

Each cycle starts the installed executable (as `ros2 run` does), waits, sends the signal
and times the exit. Cycles go in fours: SIGINT and SIGTERM once the node is up (on the ROS
graph, then a random 0.5 to 2 s: spinning), then SIGINT and SIGTERM at a random time from 0
to `--up-window` after the start (a stop may come while the node is still starting, as
`ros2 launch` stops do). Random times are seeded. A node that has not exited
after `KILL_AFTER_S` is killed and counted as over. Per node: stop-time min, median and
max, how many took over `LIMIT_S`, the exit codes seen.

Signals that arrive before the node's main() has run (Python is still importing) end the
process at once by the default action (SIGINT: KeyboardInterrupt, status -2 with a
traceback; SIGTERM: status -15); they are counted as `before_main` (by status; a stop that
main() handled exits 0), and still timed.

The ROS `launch` package is not installable here (not on PyPI), so `ros2 launch` itself is
not cycled; the nodes it starts are.

With `--parallel N`, N nodes are cycled at the same time (a launch stops all at once; the
machine is loaded more).

Usage: python bench/stop_cycles.py [--cycles 50] [--nodes simulator_paper,...] [--parallel 1] [--seed 1]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ros_harness import NodeProcesses, Probe, wait_until  # noqa: E402

# What every node must meet, s.
LIMIT_S = 2.0
# A stop comes this long after the start at most, s (start-up is within it: a few seconds).
UP_WINDOW_S = 6.0
# A node still running this long after the signal is killed, s (ros2 launch: 5 s + 5 s).
KILL_AFTER_S = 10.0
# Node label -> (executable, ROS arguments); {tmp} is the cycle's scratch directory.
NODES = {
    "simulator_paper": ("simulator", ["-p", "model:=paper"]),
    "simulator_full": ("simulator", ["-p", "model:=full"]),
    "pressure_command": ("pressure_command", []),
    "estimator": ("estimator", []),
    "controller": ("controller", []),
    "recorder": ("recorder", ["-p", "output:={tmp}/bag"]),
}


def stop_time_s(process: subprocess.Popen, sig: int) -> float:
    """Send `sig`, return the seconds until exit (KILL_AFTER_S + if it had to be killed)."""
    t0 = time.monotonic()
    process.send_signal(sig)
    try:
        process.wait(KILL_AFTER_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
    return time.monotonic() - t0


def cycle_node(label: str, cycles: int, domain: int, probe: Probe, rng: np.random.Generator,
               up_window_s: float, deadline: float) -> dict:
    """Up to `cycles` cycles of node `label`, no new one after `deadline` (time.monotonic())."""
    executable, args = NODES[label]
    times: list[float] = []
    codes: dict[str, int] = {}
    before_main = 0
    slow: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="bha_stop_cycles_") as tmp:
        for k in range(cycles):
            if time.monotonic() > deadline:
                break
            sig = signal.SIGINT if k % 2 == 0 else signal.SIGTERM
            nodes = NodeProcesses(domain, Path(tmp) / str(k))
            t0 = time.monotonic()
            # A name of its own per cycle: the graph may still list the one stopped just before;
            # a namespace of its own per label: nodes cycled in parallel are separate arms (a
            # second simulator or gateway of one arm refuses to start).
            node_name, namespace = f"{label}_{k}", f"stop_{label}"
            process = nodes.run(executable, *[a.format(tmp=f"{tmp}/{k}") for a in args], "-r", f"__node:={node_name}",
                                namespace=namespace)
            if k % 4 < 2:
                up = (node_name, f"/{namespace}")
                wait_until(lambda up=up: up in probe.node.get_node_names_and_namespaces(), 120,
                           f"{label} on the ROS graph")
                time.sleep(float(rng.uniform(0.5, 2.0)))
            else:
                time.sleep(float(rng.uniform(0.0, up_window_s)))
            delay = time.monotonic() - t0
            if process.poll() is not None:
                raise SystemExit(f"{label} exited by itself ({process.returncode}): {nodes.log(executable)[-800:]}")
            took = stop_time_s(process, sig)
            times.append(took)
            log = nodes.log(executable)
            code = process.returncode
            before_main += code in (-signal.SIGINT, -signal.SIGTERM)  # run_node exits 0 on a stop
            codes[str(code)] = codes.get(str(code), 0) + 1
            if took > LIMIT_S:
                slow.append({"cycle": k, "signal": signal.Signals(sig).name, "after_start_s": round(delay, 2),
                             "stop_s": round(took, 3), "log_tail": log[-600:]})
    if not times:
        return {"cycles": 0}
    return {"cycles": len(times), "min_s": round(min(times), 3), "median_s": round(statistics.median(times), 3),
            "max_s": round(max(times), 3), f"over_{LIMIT_S:g}_s": sum(t > LIMIT_S for t in times),
            "exit_codes": codes, "before_main": before_main, "slow": slow}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cycles", type=int, default=50, help="start/stop cycles per node (default 50)")
    ap.add_argument("--nodes", default=",".join(NODES), help=f"comma-separated, of {', '.join(NODES)}")
    ap.add_argument("--up-window", type=float, default=UP_WINDOW_S,
                    help=f"stop at a random time up to this long after the start, s (default {UP_WINDOW_S:g})")
    ap.add_argument("--parallel", type=int, default=1,
                    help="nodes cycled at the same time, each in a thread of its own (default 1)")
    ap.add_argument("--time-limit", type=float, default=math.inf, metavar="S",
                    help="start no new cycle after this long, s (default: none); `cycles` says how many ran")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    labels = [n for n in args.nodes.split(",") if n]
    unknown = [n for n in labels if n not in NODES]
    if unknown or args.cycles < 1 or args.parallel < 1:
        print(f"stop_cycles: --nodes {unknown} unknown (known: {', '.join(NODES)}), or --cycles or --parallel < 1",
              file=sys.stderr)
        return 2
    domain = int(os.environ.get("ROS_DOMAIN_ID") or 150 + os.getpid() % 50)
    # A child inherits an ignored SIGINT (this bench run in the background of a shell):
    # a handler of ours makes the children start with the default, as under ros2 launch or pytest.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    probe = Probe(domain, name="stop_cycles")
    try:
        with ThreadPoolExecutor(max_workers=args.parallel) as pool:
            deadline = time.monotonic() + args.time_limit
            runs = {label: pool.submit(cycle_node, label, args.cycles, domain, probe,
                                       np.random.default_rng([args.seed, i]), args.up_window, deadline)
                    for i, label in enumerate(labels)}
            results = {label: run.result() for label, run in runs.items()}
    finally:
        probe.close()
    out = {"benchmark": "stop_cycles", "limit_s": LIMIT_S, "up_window_s": args.up_window, "nodes": results}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
