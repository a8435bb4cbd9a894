"""Arguments several `bha` subcommands share, defined once (name, metavar, default, help).

Application layer (docs/architecture.md, "Layers"): only the commands import this."""
from __future__ import annotations

import argparse

from bha_ros.names import DEFAULT_NAMESPACE

_CONFIG_HELP = "model config YAML, e.g. config/paper.yaml (its `model:` key picks the model)"


def add_config(parser: argparse.ArgumentParser, help: str = _CONFIG_HELP) -> None:
    """`--config PATH` (required): the model config file."""
    parser.add_argument("--config", required=True, metavar="PATH", help=help)


def add_json(parser: argparse.ArgumentParser, help: str = "print one JSON object instead of text") -> None:
    """`--json`: machine-readable output on stdout."""
    parser.add_argument("--json", action="store_true", help=help)


def add_namespace(parser: argparse.ArgumentParser, help: str = "ROS namespace of the nodes") -> None:
    """`--namespace NS`, default the nodes' own (bha_ros.names.DEFAULT_NAMESPACE)."""
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE, metavar="NS",
                        help=f"{help} (default {DEFAULT_NAMESPACE})")


def add_bus_options(parser: argparse.ArgumentParser) -> None:
    """--can-config, --interface, --channel: which valve terminal (the pressure_command
    parameters of the same names; bha_ros.can.settings.bus_settings reads them)."""
    parser.add_argument("--can-config", metavar="PATH",
                        help="CAN settings YAML (default: the installed config/can.yaml)")
    parser.add_argument("--interface", help="python-can interface, replaces the settings' "
                                            "(socketcan, pcan, virtual, remote)")
    parser.add_argument("--channel", help="python-can channel, replaces the settings' (can0, ...)")


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """The `--quiet` option of every command that shows progress (bha_ros.progress)."""
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar (none is drawn anyway when stderr is not a terminal)")

