"""The CAN settings file (config/can.yaml): bus, link timing, status bits and channel map."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap
from bha_ros.can.codec import CodecError, StatusLayout
from bha_ros.config_file import Section

DEFAULT_BITRATE = 1_000_000  # bit/s, the terminal's bus rate
DEFAULT_REQUEST_ID = 0x601
DEFAULT_REPLY_TIMEOUT_S = 0.05
DEFAULT_START_TIMEOUT_S = 0.5
DEFAULT_RETRIES = 2
MAX_STANDARD_ID = 0x7FF


@dataclass(frozen=True)
class CanSettings:
    """Everything needed to talk to one valve terminal.

    Attributes:
        interface, channel: python-can interface name and channel (e.g. socketcan / can0).
        bitrate: bit/s.
        request_id: standard id of host-to-terminal requests.
        reply_id: standard id the terminal answers on; None accepts any id but request_id.
        reply_timeout_s, start_timeout_s: reply time-outs, s (start closed loop is slower).
        retries: extra attempts after a time-out, error reply or corrupt reply.
    """

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int = DEFAULT_BITRATE
    request_id: int = DEFAULT_REQUEST_ID
    reply_id: int | None = None
    reply_timeout_s: float = DEFAULT_REPLY_TIMEOUT_S
    start_timeout_s: float = DEFAULT_START_TIMEOUT_S
    retries: int = DEFAULT_RETRIES
    status_layout: StatusLayout = field(default_factory=StatusLayout)
    channel_map: ChannelMap = field(default_factory=lambda: ChannelMap(DEFAULT_CHANNEL_MAP))


def load_can_settings(path: str | Path) -> CanSettings:
    """Read config/can.yaml (or a file of the same layout).

    Raises:
        ConfigError: naming the file, the dotted key and what is allowed.
    """
    root = Section.from_file(path)
    bus = root.section("bus")
    interface = bus.string("interface")
    channel = bus.string("channel")
    bitrate = bus.quantity("bitrate", "bit/s", minimum=1)
    if bitrate != int(bitrate):
        raise bus.error("bitrate", f"{bitrate:g} bit/s is not a whole number")
    request_id = bus.integer("request_id", minimum=0, maximum=MAX_STANDARD_ID)
    reply_id = bus.raw("reply_id")
    if reply_id is not None:
        reply_id = bus.integer("reply_id", minimum=0, maximum=MAX_STANDARD_ID)
        if reply_id == request_id:
            raise bus.error("reply_id", f"0x{reply_id:X} equals request_id; replies need their own id")
    bus.finish()

    link = root.section("link")
    reply_timeout = link.quantity("reply_timeout", "s", minimum=0, exclusive_minimum=True)
    start_timeout = link.quantity("start_closed_loop_timeout", "s", minimum=0,
                                  exclusive_minimum=True)
    retries = link.integer("retries", minimum=0, maximum=10)
    link.finish()

    bits = root.section("status_bits")
    masks = {name: bits.integer(name, minimum=1, maximum=0x80)
             for name in ("closed_loop_on", "calibration_valid", "pressure_in_tolerance")}
    try:
        layout = StatusLayout(**masks)
    except CodecError as exc:
        raise bits.error(None, str(exc)) from None
    bits.finish()

    channel_map = ChannelMap.from_config(root)
    root.finish()
    return CanSettings(interface, channel, int(bitrate), request_id, reply_id, reply_timeout,
                       start_timeout, retries, layout, channel_map)
