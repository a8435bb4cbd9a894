"""`bha babble`: explore the arm with random or goal-babbling set-points through the gateway,
recording a bag and a samples file (.npz) for offline learning.

The set-points (bha_ros.learn.babble) go to <namespace>/pressure_setpoint as the source
`bha_babble`, so the gateway's checks, slew limit, ownership and watchdog apply as to any
other client. By default this starts its own simulated arm (simulator, pressure_command,
estimator and recorder, on simulated time); `--attach` drives a suite that is already
running (start it with `bha bringup --no-controller`, or pass --take-over to take the arm from
its controller) and starts only the recorder. One row per hold period goes to the samples
file (bha_ros.learn.babble_samples): the set-point held and, at the end of the hold, the
pressures, the pots, the estimated tip and (in simulation) the true tip. `--offline` babbles
without ROS (no bag): --arms simulated arms of the same chain in this process, or on the
workers of a Dask scheduler with `--dask ADDRESS` (bha_ros.learn.babble_offline).
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path

from bha_ros.cli_args import add_namespace, add_quiet
from bha_ros.errors import BhaError
from bha_ros.progress import advance_to, bar, say

SOURCE = "bha_babble"
_SEND_HZ = 10.0  # the held set-point is re-sent this often (the gateway's watchdog wants >= 1 Hz)
_READY_TIMEOUT_S = 90.0
_GOALS = 60  # static solves for goal babbling's goal set
_PROGRESS_EVERY = 0.1  # of the duration


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "babble", help="explore the arm with random or goal-babbling set-points, recording a bag and an npz",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
        epilog="docs/learning.md (Babbling) describes the samples file")
    p.add_argument("--out", metavar="BAG", help="bag directory to record (must not exist); not with --offline")
    p.add_argument("--samples", metavar="FILE",
                   help="samples file to write (default: BAG.npz; must not exist); needed with --offline")
    p.add_argument("--mode", choices=("random", "goal"), default="random",
                   help="random: uniform random pressures; goal: goal babbling toward the model's workspace "
                        "(default random)")
    p.add_argument("--duration", type=float, default=60.0, metavar="S", help="seconds of babbling (default 60)")
    p.add_argument("--hold", type=float, default=1.0, metavar="S",
                   help="seconds each set-point is held, 0.1..60 (default 1)")
    p.add_argument("--max-bar", type=float, default=1.0, metavar="P",
                   help="largest pressure asked for, bar, within (0, 1.5] (default 1.0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the set-points (default 0)")
    p.add_argument("--config", metavar="PATH",
                   help="model config (model: full) of the simulated arm and of the goal set "
                        "(default: the installed config/arm.yaml)")
    p.add_argument("--attach", action="store_true",
                   help="drive the suite already running in --namespace (wall-clock time); start only the recorder")
    p.add_argument("--take-over", action="store_true",
                   help="with --attach: take the arm from its current owner (the controller pauses)")
    p.add_argument("--pressure-topic", default="",
                   help="measured pressures to sample (default: pressure_readback on its own simulated arm, "
                        "pressure with --attach: the gateway's read-back)")
    p.add_argument("--offline", action="store_true",
                   help="no ROS and no bag: simulated arms of the same chain in this process (or on --dask)")
    p.add_argument("--arms", type=int, default=1, metavar="N",
                   help="with --offline: arms babbling, 1..4096 (default 1)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="with --offline: run the arms on this Dask scheduler (e.g. tcp://127.0.0.1:8786)")
    add_namespace(p, help="namespace of the suite")
    p.add_argument("--log-dir", type=Path, help="write each started node's output to DIR/<node>.log")
    add_quiet(p)
    p.set_defaults(handler=run)


def _checked(args) -> tuple[Path | None, Path, float]:
    from bha_ros.units import HARDWARE_MAX_PRESSURE_BAR

    if args.offline:
        if args.out or args.attach or args.take_over:
            raise BhaError("--offline records no bag and drives no suite: drop --out, --attach and --take-over")
        if not args.samples:
            raise BhaError("--offline needs --samples FILE (the samples are all it writes)")
        if not 1 <= args.arms <= 4096:
            raise BhaError(f"--arms {args.arms} not allowed: 1..4096")
    else:
        if args.dask or args.arms != 1:
            raise BhaError("--dask and --arms need --offline (a suite is one arm)")
        if not args.out:
            raise BhaError("--out BAG is needed (or --offline with --samples)")
    out = Path(args.out).resolve() if args.out else None
    if args.samples:
        samples = Path(args.samples).resolve()
    else:
        assert out is not None  # --out is given when --samples is not (checked above)
        samples = out.with_name(out.name + ".npz")
    for what, path in (("--out", out), ("--samples", samples)):
        if path is None:
            continue
        if path.exists():
            raise BhaError(f"{what} {path} exists already; nothing is overwritten, choose another name")
        if not path.parent.is_dir():
            raise BhaError(f"{what} {path}: folder {path.parent} does not exist")
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise BhaError(f"--duration {args.duration} not allowed: seconds > 0")
    if not (math.isfinite(args.hold) and 0.1 <= args.hold <= 60.0):
        raise BhaError(f"--hold {args.hold} not allowed: 0.1..60 s")
    if not (math.isfinite(args.max_bar) and 0 < args.max_bar <= HARDWARE_MAX_PRESSURE_BAR):
        raise BhaError(f"--max-bar {args.max_bar} not allowed: within (0, {HARDWARE_MAX_PRESSURE_BAR:g}] bar")
    if args.take_over and not args.attach:
        raise BhaError("--take-over needs --attach (its own simulated arm has no other source)")
    return out, samples, args.max_bar * 1e5


def run(args) -> int:
    import numpy as np

    from bha_ros.learn.babble import make_babbler
    from bha_ros.learn.babble_samples import BabbleSamples
    from bha_ros.share import share_config

    out, samples_path, max_pa = _checked(args)
    config = Path(args.config).resolve() if args.config else share_config("arm.yaml")
    if args.offline:
        return _offline(args, config, samples_path, max_pa)
    assert out is not None
    rng = np.random.default_rng(args.seed)
    goals = _goal_set(config, max_pa, rng, args.quiet) if args.mode == "goal" else None
    babbler = make_babbler(args.mode, rng, max_pa, goals)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    from bha_ros.processes import Suite, installed_node

    ns = "/" + args.namespace.strip("/")
    sim_time = not args.attach
    pressure_topic = args.pressure_topic or ("pressure" if args.attach else "pressure_readback")
    nodes = []
    if sim_time:
        nodes += [installed_node("simulator", args.namespace, {"model": "full", "model_config": str(config),
                                                              "publish_clock": True}),
                  installed_node("pressure_command", args.namespace, {"backend": "sim", "use_sim_time": True}),
                  installed_node("estimator", args.namespace, {"model_config": str(config), "use_sim_time": True,
                                                              "pressure_topic": "pressure_readback"})]
    nodes.append(installed_node("recorder", args.namespace, {"output": str(out)}))
    samples = BabbleSamples(args.mode, args.seed)
    with Suite(nodes, log_dir=args.log_dir) as suite:
        _say(f"started {', '.join(n.executable for n in nodes)} in {ns}")
        _babble(suite, babbler, samples, args, ns, pressure_topic, sim_time)
    samples.save(samples_path)
    if not out.exists():
        raise BhaError(f"babble: the recorder wrote no bag at {out} (see its log, --log-dir)")
    print(f"bha babble: wrote {out} and {samples_path} ({len(samples.rows)} samples, {args.mode} babbling, "
          f"{args.duration:g} s)")
    return 0


def _offline(args, config: Path, samples_path: Path, max_pa: float) -> int:
    from bha_ros.learn.babble_offline import babble_arms
    from bha_ros.share import share_config

    where = f"the Dask cluster at {args.dask}" if args.dask else "this process"
    _say(f"{args.mode} babbling: {args.arms} simulated arm(s), {args.duration:g} s each, on {where}")
    with bar(args.arms, "bha babble: arms done", "arm", quiet=args.quiet) as arms_done:
        samples = babble_arms(args.arms, args.mode, args.seed, args.duration, args.hold, max_pa, config,
                              share_config("string_pots.yaml"), args.dask, lambda: arms_done.update(1))
    samples.save(samples_path)
    print(f"bha babble: wrote {samples_path} ({len(samples.rows)} samples from {args.arms} arm(s), {args.mode} "
          f"babbling, {args.duration:g} s each)")
    return 0


def _say(text: str) -> None:
    say(f"[babble] {text}")


def _goal_set(config: Path, max_pa: float, rng, quiet: bool):
    """Goal babbling's goals: the model's static tips at random pressures in 0..max_pa."""
    import numpy as np

    from bha_ros.model.build import build_model
    from bha_ros.progress import track

    model = build_model(config)
    pressures = rng.uniform(0.0, max_pa, (_GOALS, 6))
    return np.array([model.static(p).tip_position_m for p in
                     track(pressures, _GOALS, "bha babble: goal set (static solves)", quiet=quiet)])


class _Inputs:
    """The newest of each input topic (None until heard)."""

    def __init__(self) -> None:
        self.values: dict[str, object] = {}
        self.refusal: str | None = None


def _babble(suite, babbler, samples, args, ns: str, pressure_topic: str, sim_time: bool) -> None:
    """Wait for the suite, then hold each babbled set-point for args.hold s (re-sent at
    _SEND_HZ), sample at its end, vent at the end."""
    import numpy as np
    import rclpy
    from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from bha_msgs.msg import BellowsPressures, SetpointStatus, StringPotReadings
    from bha_ros.names import BELLOWS_NAMES

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bha_babble", context=context,
                             parameter_overrides=[Parameter("use_sim_time", value=sim_time)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    inputs = _Inputs()

    def keep(name, value) -> None:
        inputs.values[name] = value

    def by_name(names, values) -> np.ndarray:
        order = list(names) or list(BELLOWS_NAMES)
        got = dict(zip(order, values))
        return np.array([got.get(n, np.nan) for n in BELLOWS_NAMES], float)

    def position(p) -> np.ndarray:
        return np.array([p.x, p.y, p.z])

    def on_status(m) -> None:
        if m.source == SOURCE and not m.accepted:
            inputs.refusal = f"{m.reason}: {m.message}"

    node.create_subscription(BellowsPressures, f"{ns}/{pressure_topic}",
                             lambda m: keep("pressure", by_name(m.names, m.pressures)), 10)
    node.create_subscription(StringPotReadings, f"{ns}/string_pots",
                             lambda m: keep("pots", by_name(m.names, m.lengths) if m.lengths else None), 10)
    node.create_subscription(PoseWithCovarianceStamped, f"{ns}/tip_estimate",
                             lambda m: keep("estimate", position(m.pose.pose.position)), 10)
    node.create_subscription(PoseStamped, f"{ns}/tip_pose", lambda m: keep("truth", position(m.pose.position)), 10)
    node.create_subscription(SetpointStatus, f"{ns}/setpoint_status", on_status, 50)
    publisher = node.create_publisher(BellowsPressures, f"{ns}/pressure_setpoint", 10)

    def clock_s() -> float:
        return node.get_clock().now().nanoseconds * 1e-9

    def recorded(topic: str) -> bool:
        return any(i.node_name == "recorder" for i in node.get_subscriptions_info_by_topic(topic))

    def missing() -> list[str]:
        out = [f"{name} on {ns}/{topic}" for name, topic in (("pressure", pressure_topic), ("pots", "string_pots"),
                                                           ("estimate", "tip_estimate"))
               if inputs.values.get(name) is None]
        if sim_time and clock_s() <= 0:
            out.append("the simulator's /clock")
        if publisher.get_subscription_count() < 2:
            out.append(f"the gateway and the recorder on {ns}/pressure_setpoint")
        if not recorded(f"{ns}/{pressure_topic}"):
            out.append("the recorder")
        return out

    def check() -> None:
        dead = suite.failed()
        if dead:
            raise BhaError(f"babble: {dead[0][0]} exited with status {dead[0][1]} (see its log, --log-dir)")
        if inputs.refusal is not None:
            raise BhaError(f"babble: the gateway refused a set-point ({inputs.refusal})"
                           + ("" if args.take_over else "; --take-over takes the arm from its owner"))

    def send(values, take_over: bool) -> None:
        msg = BellowsPressures(names=list(BELLOWS_NAMES), pressures=[float(v) for v in values], source=SOURCE,
                               take_over=take_over)
        msg.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(msg)

    def spin_until(t_s: float) -> None:
        while clock_s() < t_s:
            executor.spin_once(timeout_sec=0.01)

    try:
        waited = time.monotonic()
        with bar(None, "bha babble: waiting for the suite", "s", quiet=args.quiet) as waiting:
            while missing():
                check()
                if time.monotonic() > waited + _READY_TIMEOUT_S:
                    raise BhaError(f"babble: still waiting after {_READY_TIMEOUT_S:g} s for {'; '.join(missing())} "
                                   "(is the suite running in this namespace and ROS_DOMAIN_ID?)")
                executor.spin_once(timeout_sec=0.05)
                advance_to(waiting, time.monotonic() - waited)
        holds = max(1, int(round(args.duration / args.hold)))
        _say(f"{args.mode} babbling: {holds} set-points of {args.hold:g} s to {ns}/pressure_setpoint")
        start = clock_s()
        next_report = _PROGRESS_EVERY
        with bar(holds * args.hold, "bha babble: played", "s", quiet=args.quiet) as played:
            for k in range(holds):
                setpoint = babbler.next_setpoint()
                end = start + (k + 1) * args.hold
                while clock_s() < end:
                    send(setpoint, args.take_over)
                    spin_until(min(end, clock_s() + 1.0 / _SEND_HZ))
                    check()
                v = inputs.values
                # the learner's tip: the simulator's truth where it is published, else the estimate
                tip = v.get("truth") if v.get("truth") is not None else v.get("estimate")
                babbler.observe(setpoint, tip)
                samples.add(end - start, setpoint_pa=setpoint, pressure_pa=v.get("pressure"),
                            pot_lengths_m=v.get("pots"), tip_estimate_m=v.get("estimate"),
                            tip_true_m=v.get("truth"), goal_m=getattr(babbler, "goal_m", None))
                advance_to(played, (k + 1) * args.hold)
                if not args.quiet and (k + 1) / holds >= next_report:
                    _say(f"{100 * (k + 1) // holds} % ({k + 1} of {holds} set-points)")
                    next_report += _PROGRESS_EVERY
        _say("done; venting and letting the recorder close its last chunk")
        vent_end = time.monotonic() + 1.5
        while time.monotonic() < vent_end:
            send(np.zeros(6), False)
            executor.spin_once(timeout_sec=0.1)
        check()
    finally:
        node.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=context)
