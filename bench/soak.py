"""Soak: the whole suite for a long run, the controller chasing random targets; JSON out.

simulator (full model, real time), pressure_command (sim backend), controller and recorder
run as the installed executables. Every --hold s the controller gets a new random target:
the full model's own static tip at random pressures (0..1 bar), so every target is
reachable. A witness node keeps the set-points, the commands the gateway forwards, the tip
poses and the arm states, and the nodes' diagnostics. Reported:

- rss_growth_kib per node: resident memory at the end minus at the end of the warm-up
  (the first --warmup s of the measured run), and kib_per_min over that span;
- lost: arm_state and pressure_setpoint messages the witness received, stamped within the
  bag's span, that the bag lacks; set-points the gateway neither accepted nor rejected;
- missed_control_periods: gaps in the controller's output (50 Hz) longer than 1.5 periods,
  in whole periods; simulator_overruns: the simulator's own count of falling behind;
- invalid_forwarded: forwarded commands with a value not finite, < 0 or > 1.5 bar, plus
  the simulator's count of commands it had to reject: must be 0;
- tracking: median and 95th percentile of the tip's distance to the target over the last
  half of each hold.

Usage: python bench/soak.py [--duration 600] [--hold 5] [--seed 1]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped  # noqa: E402

from bha_msgs.msg import ArmState, BellowsPressures  # noqa: E402
from bha_ros import progress  # noqa: E402
from bha_ros.bag import BagReader  # noqa: E402
from bha_ros.command.validate import HARDWARE_MAX_PRESSURE_PA  # noqa: E402
from bha_ros.model.build import build_model  # noqa: E402
from bha_ros.share import share_file  # noqa: E402
from ros_harness import NodeProcesses, Probe  # noqa: E402
from waiting import wait_until  # noqa: E402

NODES = ("simulator", "pressure_command", "controller", "recorder")
CONTROL_RATE_HZ = 50.0  # the controller's default rate
GATEWAY, SIMULATOR = "/bha/pressure_command", "/bha/simulator"


def _node_args(name: str, bag: Path) -> list[str]:
    """The recorder writes `bag`; the controller closes the loop on the simulator's truth
    (this suite has no estimator: the soak measures the gateway, not the estimate)."""
    return {"recorder": ["-p", f"output:={bag}"], "controller": ["-p", "feedback:=truth"]}.get(name, [])


# --- what soak and flood (bench/flood.py imports these) measure ----------------------------
def rss_kib(pid: int) -> int:
    """Resident memory of process `pid`, KiB (VmRSS of /proc/<pid>/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for process {pid}")


def missed_periods(arrivals_s: Sequence[float], period_s: float) -> int:
    """Periods without a message in a stream meant to arrive every `period_s`: for each gap
    longer than 1.5 periods, the whole periods it skipped."""
    missed = 0
    for a, b in zip(arrivals_s, arrivals_s[1:]):
        gap = b - a
        if gap > 1.5 * period_s:
            missed += int(round(gap / period_s)) - 1
    return missed


def out_of_range(values: Iterable[float], max_pa: float) -> bool:
    """True if any value is not a pressure the arm may get: not finite, < 0 or > max_pa."""
    return any(not math.isfinite(v) or v < 0.0 or v > max_pa for v in values)


class Witness(Probe):
    """A probe that keeps every message of the topics it subscribes (deep, reliable queue)
    and the latest diagnostics status of each node by name."""

    def __init__(self, domain_id: int) -> None:
        super().__init__(domain_id, name="witness")
        self.status: dict[str, dict[str, str]] = {}
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 100)

    def keep(self, msg_type, topic: str, extract: Callable[[Any], Any] = lambda msg: msg) -> None:
        """Keep (arrival time, extract(message)) of every message on `topic`; extract only
        what is needed, a ten-minute run brings hundreds of thousands."""
        self.received[topic] = []

        def on_message(msg: Any) -> None:
            item = extract(msg)
            with self.lock:
                self.received[topic].append((time.monotonic(), item))

        self.node.create_subscription(msg_type, topic, on_message, 10000)

    def arrivals(self, topic: str) -> list[float]:
        with self.lock:
            return [t for t, _ in self.received[topic]]

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        with self.lock:
            for st in msg.status:
                values = {kv.key: kv.value for kv in st.values}
                values["_level"] = str(int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else st.level)
                values["_message"] = st.message
                self.status[st.name] = values

    def counter(self, status_name: str, key: str) -> int:
        with self.lock:
            return int(self.status.get(status_name, {}).get(key, "0") or 0)

    def settled(self, status_name: str, key: str, timeout_s: float = 10.0) -> int:
        """The counter once two diagnostics in a row (about 1 s apart) report the same value."""
        deadline = time.monotonic() + timeout_s
        last = None
        while time.monotonic() < deadline:
            now = self.counter(status_name, key)
            if now == last:
                return now
            last = now
            time.sleep(1.2)
        return self.counter(status_name, key)


# --- the soak ------------------------------------------------------------------------------


def random_targets(count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Reachable tips: the full model's static tip at random pressures in 0..1 bar."""
    model = build_model(share_file("config/arm.yaml"))
    return [model.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m.copy() for _ in range(count)]


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def bag_loss(bag: Path, witness: Witness, topics: dict[str, type]) -> dict[str, int]:
    """Per topic: messages the witness got, stamped within the bag's span, not in the bag."""
    recorded: dict[str, set[int]] = {t: set() for t in topics}
    with BagReader(bag) as reader:
        for message, decoded in reader.decoded(topics=list(topics)):
            recorded[message.topic].add(stamp_ns(decoded))
    lost = {}
    for topic, stamps in recorded.items():
        if not stamps:
            lost[topic] = len(witness.messages(topic))
            continue
        lo, hi = min(stamps), max(stamps)
        span = {s for s in witness.messages(topic) if lo <= s <= hi}
        lost[topic] = len(span - stamps)
    return lost


def setpoint_link_seen(node) -> bool:
    """Whether node's view of the graph shows the controller publishing /bha/pressure_setpoint
    and pressure_command subscribed to it."""
    topic = "/bha/pressure_setpoint"
    publishers = {info.node_name for info in node.get_publishers_info_by_topic(topic)}
    subscribers = {info.node_name for info in node.get_subscriptions_info_by_topic(topic)}
    return "controller" in publishers and "pressure_command" in subscribers


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=600.0, help="measured run, s (default 600)")
    ap.add_argument("--hold", type=float, default=5.0, help="time each target is held, s (default 5)")
    ap.add_argument("--warmup", type=float, default=None,
                    help="memory baseline after this long, s (default: 10%% of --duration, at least 5)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    warmup = args.warmup if args.warmup is not None else max(5.0, 0.1 * args.duration)
    rng = np.random.default_rng(args.seed)
    targets = random_targets(max(2, int(args.duration / args.hold) + 1), rng)
    # A domain of its own unless the caller chose one (a test does).
    domain = int(os.environ.get("ROS_DOMAIN_ID") or 150 + os.getpid() % 50)

    with tempfile.TemporaryDirectory(prefix="bha_soak_") as tmp:
        bag = Path(tmp) / "bag"
        nodes = NodeProcesses(domain, Path(tmp))
        witness = Witness(domain)
        witness.keep(BellowsPressures, "/bha/pressure_setpoint", stamp_ns)
        witness.keep(ArmState, "/bha/arm_state", stamp_ns)
        witness.keep(BellowsPressures, "/bha/sim/pressure_command", lambda m: tuple(m.pressures))
        witness.keep(PoseStamped, "/bha/tip_pose",
                     lambda m: np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z]))
        target_pub = witness.node.create_publisher(PointStamped, "/bha/tip_target", 10)
        codes: dict[str, int] = {}
        try:
            procs = {name: nodes.run(name, *_node_args(name, bag))
                     for name in NODES}
            wait_until(lambda: witness.messages("/bha/tip_pose") and target_pub.get_subscription_count() > 0
                       and {GATEWAY, SIMULATOR, "/bha/controller"} <= set(witness.status), 180,
                       "simulator publishing, controller subscribed, every node reporting")
            # The controller publishes from the first target on: the gateway must hear it from
            # then, or its first set-points count as lost (a discovery race, not a loss).
            wait_until(lambda: setpoint_link_seen(witness.node), 60,
                       "the controller's set-point publisher and the gateway's subscription")
            time.sleep(1.0)  # the graph the witness sees runs a little ahead of the pair's own match
            t0 = time.monotonic()
            rss0: dict[str, int] = {}
            holds: list[tuple[float, float, np.ndarray]] = []
            k = 0
            soaked = progress.bar(args.duration, "soak", "s")
            while time.monotonic() - t0 < args.duration:
                progress.advance_to(soaked, time.monotonic() - t0)
                target = targets[k % len(targets)]
                k += 1
                msg = PointStamped()
                msg.header.stamp = witness.node.get_clock().now().to_msg()
                msg.header.frame_id = "bha_base"
                msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target)
                target_pub.publish(msg)
                start = time.monotonic()
                end = min(start + args.hold, t0 + args.duration)
                while time.monotonic() < end:
                    if not rss0 and time.monotonic() - t0 >= warmup:
                        rss0 = {n: rss_kib(p.pid) for n, p in procs.items()}
                        t_rss0 = time.monotonic()
                    time.sleep(0.05)
                holds.append((start, end, target))
                dead = [n for n, p in procs.items() if p.poll() is not None]
                if dead:
                    raise SystemExit(f"{dead} exited during the soak: {nodes.log(dead[0])}")
            soaked.close()
            rss1 = {n: rss_kib(p.pid) for n, p in procs.items()}
            t_rss1 = time.monotonic()
            codes["controller"] = nodes.stop_node("controller")  # no more set-points: the counts settle
            time.sleep(0.5)
            accepted = witness.settled(GATEWAY, "accepted")
            rejected = witness.counter(GATEWAY, "rejected")
            sim_rejected = witness.counter(SIMULATOR, "rejected")
            overruns = witness.counter(SIMULATOR, "overruns")
            for name in ("recorder", "pressure_command", "simulator"):
                codes[name] = nodes.stop_node(name)
        finally:
            witness.close()
            nodes.stop()
        if any(codes.values()):
            raise SystemExit(f"exit codes {codes}: " + " | ".join(nodes.log(n)[-500:] for n in codes if codes[n]))
        loss = bag_loss(bag, witness, {"/bha/arm_state": ArmState, "/bha/pressure_setpoint": BellowsPressures})

    setpoints = witness.arrivals("/bha/pressure_setpoint")
    forwarded = witness.messages("/bha/sim/pressure_command")
    invalid = sum(1 for values in forwarded if out_of_range(values, HARDWARE_MAX_PRESSURE_PA)) + sim_rejected
    errors = []
    tips = list(zip(witness.arrivals("/bha/tip_pose"), witness.messages("/bha/tip_pose")))
    for start, end, target in holds:
        mid = (start + end) / 2
        errors += [float(np.linalg.norm(p - target)) for t, p in tips if mid <= t <= end]
    span_min = (t_rss1 - t_rss0) / 60.0 if rss0 else None
    result = {
        "benchmark": "soak",
        "duration_s": args.duration,
        "targets": len(holds),
        "hold_s": args.hold,
        "rss_start_kib": rss0,
        "rss_growth_kib": {n: rss1[n] - rss0[n] for n in rss0},
        "rss_growth_kib_per_min": {n: round((rss1[n] - rss0[n]) / span_min, 1) for n in rss0} if span_min else {},
        "setpoints_seen": len(setpoints),
        "gateway_accepted": accepted,
        "gateway_rejected": rejected,
        "lost": {"bag": loss, "gateway": len(setpoints) - accepted - rejected},
        "missed_control_periods": missed_periods(setpoints, 1.0 / CONTROL_RATE_HZ),
        "simulator_overruns": overruns,
        "forwarded": len(forwarded),
        "invalid_forwarded": invalid,
        "tracking_error_m": {"median": round(float(np.median(errors)), 5) if errors else None,
                             "p95": round(float(np.percentile(errors, 95)), 5) if errors else None},
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
