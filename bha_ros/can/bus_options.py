"""Which valve terminal a command talks to: the options and settings shared by the gateway's
parameters, `bha bringup` and `bha can failsafe-vent` (no python-can import here)."""
from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from bha_ros.can.settings import CanSettings, load_can_settings


def add_bus_options(parser: argparse.ArgumentParser) -> None:
    """--can-config, --interface, --channel: the pressure_command parameters of the same names."""
    parser.add_argument("--can-config", metavar="PATH",
                        help="CAN settings YAML (default: the installed config/can.yaml)")
    parser.add_argument("--interface", help="python-can interface, replaces the settings' "
                                            "(socketcan, pcan, virtual, remote)")
    parser.add_argument("--channel", help="python-can channel, replaces the settings' (can0, ...)")


def bus_settings(can_config: str | Path | None, interface: str | None, channel: str | None) -> CanSettings:
    """CAN settings from `can_config` (default: the installed config/can.yaml), interface and
    channel replaced where given, as the gateway reads its parameters.

    Raises:
        ConfigError: the settings file is not valid. BhaError: no installed default.
    """
    if not can_config:
        from bha_ros.share import share_config

        can_config = share_config("can.yaml")
    settings = load_can_settings(can_config)
    return replace(settings, interface=interface or settings.interface, channel=channel or settings.channel)
