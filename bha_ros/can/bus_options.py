"""Which valve terminal a command talks to: the settings the gateway's parameters, `bha
bringup` and `bha can monitor|failsafe-vent` (--can-config, --interface, --channel) read the
same way (no python-can import here)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from bha_ros.can.settings import CanSettings, load_can_settings

ANY_REPLY_ID = -1  # reply_id value that accepts replies on any id (CanSettings.reply_id None)


def bus_settings(can_config: str | Path | None, interface: str | None = None, channel: str | None = None, *,
                 bitrate: int | None = None, request_id: int | None = None, reply_id: int | None = None,
                 base: CanSettings | None = None) -> CanSettings:
    """CAN settings from `base` or else `can_config` (default: the installed config/can.yaml),
    each of interface, channel, bitrate, request_id and reply_id replaced where given (not
    None or empty); reply_id `ANY_REPLY_ID` accepts any id. The gateway's parameters, `bha
    bringup` and the failsafe vent all read their settings this way.

    Raises:
        ConfigError: the settings file is not valid. BhaError: no installed default.
    """
    if base is None:
        if not can_config:
            from bha_ros.share import share_config

            can_config = share_config("can.yaml")
        base = load_can_settings(can_config)
    changes: dict[str, Any] = {k: v for k, v in (("interface", interface), ("channel", channel),
                                                    ("bitrate", bitrate), ("request_id", request_id))
                                if v is not None and v != ""}
    if reply_id is not None:
        changes["reply_id"] = None if reply_id == ANY_REPLY_ID else reply_id
    return replace(base, **changes)
