"""The `bha` command (also `python -m bha_ros`).

Each group of subcommands lives next to the code it drives and exposes
``register(subparsers)``; this module only assembles them and turns a `BhaError` into a
one-line message with exit status 2.
"""
from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Sequence

from bha_ros import __version__
from bha_ros.errors import BhaError

# (module, attribute) of every subcommand group; imported lazily so `bha --help` stays fast
# and a missing optional dependency only breaks the command that needs it.
_GROUPS: tuple[str, ...] = (
    "bha_ros.model.cli",
    "bha_ros.model.full.cli",
    "bha_ros.bag.cli",
    "bha_ros.can.cli",
    "bha_ros.bringup",
    "bha_ros.ros_cli",
    "bha_ros.move_cli",
    "bha_ros.lifecycle_cli",
    "bha_ros.demo",
    "bha_ros.identify.cli",
    "bha_ros.excite",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bha",
        description=(
            "Simulate and drive the Festo Bionic Handling Assistant trunk of the Robotino XT. "
            "Start with `bha modes --config config/paper.yaml` (natural frequencies of the "
            "seed paper's model); every subcommand has its own --help."
        ),
    )
    parser.add_argument("--version", action="version", version=f"bha_ros {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in _GROUPS:
        module = __import__(module_name, fromlist=["register"])
        module.register(sub)
    return parser


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    # Ctrl-C and SIGTERM stop every command cleanly (KeyboardInterrupt), also when this
    # process was started with SIGINT ignored, as a background job of a script is.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _interrupt)
    parser = build_parser()
    args = parser.parse_args(argv)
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
