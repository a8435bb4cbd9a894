"""`bha excite`: play the identification excitation through the gateway and record it.

The set-points of bha_ros.identify.excitation go to <namespace>/pressure_setpoint, the
gateway's input, so its limits, slew rate and watchdog apply as to any other client; the
recorder node writes the bag. In simulation (default) this starts simulator (on --config),
pressure_command and recorder; `--attach` starts only the recorder and drives a suite that
is already running: the real arm, with the gateway on the valve terminal (`bha bringup
--backend can`, activated with `bha lifecycle`), or a simulator started otherwise.
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path

from bha_ros.cli_args import add_quiet
from bha_ros.errors import BhaError
from bha_ros.progress import advance_to, bar, say

_PROGRESS_EVERY = 0.1  # of the duration
_READY_TIMEOUT_S = 90.0


def _say(text: str) -> None:
    say(f"[excite] {text}")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "excite", help="play the identification excitation through pressure_command and record a bag",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
        epilog="then: bha identify BAG --config CONFIG --fit NAME ... --out fitted.yaml (docs/identification.md)")
    p.add_argument("--config", required=True, metavar="PATH",
                   help="model config (model: full): the simulated arm, and the pressure box's upper bound")
    p.add_argument("--out", required=True, metavar="BAG", help="bag directory to record (must not exist)")
    p.add_argument("--duration", type=float, default=120.0, metavar="T", help="seconds of excitation (default 120)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the random levels and phases (default 0)")
    p.add_argument("--max-bar", type=float, default=1.2, metavar="P",
                   help="upper bound of every bellows' pressure, bar (default 1.2, at most the config's pressure_max)")
    p.add_argument("--attach", action="store_true",
                   help="drive the suite already running in --namespace (the real arm: `bha bringup --backend "
                        "can`, gateway activated); start only the recorder; wall-clock time")
    p.add_argument("--pose-topic", metavar="TOPIC",
                   help="also record this PoseStamped tip topic (motion capture on the real arm)")
    p.add_argument("--namespace", default="bha", help="namespace of the suite (default bha)")
    p.add_argument("--log-dir", type=Path, help="write each started node's output to DIR/<node>.log")
    add_quiet(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    from bha_ros.config_file import Section
    from bha_ros.identify.excitation import design_excitation

    out = Path(args.out).resolve()
    if out.exists():
        raise BhaError(f"--out {out} exists already; a bag is never overwritten, choose another name")
    if not out.parent.is_dir():
        raise BhaError(f"--out {out}: folder {out.parent} does not exist")
    root = Section.from_file(args.config)
    if root.string("model", allowed=("paper", "full")) != "full":
        raise BhaError(f"--config {args.config}: the excitation drives the full model's six bellows; "
                       "give a `model: full` config")
    p_max = root.quantity("pressure_max", "Pa", minimum=0.0, exclusive_minimum=True)
    if not (math.isfinite(args.max_bar) and 0 < args.max_bar * 1e5 <= p_max):
        raise BhaError(f"--max-bar {args.max_bar} not allowed: must be in (0, {p_max / 1e5:g}] bar "
                       f"(pressure_max of {args.config})")
    design = design_excitation(args.duration, args.max_bar * 1e5, args.seed)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    from bha_ros.processes import Suite, installed_node

    ns = "/" + args.namespace.strip("/")
    nodes = []
    # A simulator that cannot keep up with the wall clock slows its simulated time down;
    # stamped and played in simulated time (/clock), the bag stays true to the model.
    sim_time = not args.attach
    if sim_time:
        nodes.append(installed_node("simulator", args.namespace,
                                    {"model": "full", "model_config": str(Path(args.config).resolve()),
                                     "publish_clock": True}))
        nodes.append(installed_node("pressure_command", args.namespace, {"backend": "sim", "use_sim_time": True}))
    recorder = {"output": str(out)}
    if args.pose_topic:
        recorded = [f"{ns}/{t}" for t in ("pressure", "pressure_setpoint", "sim/pressure_command", "tip_pose",
                                           "arm_state")] + [args.pose_topic]
        recorder["topics"] = "[" + ",".join(recorded) + "]"
    nodes.append(installed_node("recorder", args.namespace, recorder))
    with Suite(nodes, log_dir=args.log_dir) as suite:
        _say(f"started {', '.join(n.executable for n in nodes)} in {ns}")
        _play(suite, design, ns, args.pose_topic, sim_time, args.quiet)
    _check_bag(out, design.duration_s)
    print(f"bha excite: wrote {out} ({design.duration_s:.0f} s: "
          + ", ".join(f"{s.name} {s.end_s - s.start_s:.0f} s" for s in design.segments) + ")")
    print(f"  next: bha identify {out} --config {args.config} --fit bellows_offset effective_area damping "
          f"valve_time_constant --out fitted.yaml --plot out/identify")
    return 0


def _play(suite, design, ns: str, pose_topic: str | None, sim_time: bool, quiet: bool) -> None:
    """Wait for the gateway and the recorder, play the design on the node's clock (simulated
    time with `sim_time`, else the wall clock), vent. Bars (unless `quiet`) show the wait and
    the seconds played."""
    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from bha_msgs.msg import BellowsPressures

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bha_excite", context=context,
                             parameter_overrides=[Parameter("use_sim_time", value=sim_time)])

    def clock_s() -> float:
        return node.get_clock().now().nanoseconds * 1e-9
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    heard = {"pressure": False}
    node.create_subscription(BellowsPressures, f"{ns}/pressure", lambda m: heard.update(pressure=True), 10)
    publisher = node.create_publisher(BellowsPressures, f"{ns}/pressure_setpoint", 10)

    def recorded(topic: str) -> bool:
        return any(i.node_name == "recorder" for i in node.get_subscriptions_info_by_topic(topic))

    tip_topic = pose_topic or f"{ns}/tip_pose"

    def missing() -> list[str]:
        """What the start still waits for (empty: ready)."""
        out = []
        if not heard["pressure"]:
            out.append(f"measured pressures on {ns}/pressure")
        if clock_s() <= 0:
            out.append("the simulator's /clock")
        if publisher.get_subscription_count() < 2:
            out.append(f"the gateway and the recorder on {ns}/pressure_setpoint")
        out += [f"the recorder on {t}" for t in (f"{ns}/pressure", tip_topic) if not recorded(t)]
        return out

    def check_alive() -> None:
        dead = suite.failed()
        if dead:
            raise BhaError(f"excite: {dead[0][0]} exited with status {dead[0][1]} (see its log, --log-dir)")

    def send(values) -> None:
        msg = BellowsPressures(pressures=[float(v) for v in values])
        msg.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(msg)

    try:
        waited = time.monotonic()
        with bar(None, "bha excite: waiting for the suite", "s", quiet=quiet) as waiting:
            while missing():
                check_alive()
                if time.monotonic() > waited + _READY_TIMEOUT_S:
                    raise BhaError(f"excite: still waiting after {_READY_TIMEOUT_S:g} s for {'; '.join(missing())} "
                                   f"(is the suite running? is the tip pose published, --pose-topic?)")
                executor.spin_once(timeout_sec=0.05)
                advance_to(waiting, time.monotonic() - waited)
        _say(f"playing {design.duration_s:.0f} s of excitation to {ns}/pressure_setpoint")
        period = 1.0 / design.rate_hz
        start = clock_s()
        next_report = _PROGRESS_EVERY
        k = 0
        with bar(design.duration_s, "bha excite: played", "s", quiet=quiet) as played:
            while k < len(design.times_s):
                now = clock_s() - start
                if now >= design.times_s[k]:
                    # a late tick sends the sample now due (skipping none would stretch the design)
                    k = max(k, min(int(now / period), len(design.times_s) - 1))
                    send(design.setpoints_pa[k])
                    k += 1
                    advance_to(played, min(now, design.duration_s))
                    if k / len(design.times_s) >= next_report:
                        part = next((s.name for s in design.segments if s.start_s <= now < s.end_s), "end")
                        _say(f"{100 * k // len(design.times_s)} % ({part})")
                        next_report += _PROGRESS_EVERY
                        check_alive()
                executor.spin_once(timeout_sec=0.005)
        _say("done; venting and letting the recorder close its last chunk")
        vent_end = time.monotonic() + 1.5
        while time.monotonic() < vent_end:
            send(np.zeros(6))
            executor.spin_once(timeout_sec=0.1)
        check_alive()
    finally:
        node.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=context)


def _check_bag(out: Path, duration_s: float) -> None:
    from bha_ros.bag import BagReader

    if not out.exists():
        raise BhaError(f"excite: the recorder wrote no bag at {out} (see its log, --log-dir)")
    with BagReader(out) as bag:
        seconds = bag.duration_ns * 1e-9
    if seconds < 0.9 * duration_s:
        raise BhaError(f"excite: the bag {out} holds only {seconds:.1f} s of the {duration_s:.0f} s played")
