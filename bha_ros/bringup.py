"""`bha bringup`: start the node suite as child processes (what `ros2 launch bha_ros
bha.launch.py` does in a ROS install), from the one table in bha_ros.suite, supervise it,
and stop every child cleanly on Ctrl-C. No rclpy here.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from bha_ros.cli_args import add_namespace
from bha_ros.processes import Suite, suite_nodes
from bha_ros.suite import BACKENDS, MODELS, SuiteOptions
from bha_ros.supervision.heartbeat import free_udp_port
from bha_ros.supervision.vent_first import terminal_settings, vent_first


def register(subparsers) -> None:
    from bha_ros.cli_args import add_bus_options

    p = subparsers.add_parser(
        "bringup", help="start the node suite as processes (Ctrl-C stops them all)",
        description="Start simulator (backend sim), pressure_command, controller and optionally the "
                    "recorder, as `ros2 launch bha_ros bha.launch.py` does in a ROS install. "
                    "Ctrl-C stops every process cleanly. On the CAN backend, if pressure_command "
                    "dies (crash, kill), the terminal is vented and its closed loop stopped by a "
                    "separate CAN client, and bringup exits with status 1.")
    p.add_argument("--backend", choices=BACKENDS, default="sim",
                   help="sim: the simulator is the arm; can: the real valve terminal over CAN "
                        "(the controller starts too unless --no-controller)")
    p.add_argument("--model", choices=MODELS, default="full",
                   help="simulator model (default full); with paper the controller is not started "
                        "(the paper model does not bend with pressure)")
    add_namespace(p, help="ROS namespace of every node")
    p.add_argument("--no-controller", action="store_true", help="do not start the tip controller")
    p.add_argument("--tip-pose", default="", metavar="TOPIC",
                   help="topic the controller reads the measured tip pose from, e.g. motion capture "
                        "(geometry_msgs/PoseStamped; default: the estimator's tip_estimate, from the "
                        "string pots; tip_pose = the simulator's truth)")
    p.add_argument("--virtual-arm", action="store_true",
                   help="with --backend can: the simulated arm as the valve terminal on a CAN bus shared over "
                        "127.0.0.1 (python-can-remote), instead of hardware")
    p.add_argument("--record", metavar="BAG", help="also record every topic under the namespace to BAG")
    p.add_argument("--view", action="store_true",
                   help="also start the viewer: Foxglove WebSocket on ws://127.0.0.1:8765 (see `bha view`)")
    p.add_argument("--robotino-bridge", action="store_true",
                   help="also start the robotino_bridge: the vendor's robotino_msgs interface on /bha_readings, "
                        "/set_bha_pressures and /set_compressor_enabled (docs/ros.md)")
    p.add_argument("--policy", type=Path, metavar="FILE",
                   help="the controller runs this policy file (.npz, docs/learning.md) as its control law "
                        "instead of the tip controller: same gateway, same ownership; targets on tip_target")
    p.add_argument("--log-dir", type=Path, help="write each node's output to DIR/<node>.log")
    add_bus_options(p)
    p.set_defaults(handler=_bringup)


def _bringup(args) -> int:
    policy = ""
    if args.policy is not None:
        from bha_ros.learn.policy import PolicyLaw, load_policy

        PolicyLaw(load_policy(args.policy), "sensors")  # a wrong file is refused before anything starts
        policy = str(args.policy.resolve())  # the nodes may run in another directory
    bus_url = ""
    if args.virtual_arm:
        from bha_ros.can.virtual_arm import free_loopback_port, loopback_bus_url

        bus_url = loopback_bus_url(free_loopback_port())
    # Checked as a whole before anything starts (the bus server included).
    options = SuiteOptions(backend=args.backend, model=args.model, namespace=args.namespace,
                           controller=not args.no_controller, record=args.record or "",
                           feedback=args.tip_pose or "estimate", can_config=args.can_config or "",
                           interface=args.interface or "", channel=args.channel or "", virtual_arm_bus=bus_url,
                           watchdog_port=free_udp_port() if args.backend == "can" else 0, view=args.view,
                           robotino_bridge=args.robotino_bridge, policy=policy)
    if not bus_url:
        return _run_suite(options, args.log_dir)
    from bha_ros.can.virtual_arm import running_bus_server

    with running_bus_server(bus_url, args.log_dir):
        print(f"bha bringup: virtual CAN bus on {bus_url} (127.0.0.1 only)", file=sys.stderr)
        return _run_suite(options, args.log_dir)


# The exit status of a node that refused to start (bha_ros.nodes.runner): it never ran.
REFUSED_AT_START = 2


def _say(text: str) -> None:
    print(f"bha bringup: {text}", file=sys.stderr)


def _run_suite(options: SuiteOptions, log_dir: Path | None) -> int:
    if options.controller and not options.runs_controller:
        print("bha bringup: the controller is not started with --model paper (the paper model "
              "does not bend with pressure); send set-points with `bha send`", file=sys.stderr)
    if options.backend == "can":
        terminal_settings(options)  # a bad CAN settings file is refused before anything starts
    nodes = suite_nodes(options)
    status = 0
    with Suite(nodes, log_dir=log_dir) as suite:
        started = ", ".join(f"{n.name} (pid {n.process.pid})" for n in nodes if n.process is not None)
        print(f"bha bringup: started {started} in /{options.namespace}; Ctrl-C stops them", file=sys.stderr)
        try:
            while True:
                dead = suite.failed()
                if dead:
                    name, code = dead[0]
                    status = 1
                    # Status 2: refused at its start (a mistake, or a second gateway of this arm):
                    # it never drove the arm, and a vent from here could hit another suite's.
                    if options.backend == "can" and name == "pressure_command" and code != REFUSED_AT_START:
                        # The vent comes first: every other node (the virtual arm too) waits for it.
                        print(f"bha bringup: pressure_command exited with status {code}; the terminal is "
                              "vented before anything else stops", file=sys.stderr)
                        vent_first(options, lambda t: suite.wait("gateway_watchdog", t), _say)
                    print(f"bha bringup: {name} exited with status {code}{_why(suite, name)}; stopping the rest",
                          file=sys.stderr)
                    break
                time.sleep(0.05)
        except KeyboardInterrupt:
            print("bha bringup: stopping", file=sys.stderr)
        suite.stop()
    return status


def _why(suite: Suite, name: str) -> str:
    """The child's one-line error from its log (with --log-dir; without, it is on our stderr)."""
    if suite.log_dir is None:
        return ""
    lines = [line for line in suite.log(name).splitlines() if f"[{name}] error: " in line]
    return f" ({lines[-1].split('] error: ', 1)[1]})" if lines else ""
