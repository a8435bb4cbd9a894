"""The `bha` command (also `python -m bha_ros`).

Each group of subcommands exposes ``register(subparsers)``: the commands of the pure
packages (model, bag, can, sensors, identify) live in bha_ros/subcommands/, those of the suite
itself (bringup, demo, excite, send/record, move, enable/vent, lifecycle) in the top-level
module that does the work. This module only assembles them and turns a `BhaError` into a
one-line message with exit status 2. As in ros2cli, only the group of the command given is
imported: `bha --help` imports none (it lists the commands from `COMMANDS`), and a missing
optional dependency only breaks the commands that need it.
"""
from __future__ import annotations

import argparse
import importlib
import signal
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

from bha_ros.errors import BhaError

# Every command: the module whose register() adds it, and the help `bha --help` shows (the
# same as the module gives; a test keeps the two equal and this table complete).
COMMANDS: dict[str, tuple[str, str]] = {
    "modes": ("bha_ros.subcommands.model", "natural frequencies of the arm (Hz)"),
    "static": ("bha_ros.subcommands.model", "static deflection under the configured loads"),
    "simulate": ("bha_ros.subcommands.model", "time response; writes a CSV and two plots"),
    "workspace": ("bha_ros.subcommands.workspace",
                  "reachable tip set of the full model over 0 to the maximum pressure"),
    "bag": ("bha_ros.subcommands.bag", "inspect and export rosbag2 bags (no ROS install needed)"),
    "plot": ("bha_ros.subcommands.bag", "plots and summary.json from a recorded bag"),
    "can": ("bha_ros.subcommands.can", "encode, decode and watch valve-terminal CAN frames"),
    "bringup": ("bha_ros.bringup", "start the node suite as processes (Ctrl-C stops them all)"),
    "send": ("bha_ros.ros_cli", "publish a pressure set-point to pressure_setpoint (once, or held at a rate)"),
    "record": ("bha_ros.ros_cli", "record topics to a rosbag2 MCAP bag (the recorder node, in the foreground)"),
    "view": ("bha_ros.ros_cli",
             "see the arm live in Foxglove: a WebSocket server on the suite's topics (no RViz needed)"),
    "move": ("bha_ros.move_cli", "move the tip to a point (MoveTip action of the controller), printing progress"),
    "gripper": ("bha_ros.end_effector_cli",
                "open or close the gripper (GripperCommand action of the controller), printing progress"),
    "rotate": ("bha_ros.end_effector_cli",
               "turn the rotation section to an angle (Rotate action of the controller), printing progress"),
    "enable": ("bha_ros.service_cli", "switch the gateway (pressure_command) or the controller on or off"),
    "vent": ("bha_ros.service_cli", "vent the arm through the gateway (slew-limited to 0 bar)"),
    "lifecycle": ("bha_ros.lifecycle_cli", "show or change the lifecycle state of the gateway (pressure_command)"),
    "demo": ("bha_ros.demo", "the main job: both scenarios, bags and plots under out/demo/"),
    "identify": ("bha_ros.subcommands.identify",
                 "fit the full model's parameters to a recorded bag (nonlinear least squares)"),
    "excite": ("bha_ros.excite", "play the identification excitation through pressure_command and record a bag"),
    "babble": ("bha_ros.subcommands.babble",
               "explore the arm with random or goal-babbling set-points, recording a bag and an npz"),
    "calibrate-pots": ("bha_ros.subcommands.calibrate_pots", "calibrate the string pots (vents the arm first)"),
}


class _VersionAction(argparse.Action):
    """`--version`: prints "bha_ros VERSION" and exits; the version is looked up only then."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS) -> None:
        super().__init__(option_strings, dest=dest, default=argparse.SUPPRESS, nargs=0,
                         help="show the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        import bha_ros

        print(f"bha_ros {bha_ros.__version__}")
        parser.exit()


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The `bha` parser with the full parser of the command in `argv` (None: all of them)
    and a one-line entry for every other command.

    Raises:
        BhaError: the command's module needs a package that is not installed.
    """
    parser = argparse.ArgumentParser(
        prog="bha",
        description=(
            "Simulate and drive the Festo Bionic Handling Assistant trunk of the Robotino XT. "
            "Start with `bha modes --config config/paper.yaml` (natural frequencies of the "
            "seed paper's model); every subcommand has its own --help."
        ),
    )
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    if argv is None:
        for module in dict.fromkeys(module for module, _ in COMMANDS.values()):
            _load(module, module).register(sub)
    else:
        # Top-level options take no value, so the first other word is the command.
        command = next((a for a in argv if not a.startswith("-")), None)
        if command in COMMANDS:
            _load(COMMANDS[command][0], f"`bha {command}`").register(sub)
    for name, (_, text) in COMMANDS.items():
        if name not in sub.choices:
            sub.add_parser(name, help=text)
    return parser


def _load(module_name: str, what: str) -> ModuleType:
    try:
        return importlib.import_module(module_name)
    except ImportError as exc:
        if exc.name is None or exc.name.startswith("bha_ros"):
            raise
        raise BhaError(f"{what} needs the Python package {exc.name!r}, which is not installed "
                       "(`make setup` installs every dependency)") from None


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    # Ctrl-C and SIGTERM stop every command cleanly (KeyboardInterrupt), also when this
    # process was started with SIGINT ignored, as a background job of a script is.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _interrupt)
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(args_list)
    except BhaError as exc:
        print(f"bha: error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(args_list)
    handler: Callable[[argparse.Namespace], int] | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 2
    try:
        return int(handler(args) or 0)
    except BhaError as exc:
        print(f"bha: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bha: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`bha ... | head`): stop quietly, as shell tools do.
        sys.stderr.close()
        return 141
